"""Tasks, segments and jobs, as in TrueTime's kernel block.

A task's code is a sequence of :class:`Segment`. When a segment starts on the
CPU its code runs (instantly, in simulated time); the CPU is then busy for the
segment's execution time, preemptibly, before the next segment starts. So what
a segment's code does (read a sensor, send a message, set an actuator) happens
at the start of that segment, as in TrueTime: a controller is written as
"compute" (its execution time) followed by "output".
"""
from __future__ import annotations

import math
import time
from collections import deque
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, Callable, Iterable, Sequence

from ..errors import ConfigurationError, SimulationError
from .exectime import ExecutionTime, as_exec_time
from .kernel import Phase

if TYPE_CHECKING:
    from .node import Node

SegmentCode = Callable[["Job"], Any]


@dataclass(frozen=True)
class Segment:
    """A piece of task code and its execution-time model.

    Parameters
    ----------
    code : callable(job), optional
        Runs when the segment starts; None for pure computation time.
    exec_time : ExecutionTime or float
        CPU time the segment then takes (seconds, or a model).
    """

    code: SegmentCode | None = None
    exec_time: ExecutionTime | float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "exec_time", as_exec_time(self.exec_time))


@dataclass
class TaskStats:
    """What happened to a task's jobs."""

    released: int = 0
    finished: int = 0
    deadline_misses: int = 0
    overruns: int = 0
    skipped: int = 0
    response_times_s: list[float] = field(default_factory=list)

    @property
    def max_response_s(self) -> float:
        """Largest measured response time (finish - release)."""
        return max(self.response_times_s, default=math.nan)


class Job:
    """One release of a task.

    Attributes
    ----------
    task : Task
    index : int
        Release number of the task, from 0.
    release_s, deadline_abs_s : float
        Release time and absolute deadline.
    message : Any
        What released it (the packet or item posted), or None.
    data : dict
        Scratch space shared by the job's segments.
    """

    __slots__ = ("task", "index", "seq", "release_s", "deadline_abs_s", "message",
                 "data", "segment", "remaining_s", "segment_started", "started",
                 "finished", "start_s", "finish_s", "missed")

    def __init__(self, task: "Task", index: int, seq: int, release_s: float,
                 message: Any) -> None:
        self.task = task
        self.index = index
        self.seq = seq
        self.release_s = release_s
        self.deadline_abs_s = release_s + task.deadline_s
        self.message = message
        self.data: dict[str, Any] = {}
        self.segment = 0
        self.remaining_s = 0.0
        self.segment_started = False
        self.started = False
        self.finished = False
        self.start_s = math.nan
        self.finish_s = math.nan
        self.missed = False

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

    def __repr__(self) -> str:
        return f"Job({self.task.source}#{self.index})"


class Task:
    """Base of periodic and event-triggered tasks.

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
    """

    def __init__(self, name: str, segments: Sequence[Segment] | Segment | SegmentCode,
                 priority: int = 0, deadline_s: float = math.inf,
                 exec_time: ExecutionTime | float = 0.0, on_overrun: str = "queue") -> None:
        if isinstance(segments, Segment):
            segments = [segments]
        elif callable(segments):
            segments = [Segment(segments, exec_time)]
        self.segments: tuple[Segment, ...] = tuple(segments)
        if not self.segments:
            raise ConfigurationError(f"task {name!r} has no segments")
        if on_overrun not in ("queue", "skip"):
            raise ConfigurationError(f"on_overrun must be 'queue' or 'skip', got {on_overrun!r}")
        if not deadline_s > 0:
            raise ConfigurationError(f"task {name!r}: deadline must be positive, got {deadline_s}")
        self.name = name
        self.priority = priority
        self.deadline_s = float(deadline_s)
        self.on_overrun = on_overrun
        self.state: dict[str, Any] = {}
        self.stats = TaskStats()
        self.node: "Node" = None  # type: ignore[assignment]  # set by Node.add_task
        self.source = name
        self._pending: deque[Job] = deque()
        self._needs_wall = any(s.exec_time.needs_wall_time for s in self.segments)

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
        sim = node.sim
        now = sim.now
        stats = self.stats
        index = stats.released
        stats.released += 1
        if self._pending:
            stats.overruns += 1
            sim.record("overrun", self.source, job=index, pending=self._pending[0].index)
            if self.on_overrun == "skip":
                stats.skipped += 1
                return None
        job = Job(self, index, node.next_job_seq(), now, message)
        sim.record("release", self.source, job=index)
        if job.deadline_abs_s != math.inf:
            sim.call_at(job.deadline_abs_s, Phase.DEADLINE, self._check_deadline, job)
        self._pending.append(job)
        if len(self._pending) == 1:
            node.submit(job)
        return job

    def _check_deadline(self, job: Job) -> None:
        # A job that float round-off makes end a picosecond late meets it.
        if not job.finished and not self.node.finishes_within(job, 1e-12):
            job.missed = True
            self.stats.deadline_misses += 1
            self.node.sim.record("deadline_miss", self.source, job=job.index,
                                 deadline_s=job.deadline_abs_s)

    def run_segment(self, job: Job) -> float:
        """Run ``job``'s current segment's code (its node calls this when the
        segment starts); return the segment's execution time."""
        seg = self.segments[job.segment]
        if self._needs_wall and seg.exec_time.needs_wall_time:
            t0 = time.perf_counter()
            if seg.code is not None:
                seg.code(job)
            wall = time.perf_counter() - t0
        else:
            if seg.code is not None:
                seg.code(job)
            wall = 0.0
        return seg.exec_time.sample(self._rng, wall)

    def job_finished(self, job: Job) -> Job | None:
        """Bookkeeping at a job's end (its node calls this); returns the
        task's next queued job."""
        stats = self.stats
        stats.finished += 1
        stats.response_times_s.append(job.finish_s - job.release_s)
        self._pending.popleft()
        return self._pending[0] if self._pending else None


class PeriodicTask(Task):
    """A task released at ``offset_s + k * period_s`` of its node's clock.

    The relative deadline defaults to the period.
    """

    def __init__(self, name: str, segments: Sequence[Segment] | Segment | SegmentCode,
                 period_s: float, offset_s: float = 0.0, priority: int = 0,
                 deadline_s: float | None = None,
                 exec_time: ExecutionTime | float = 0.0, on_overrun: str = "queue",
                 until_s: float = math.inf) -> None:
        if not period_s > 0:
            raise ConfigurationError(f"task {name!r}: period must be positive, got {period_s}")
        super().__init__(name, segments, priority,
                         period_s if deadline_s is None else deadline_s,
                         exec_time, on_overrun)
        self.period_s = float(period_s)
        self.offset_s = float(offset_s)
        self.until_s = until_s

    def release_time(self, k: int) -> float:
        """Simulated time of the k-th release (through the node's clock)."""
        return self.node.clock.simulated(self.offset_s + k * self.period_s)

    def _start(self) -> None:
        k = 0
        # The first release at or after the node's current time (clock offsets
        # may put early releases before zero).
        now = self.node.sim.now
        while self.release_time(k) < now - 1e-12:
            k += 1
        self._k0 = k
        self.node.sim.call_at(self.release_time(k), Phase.RELEASE, self._tick, k)

    def _tick(self, k: int) -> None:
        self.release()
        t_next = self.release_time(k + 1)
        if t_next <= self.until_s:
            self.node.sim.call_at(t_next, Phase.RELEASE, self._tick, k + 1)


class EventTask(Task):
    """A task released by events: posts to mailboxes it listens to, or
    :meth:`trigger` from other tasks.

    Parameters
    ----------
    triggers : iterable of str
        Names of mailboxes (network ports) of its node that release it.
    """

    def __init__(self, name: str, segments: Sequence[Segment] | Segment | SegmentCode,
                 triggers: Iterable[str] = (), priority: int = 0,
                 deadline_s: float = math.inf,
                 exec_time: ExecutionTime | float = 0.0, on_overrun: str = "queue") -> None:
        super().__init__(name, segments, priority, deadline_s, exec_time, on_overrun)
        self.triggers = tuple(triggers)

    def _start(self) -> None:
        for name in self.triggers:
            self.node.mailbox(name).subscribe(self)

    def trigger(self, message: Any = None) -> Job | None:
        """Release a job now (from another task's code, say)."""
        return self.release(message)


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
