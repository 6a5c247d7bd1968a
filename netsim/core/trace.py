"""The trace: plain records of everything that happens in a run.

Records are small named tuples (time, kind, source, data) so that the logging
layer can write them to MCAP without knowing the kernel's classes.
"""
from __future__ import annotations

from typing import Any, Iterable, Iterator, NamedTuple


class TraceRecord(NamedTuple):
    """One thing that happened.

    Attributes
    ----------
    time_s : float
        Simulated time in seconds.
    kind : str
        What happened: ``release``, ``start``, ``preempt``, ``resume``,
        ``finish``, ``deadline_miss``, ``overrun``, ``sent``, ``tx_start``,
        ``delivered``, ``dropped``, ``stale``, ``sample``, ``meas`` (a
        measurement received), ``actuate``, ``disturbance``.
    source : str
        The component it happened in (``node/task``, a network name, a plant).
    data : dict
        Kind-specific fields, JSON-compatible (numbers, strings, lists).
    """

    time_s: float
    kind: str
    source: str
    data: dict[str, Any]

    @property
    def time_ns(self) -> int:
        """Simulated time in integer nanoseconds (what MCAP logs carry)."""
        return to_ns(self.time_s)


# NamedTuple's generated __new__ is a Python function; tuple.__new__ is not.
_new_record = tuple.__new__


def to_ns(time_s: float) -> int:
    """Seconds to integer nanoseconds, rounded to nearest."""
    return int(round(time_s * 1e9))


class Trace:
    """An append-only list of :class:`TraceRecord`.

    Parameters
    ----------
    enabled : bool
        Record anything at all; a disabled trace costs one attribute test.
    kinds : iterable of str, optional
        Record only these kinds (all when omitted).
    """

    def __init__(self, enabled: bool = True, kinds: Iterable[str] | None = None) -> None:
        self.enabled = enabled
        self.kinds = None if kinds is None else frozenset(kinds)
        self.records: list[TraceRecord] = []
        self._listeners: list[Any] = []

    def record(self, time_s: float, kind: str, source: str, data: dict[str, Any]) -> None:
        """Append a record (if enabled and of a wanted kind)."""
        if not self.enabled or (self.kinds is not None and kind not in self.kinds):
            return
        rec = _new_record(TraceRecord, (time_s, kind, source, data))
        self.records.append(rec)
        if self._listeners:
            for listener in self._listeners:
                listener(rec)

    def subscribe(self, listener: Any) -> None:
        """Call ``listener(record)`` for every new record (e.g. a live logger)."""
        self._listeners.append(listener)

    def of_kind(self, *kinds: str) -> list[TraceRecord]:
        """Records of the given kinds, in order."""
        wanted = set(kinds)
        return [r for r in self.records if r.kind in wanted]

    def __iter__(self) -> Iterator[TraceRecord]:
        return iter(self.records)

    def __len__(self) -> int:
        return len(self.records)
