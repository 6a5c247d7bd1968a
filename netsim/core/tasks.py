"""Tasks, segments and jobs, as in TrueTime's kernel block.

A task's code is a sequence of :class:`Segment`. When a segment starts on the
CPU its code runs (instantly, in simulated time); the CPU is then busy for the
segment's execution time, preemptibly, before the next segment starts. So what
a segment's code does (read a sensor, send a message, set an actuator) happens
at the start of that segment, as in TrueTime: a controller is written as
"compute" (its execution time) followed by "output". How segment code steers
its job (its own execution time, sleeping, loops) is in :mod:`.jobs`.

Attributes changed while running (TrueTime's ``ttSetX``) take effect as
follows: ``priority`` at once (the node decides again); ``deadline_s`` and
``wcet_s`` from the next job on (the job running keeps its absolute
deadline and budget: :meth:`~netsim.core.jobs.Job.set_abs_deadline`,
:meth:`~netsim.core.jobs.Job.set_budget` change those); ``period_s`` from the
next release on, which comes one new period after the last release (or now,
if that is already past: a release is never back-dated).

Why this module is long: the base task holds what every kind of task shares
(release and queueing of jobs, deadline and budget checks, overrun and
server hooks, the task logs); periodic and event tasks are small subclasses
of it, and splitting them off would leave the base without its users.
"""
from __future__ import annotations

import math
import time
from collections import deque
from typing import TYPE_CHECKING, Any, Callable, Iterable, Sequence

from ..errors import ConfigurationError, SimulationError
from .exectime import RETURNED, ExecutionTime
from .jobs import FINISHED, Job, code_result_time
from .kernel import Phase
from .segments import Segment, SegmentCode, TaskStats
from .trace import JOB_FIELDS as _JOB

if TYPE_CHECKING:
    from .node import Node

__all__ = ["FINISHED", "EventTask", "Job", "PeriodicTask", "Segment", "SegmentCode", "Task",
           "TaskStats", "make_task", "segments_of"]

# Phase members as module constants: looking one up on the enum goes through
# EnumType.__getattr__'s slow attribute hook (~0.15 us), for every job or message.
_RELEASE, _DEADLINE = Phase.RELEASE, Phase.DEADLINE


class Task:
    """Base of periodic and event-triggered tasks, and of interrupt handlers.

    Parameters
    ----------
    name : str
    segments : sequence of Segment, a Segment, or a callable
        The task's code. A callable becomes one segment with ``exec_time``.
    priority : int
        Fixed priority (smaller is more urgent); tie-breaker for other policies.
    deadline_s : float
        Relative deadline (infinite: never missed).
    exec_time : ExecutionTime or float
        Used only when ``segments`` is a single callable.
    on_overrun : {"queue", "skip"}
        A release while a previous job is unfinished is an *overrun*; the new
        job is queued behind it (TrueTime's behaviour) or skipped.
    wcet_s : float
        Worst-case execution time: each job's execution-time budget
        (infinite: never overrun). A job that uses it up is a WCET overrun
        (traced ``wcet_overrun``, and :attr:`wcet_handler` is invoked).

    Attributes
    ----------
    deadline_handler : Handler or None
        Invoked with the job as its message when a job misses its deadline
        (``ttAttachDLHandler``).
    wcet_handler : Handler or None
        Invoked with the job when it uses up its budget (``ttAttachWCETHandler``).
    cpu : int or None
        The CPU its jobs run on, from 0, on a node with several CPUs
        (``ttSetCPUAffinity``, which counts from 1); None (the default): any
        CPU (global scheduling).
    """

    #: Interrupt handlers (:class:`~netsim.core.handlers.Handler`) run above every task.
    is_handler: bool = False
    #: False: a started job keeps the CPU until it ends or blocks (``ttNonPreemptible``).
    preemptible: bool = True

    def __init__(self, name: str, segments: Sequence[Segment] | Segment | SegmentCode,
                 priority: int = 0, deadline_s: float = math.inf,
                 exec_time: ExecutionTime | float = 0.0, on_overrun: str = "queue",
                 wcet_s: float = math.inf) -> None:
        if isinstance(segments, Segment):
            segments = [segments]
        elif callable(segments):
            segments = [Segment(segments, exec_time)]
        self.segments: tuple[Segment, ...] = tuple(segments)
        if not self.segments:
            raise ConfigurationError(f"task {name!r} has no segments")
        if on_overrun not in ("queue", "skip"):
            raise ConfigurationError(f"on_overrun must be 'queue' or 'skip', got {on_overrun!r}")
        self.name = name
        self.node: "Node" = None  # type: ignore[assignment]  # set by Node.add_task
        self._priority = priority
        self._deadline_s = _positive(name, "deadline", deadline_s)
        self._wcet_s = _positive(name, "WCET", wcet_s)
        self.on_overrun = on_overrun
        self.state: dict[str, Any] = {}
        self.stats = TaskStats()
        self.source = name
        self.deadline_handler: Any = None
        self.wcet_handler: Any = None
        #: The bandwidth server it is attached to (:mod:`.servers`), if any.
        self.server: Any = None
        self._pending: deque[Job] = deque()
        self._cpu: int | None = None
        self._needs_wall = any(s.exec_time.needs_wall_time for s in self.segments)

    # -- attributes that may change while running (ttSetX) ---------------------
    @property
    def priority(self) -> int:
        """Fixed priority; setting it reorders the node's ready jobs at once
        (``ttSetPriority``)."""
        return self._priority

    @priority.setter
    def priority(self, value: int) -> None:
        self._priority = value
        if self.node is not None:
            self.node.reschedule()

    @property
    def cpu(self) -> int | None:
        """The CPU its jobs run on (None: any); setting it takes effect at
        once, moving a running job if it must (``ttSetCPUAffinity``)."""
        return self._cpu

    @cpu.setter
    def cpu(self, value: int | None) -> None:
        if value is not None:
            cpus = self.node.cpus if self.node is not None else 64
            if isinstance(value, bool) or not isinstance(value, int) or not 0 <= value < cpus:
                raise ConfigurationError(f"task {self.name!r}: cpu must be None or an integer "
                                         f"from 0 to {cpus - 1}, got {value!r}")
        self._cpu = value
        if self.node is not None:
            self.node.reschedule()

    @property
    def deadline_s(self) -> float:
        """Relative deadline; a new value applies from the next job on
        (``ttSetDeadline``), and deadline-monotonic nodes reorder at once."""
        return self._deadline_s

    @deadline_s.setter
    def deadline_s(self, value: float) -> None:
        self._deadline_s = _positive(self.name, "deadline", value)
        if self.node is not None:
            self.node.reschedule()

    @property
    def wcet_s(self) -> float:
        """Worst-case execution time: the budget of each new job (``ttSetWCET``;
        the running job keeps its budget)."""
        return self._wcet_s

    @wcet_s.setter
    def wcet_s(self, value: float) -> None:
        self._wcet_s = _positive(self.name, "WCET", value)

    # -- wiring -----------------------------------------------------------
    def attach(self, node: "Node") -> None:
        """Called once by :meth:`Node.add_task`: the task now runs on ``node``."""
        self.node = node
        self.source = f"{node.name}/{self.name}"
        self._rng = node.sim.rng(f"task/{self.source}/exec")
        self._start()

    def _start(self) -> None:
        """Hook: schedule the first release (periodic tasks)."""

    # -- jobs -------------------------------------------------------------
    def release(self, message: Any = None) -> Job | None:
        """Release a job now; returns it, or None if skipped on overrun."""
        node = self.node
        if node is None:
            raise SimulationError(f"task {self.name!r} is not on a node")
        if not node.alive:
            return None                 # a stopped node releases nothing
        sim = node.sim
        stats = self.stats
        index = stats.released
        stats.released += 1
        if self._pending:
            stats.overruns += 1
            sim.record("overrun", self.source, job=index, pending=self._pending[0].index)
            if self.on_overrun == "skip":
                stats.skipped += 1
                return None
        now = sim.now
        job = Job(self, index, node.next_job_seq(), now, message, self._deadline_s,
                  self._wcet_s)
        trace = sim.trace
        if trace.enabled:
            trace.add_row((now, "release", self.source, _JOB, index))
        if self.server is not None:
            self.server.arrival(job)   # a TBS sets the job's deadline here
        if job.deadline_abs_s != math.inf:
            sim.call_at(job.deadline_abs_s, _DEADLINE, self._check_deadline, job)
        self._pending.append(job)
        if len(self._pending) == 1:
            node.submit(job)
        return job

    @property
    def current_job(self) -> Job | None:
        """The task's active job (the oldest unfinished one), if any."""
        return self._pending[0] if self._pending else None

    def kill_job(self) -> bool:
        """Kill the active job, if any (``ttKillJob``); returns whether there was one."""
        job = self.current_job
        if job is None:
            return False
        job.kill()
        return True

    def schedule_deadline_check(self, job: Job) -> None:
        """Check ``job`` against its (moved) absolute deadline when it comes."""
        if job.deadline_abs_s != math.inf:
            sim = self.node.sim
            sim.call_at(max(job.deadline_abs_s, sim.now), Phase.DEADLINE,
                        self._check_deadline, job)

    def _check_deadline(self, job: Job) -> None:
        # A check left behind by a deadline that moved later waits for the new one.
        if job.finished or job.missed or self.node.sim.now < job.deadline_abs_s - 1e-12:
            return
        # A job that float round-off makes end a picosecond late meets it.
        if self.node.finishes_within(job, 1e-12):
            return
        job.missed = True
        self.stats.deadline_misses += 1
        self.node.sim.record("deadline_miss", self.source, job=job.index,
                             deadline_s=job.deadline_abs_s)
        if self.deadline_handler is not None:
            self.deadline_handler.trigger(job)

    def wcet_overrun(self, job: Job) -> None:
        """Its node calls this when ``job`` has used up its budget."""
        self.stats.wcet_overruns += 1
        self.node.sim.record("wcet_overrun", self.source, job=job.index,
                             budget_s=self.wcet_s)
        if self.wcet_handler is not None:
            self.wcet_handler.trigger(job)

    def run_segment(self, job: Job) -> float:
        """Run ``job``'s current segment's code (its node calls this when the
        segment starts); return the segment's execution time, or a negative
        number when the code ended the job (:data:`FINISHED`)."""
        seg = self.segments[job.segment]
        job.next_segment = job.segment + 1
        code = seg.code
        if self._needs_wall and seg.exec_time.needs_wall_time:
            t0 = time.perf_counter()
            result = code(job) if code is not None else None
            wall = time.perf_counter() - t0
        else:
            result = code(job) if code is not None else None
            wall = 0.0
        if result is FINISHED:
            return -1.0
        model = seg.exec_time
        if model is RETURNED:
            return code_result_time(result, self.source)
        fixed_s = model.constant_s
        return fixed_s if fixed_s is not None else model.sample(self._rng, wall)

    def job_finished(self, job: Job) -> Job | None:
        """Bookkeeping at a job's end (its node calls this); returns the
        task's next queued job."""
        stats = self.stats
        stats.finished += 1
        stats.response_times_s.append(job.finish_s - job.release_s)
        stats.release_latencies_s.append(job.ready_s - job.release_s)
        stats.start_latencies_s.append(job.start_s - job.release_s)
        stats.exec_times_s.append(job.exec_s)
        return self._next_job(job)

    def job_killed(self, job: Job) -> Job | None:
        """Bookkeeping when a job is killed; returns the task's next queued job."""
        self.stats.killed += 1
        return self._next_job(job)

    def _next_job(self, job: Job) -> Job | None:
        if self.server is not None:
            self.server.departure(job)
        pending = self._pending
        pending.remove(job)
        if not pending:
            return None
        nxt = pending[0]
        if not nxt.started:
            nxt.ready_s = self.node.sim.now
        return nxt


def _positive(name: str, what: str, value: float) -> float:
    if not value > 0:
        raise ConfigurationError(f"task {name!r}: {what} must be positive, got {value}")
    return float(value)


class PeriodicTask(Task):
    """A task released at ``offset_s + k * period_s`` of its node's clock.

    The relative deadline defaults to the period. Setting :attr:`period_s`
    while running moves the releases after the next one (``ttSetPeriod``:
    module docstring).
    """

    def __init__(self, name: str, segments: Sequence[Segment] | Segment | SegmentCode,
                 period_s: float, offset_s: float = 0.0, priority: int = 0,
                 deadline_s: float | None = None,
                 exec_time: ExecutionTime | float = 0.0, on_overrun: str = "queue",
                 until_s: float = math.inf, wcet_s: float = math.inf) -> None:
        if not period_s > 0:
            raise ConfigurationError(f"task {name!r}: period must be positive, got {period_s}")
        super().__init__(name, segments, priority,
                         period_s if deadline_s is None else deadline_s,
                         exec_time, on_overrun, wcet_s)
        self._period_s = float(period_s)
        self.offset_s = float(offset_s)
        self.until_s = until_s
        # releases are anchor_local + (k - anchor_k) * period on the local clock
        self._anchor_local_s = self.offset_s
        self._anchor_k = 0
        self._last_k: int | None = None
        self._generation = 0

    @property
    def period_s(self) -> float:
        """The period; a new value applies after the next release (module docstring)."""
        return self._period_s

    @period_s.setter
    def period_s(self, value: float) -> None:
        if not value > 0:
            raise ConfigurationError(f"task {self.name!r}: period must be positive, got {value}")
        value = float(value)
        if self.node is None or self._last_k is None:
            # no release yet: the first stays at the offset, the rest follow the new period
            self._period_s = value
            return
        k = self._last_k
        last_local = self._anchor_local_s + (k - self._anchor_k) * self._period_s
        self._period_s = value
        self._anchor_local_s, self._anchor_k = last_local, k
        sim = self.node.sim
        t_next = self.release_time(k + 1)
        if t_next < sim.now:
            # the new period has already elapsed since the last release: release now,
            # and count the grid from here
            self._anchor_local_s, self._anchor_k = self.node.clock.local(sim.now), k + 1
            t_next = sim.now
        self._generation += 1
        if t_next <= self.until_s:
            sim.call_at(t_next, Phase.RELEASE, self._tick, k + 1, self._generation)

    def release_time(self, k: int) -> float:
        """Simulated time of the k-th release (through the node's clock)."""
        return self.node.clock.simulated(self._anchor_local_s
                                         + (k - self._anchor_k) * self._period_s)

    def _start(self) -> None:
        k = 0
        # The first release at or after the node's current time (clock offsets
        # may put early releases before zero).
        now = self.node.sim.now
        while self.release_time(k) < now - 1e-12:
            k += 1
        self._k0 = k
        self.node.sim.call_at(self.release_time(k), Phase.RELEASE, self._tick, k,
                              self._generation)

    def _tick(self, k: int, generation: int) -> None:
        if generation != self._generation or not self.node.alive:
            return  # the period changed since this release was scheduled, or it stopped
        self._last_k = k
        self.release()
        t_next = self.release_time(k + 1)
        if t_next <= self.until_s:
            self.node.sim.call_at(t_next, _RELEASE, self._tick, k + 1, generation)


class EventTask(Task):
    """A task released by events: posts to mailboxes it listens to, or
    :meth:`trigger` from other tasks (``ttCreateTask`` with ``ttCreateJob``).

    Parameters
    ----------
    triggers : iterable of str
        Names of mailboxes (network ports) of its node that release it
        (``ttAttachNetworkHandler`` with a task).
    """

    def __init__(self, name: str, segments: Sequence[Segment] | Segment | SegmentCode,
                 triggers: Iterable[str] = (), priority: int = 0,
                 deadline_s: float = math.inf,
                 exec_time: ExecutionTime | float = 0.0, on_overrun: str = "queue",
                 wcet_s: float = math.inf) -> None:
        super().__init__(name, segments, priority, deadline_s, exec_time, on_overrun, wcet_s)
        self.triggers = tuple(triggers)

    def _start(self) -> None:
        for name in self.triggers:
            self.node.mailbox(name).subscribe(self)

    def trigger(self, message: Any = None) -> Job | None:
        """Release a job now (from another task's code, say)."""
        return self.release(message)


def segments_of(code: Callable[[int, Job], Any], count: int) -> list[Segment]:
    """``count`` segments that call a TrueTime-style code function
    ``code(segment, job)`` with the segment's number (1-based, as TrueTime
    numbers them) and take the execution time it returns (:data:`RETURNED`;
    negative or FINISHED ends the job)."""
    return [Segment(lambda job, k=k: code(k, job), RETURNED) for k in range(1, count + 1)]


def make_task(name: str, segments: Sequence[Segment], *, period_s: float | None,
              offset_s: float = 0.0, triggers: Iterable[str] = (), priority: int = 0,
              deadline_s: float | None = None) -> Task:
    """A :class:`PeriodicTask` if ``period_s`` is given, else an
    :class:`EventTask` released by posts to ``triggers`` (the building
    blocks' two modes)."""
    if period_s is not None:
        return PeriodicTask(name, segments, period_s, offset_s, priority, deadline_s)
    return EventTask(name, segments, triggers, priority,
                     math.inf if deadline_s is None else deadline_s)
