"""Segments, the pieces of a task's code, and the statistics of a task's jobs."""
from __future__ import annotations

import math
from array import array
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


class FloatLog(array):
    """A log of floats, one per job: 8 bytes an entry (a list of floats takes
    32), since a task's logs grow with the run; it compares equal to any
    sequence of the same values (``stats.response_times_s == [0.011]``)."""

    def __new__(cls, *args: Any) -> "FloatLog":
        # array's pickling passes the typecode first; plain use passes values only
        if args and isinstance(args[0], str):
            return super().__new__(cls, *args)
        return super().__new__(cls, "d", *args)

    def __eq__(self, other: object) -> bool:
        try:
            return list(self) == list(other)   # type: ignore[call-overload]
        except TypeError:
            return NotImplemented

    __hash__ = None   # type: ignore[assignment]

    def __copy__(self) -> "FloatLog":
        return FloatLog(self)

    def __deepcopy__(self, memo: dict) -> "FloatLog":
        return FloatLog(self)

    def __getitem__(self, index: Any) -> Any:
        item = super().__getitem__(index)
        return FloatLog(item) if isinstance(index, slice) else item

    def __repr__(self) -> str:
        return f"FloatLog({list(self)!r})"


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
    response_times_s: FloatLog = field(default_factory=FloatLog)
    #: ready - arrival: time queued behind an unfinished job (release latency)
    release_latencies_s: FloatLog = field(default_factory=FloatLog)
    #: start - arrival (start latency)
    start_latencies_s: FloatLog = field(default_factory=FloatLog)
    #: CPU time used, context switches included (execution-time log)
    exec_times_s: FloatLog = field(default_factory=FloatLog)

    @property
    def max_response_s(self) -> float:
        """Largest measured response time (finish - release)."""
        return max(self.response_times_s, default=math.nan)


