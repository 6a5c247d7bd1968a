"""Jobs: one release of a task, and what its segment code may do to it.

A segment's code runs at the segment's start (in zero simulated time), as in
TrueTime; from there it steers its job the way a TrueTime code function does:

- return :data:`FINISHED`: the job ends now, without running the segment's
  time or any later segment;
- in a segment whose execution time is
  :data:`~netsim.core.exectime.RETURNED`, return the segment's execution
  time in seconds, as a TrueTime code function does (negative, TrueTime's
  ``-1``, ends the job like FINISHED); elsewhere a returned value other than
  FINISHED is ignored, so that code returning a number by the way (a count,
  a flag) keeps the model's time;
- :meth:`Job.set_next_segment`: the segment after this one
  (``ttSetNextSegment``, for loops and branches; 0-based here);
- :meth:`Job.sleep`, :meth:`Job.sleep_until`: the job gives up the CPU when
  the code returns and is ready again at that time (``ttSleep``,
  ``ttSleepUntil``); the segment's execution time runs after it wakes, as in
  TrueTime, so a blocking call is best put in a segment of its own with no
  time;
- :meth:`Job.kill`: ends the job at once (``ttKillJob``);
- :meth:`Job.set_abs_deadline`, :meth:`Job.set_budget`: the job's own
  deadline and execution-time budget (``ttSetAbsDeadline``,
  ``ttSetBudget``).
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

from ..errors import ConfigurationError, SimulationError
from .kernel import Phase
from .trace import on_ns_grid

if TYPE_CHECKING:
    from .node import Node
    from .tasks import Task


class _Finished:
    """The type of :data:`FINISHED`."""

    _instance: "_Finished | None" = None

    def __new__(cls) -> "_Finished":
        if cls._instance is None:
            cls._instance = super().__new__(cls)
        return cls._instance

    def __repr__(self) -> str:
        return "FINISHED"


#: Returned by segment code: the job ends now (TrueTime's ``FINISHED``, -1).
FINISHED = _Finished()


class Job:
    """One release of a task.

    Attributes
    ----------
    task : Task
    index : int
        Release number of the task, from 0.
    release_s : float
        When the job arrived (was created): TrueTime's *arrival*; its
        deadline and response time count from here.
    ready_s : float
        When it became ready: its arrival, or later for a job queued behind
        an unfinished one (TrueTime's *release*).
    deadline_abs_s : float
        Absolute deadline.
    budget_s : float
        Execution-time budget left (the task's ``wcet_s`` at release).
    exec_s : float
        CPU time the job has used so far.
    message : Any
        What released it (the packet or item posted), or None.
    data : dict
        Scratch space shared by the job's segments.

    Its task makes it (``Task.release``) and passes its relative deadline and
    WCET as ``deadline_s`` and ``budget_s``; made otherwise, it reads them
    from the task.
    """

    __slots__ = ("task", "index", "seq", "release_s", "ready_s", "deadline_abs_s", "message",
                 "data", "segment", "next_segment", "remaining_s", "segment_started",
                 "started", "finished", "killed", "start_s", "finish_s", "missed",
                 "budget_s", "exec_s", "blocked", "waiting", "inherited", "switched_out",
                 "overran", "held", "fetched", "key")

    def __init__(self, task: "Task", index: int, seq: int, release_s: float,
                 message: Any, deadline_s: float | None = None,
                 budget_s: float | None = None) -> None:
        self.task = task
        self.index = index
        self.seq = seq
        self.release_s = release_s
        self.ready_s = release_s
        # on the nanosecond grid of event times, so that EDF sees deadlines
        # computed in different ways (0.1 + 0.02, 0.105 + 0.015) as equal
        if deadline_s is None:      # (the task passes its own: a property call fewer)
            deadline_s = task.deadline_s
        self.deadline_abs_s = (math.inf if deadline_s == math.inf
                               else on_ns_grid(release_s + deadline_s))
        self.message = message
        #: the scheduler's key, kept by nodes whose keys only change on reschedule
        self.key: Any = None
        self.data: dict[str, Any] = {}
        self.segment = 0
        self.next_segment = 1
        self.remaining_s = 0.0
        self.segment_started = False
        self.started = False
        self.finished = False
        self.killed = False
        self.start_s = math.nan
        self.finish_s = math.nan
        self.missed = False
        self.budget_s = task.wcet_s if budget_s is None else budget_s
        self.exec_s = 0.0
        #: What the job waits on (a wait queue, or "sleep"), or None.
        self.blocked: Any = None
        #: Whether it is out of its node's ready list because it blocked.
        self.waiting = False
        #: A scheduling key inherited through a monitor, or None.
        self.inherited: Any = None
        self.switched_out = False
        self.overran = False
        #: Monitors it holds, innermost last.
        self.held: list[Any] = []
        #: What a blocking fetch got (``Fifo.retrieve``).
        self.fetched: Any = None

    @property
    def node(self) -> "Node":
        """The node the job runs on."""
        return self.task.node

    @property
    def now(self) -> float:
        """Simulated time in seconds."""
        return self.task.node.sim.now

    @property
    def local_time(self) -> float:
        """The node's clock reading now."""
        node = self.task.node
        return node.clock.local(node.sim.now)

    @property
    def state(self) -> dict[str, Any]:
        """The task's persistent state (kept between jobs)."""
        return self.task.state

    # -- what segment code may do ----------------------------------------------
    def set_next_segment(self, index: int) -> None:
        """Run segment ``index`` (0-based) after the current one
        (``ttSetNextSegment``); an index past the last ends the job there."""
        if not 0 <= index <= len(self.task.segments):
            raise ConfigurationError(f"{self.task.source}: no segment {index} "
                                     f"(it has {len(self.task.segments)})")
        self.next_segment = index

    def sleep(self, duration_s: float) -> None:
        """Give up the CPU when this segment's code returns, ready again after
        ``duration_s`` (``ttSleep``)."""
        self.sleep_until(self.now + duration_s)

    def sleep_until(self, time_s: float) -> None:
        """Give up the CPU when this segment's code returns, ready again at
        simulated time ``time_s`` (``ttSleepUntil``); a time not in the future
        does not block."""
        if not time_s > self.now:
            return
        node = self.task.node
        node.block(self, "sleep")
        # sleepers wake in the release phase, beside periodic releases
        node.sim.call_at(time_s, Phase.RELEASE, self._wake_from_sleep)

    def _wake_from_sleep(self) -> None:
        if self.blocked == "sleep" and not self.finished:
            self.task.node.wake(self)

    def kill(self) -> None:
        """End the job now (``ttKillJob``); its task's next queued job, if
        any, becomes ready."""
        self.task.node.kill(self)

    def set_abs_deadline(self, deadline_s: float) -> None:
        """Move this job's absolute deadline (``ttSetAbsDeadline``): EDF
        reorders at once, and the miss check and deadline handler follow."""
        if self.finished:
            raise SimulationError(f"{self!r} has finished: it has no deadline to set")
        self.deadline_abs_s = on_ns_grid(float(deadline_s))
        self.task.schedule_deadline_check(self)
        self.task.node.reschedule()

    def set_budget(self, budget_s: float) -> None:
        """Set the execution-time budget left (``ttSetBudget``); the WCET
        overrun handler, if any, fires when it is used up."""
        self.budget_s = float(budget_s)
        self.task.node.reschedule()

    def __repr__(self) -> str:
        return f"Job({self.task.source}#{self.index})"


def code_result_time(result: Any, source: str) -> float:
    """What the code of a RETURNED segment returned, read as TrueTime reads a
    code function's value: an execution time in seconds, or -1.0 for
    :data:`FINISHED` (any negative number also ends the job)."""
    if result is FINISHED:
        return -1.0
    if isinstance(result, (int, float)) and not isinstance(result, bool):
        value = float(result)
        if value == value and value != math.inf:
            return value
    raise SimulationError(f"{source}: segment code returned {result!r}, not an execution "
                          "time in seconds (its segment's time is RETURNED)")
