"""Segments, the pieces of a task's code, and the statistics of a task's jobs."""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable

from .exectime import ExecutionTime, as_exec_time
from .jobs import Job

__all__ = ["Segment", "SegmentCode", "TaskStats"]

#: Segment code: called with its job; returns None (the segment's model
#: gives the time), an execution time in seconds, or FINISHED (:mod:`.jobs`).
SegmentCode = Callable[[Job], Any]


@dataclass(frozen=True)
class Segment:
    """A piece of task code and its execution-time model.

    Parameters
    ----------
    code : callable(job), optional
        Runs when the segment starts; None for pure computation time.
        Returning FINISHED ends the job (:mod:`.jobs`).
    exec_time : ExecutionTime or float
        CPU time the segment then takes (seconds, or a model), or
        :data:`~netsim.core.exectime.RETURNED`: whatever the code returns.
    """

    code: SegmentCode | None = None
    exec_time: ExecutionTime | float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "exec_time", as_exec_time(self.exec_time))


@dataclass
class TaskStats:
    """What happened to a task's jobs: counters, and TrueTime's task logs
    (one entry per finished job, in finishing order)."""

    released: int = 0
    finished: int = 0
    deadline_misses: int = 0
    overruns: int = 0
    skipped: int = 0
    killed: int = 0
    wcet_overruns: int = 0
    #: finish - arrival (TrueTime's response-time log)
    response_times_s: list[float] = field(default_factory=list)
    #: ready - arrival: time queued behind an unfinished job (release latency)
    release_latencies_s: list[float] = field(default_factory=list)
    #: start - arrival (start latency)
    start_latencies_s: list[float] = field(default_factory=list)
    #: CPU time used, context switches included (execution-time log)
    exec_times_s: list[float] = field(default_factory=list)

    @property
    def max_response_s(self) -> float:
        """Largest measured response time (finish - release)."""
        return max(self.response_times_s, default=math.nan)


