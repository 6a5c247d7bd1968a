"""The trace: plain records of everything that happens in a run.

Records are small named tuples (time, kind, source, data) so that the logging
layer can write them to MCAP without knowing the kernel's classes.
"""
from __future__ import annotations

import gc
from typing import Any, Iterable, Iterator, Mapping, NamedTuple

from .simpy_adapter import NS_EXACT_BELOW, NS_ROUNDER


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


_INF = float("inf")

# the data fields of the records made on every job (Trace.add_row's rows)
JOB_FIELDS = ("job",)
JOB_CPU_FIELDS = ("job", "cpu")
FINISH_FIELDS = ("job", "response_s", "release_latency_s", "start_latency_s", "exec_s")


#: Half the grid (and a float's error on it): an event meant for time ``t``
#: runs within this of ``t``, so a protocol instant (a slot's start, a
#: frame's exact end) this close to ``now`` is now, and a medium times what
#: follows from that instant, not from ``now``: at a rate whose bit time is
#: not whole nanoseconds, timing from ``now`` drifts off the protocol's clock.
HALF_NS_S = 0.5e-9 + 1e-12
#: A time less than this after an instant on the grid rounds to that instant
#: (its nanosecond): a test that costs no conversion, for the usual case of a
#: protocol instant that float error alone puts off ``now``.
SAME_NS_S = 0.4e-9


def on_ns_grid(time_s: float) -> float:
    """``time_s`` rounded to the nanosecond grid of event times (infinite
    stays infinite): instants computed in different ways compare equal."""
    v = time_s * 1e9
    if -NS_EXACT_BELOW < v < NS_EXACT_BELOW:    # (round(v) / 1e9 without a call: NS_ROUNDER)
        return ((v + NS_ROUNDER) - NS_ROUNDER) / 1e9
    return round(v) / 1e9 if time_s != _INF else time_s


#: Items (a row's fields and values) staged before a drain is forced: a
#: trace that keeps or hands on its records in drains holds at most about
#: this many between two drains (memory stays flat), and a drain's batch
#: is large enough that its per-record loop, not its calls, is its cost.
DRAIN_ITEMS = 1 << 16


class Trace:
    """An append-only list of :class:`TraceRecord`, and the listeners that
    get the records: live ones, as each happens (a live view, a run's
    collector), and batched ones, in order in :meth:`drain` (a logger).

    By default every record stays in :attr:`records`. A run whose records
    stream to a logger keeps in memory only what is read after it
    (:meth:`retain`): memory then stays flat however long the run.

    Components record through :meth:`Simulation.record
    <netsim.core.kernel.Simulation.record>` (keyword fields, stamped with the
    current time), or :meth:`record` with the fields as a dict. The paths
    taken for every message and job test :attr:`enabled` and then call
    :meth:`add_row` with one flat tuple: ``(time_s, kind, source, fields,
    *values)``, ``fields`` a constant tuple of the data's keys.

    Records are staged flat: the items of every row follow each other in
    one list (a record given as a dict is the row ``(time_s, kind, source,
    None, data)``). :meth:`drain` turns the staged rows into
    :class:`TraceRecord` objects in one loop: it counts them (under
    :meth:`retain`), keeps those to keep in :attr:`records`, and hands them
    to the batched listeners. It runs when :attr:`records` (or a count) is
    read, when a batched listener asks (a logger, at its flushes), and when
    :data:`DRAIN_ITEMS` items are staged. Only a record of a kind that a
    live listener wants becomes a record at once, for that listener.

    While every record is kept and nobody listens, :meth:`add_row` is the
    staging list's own ``extend``: a record then costs no Python call, no
    dict and no object that outlives it (so none for the garbage collector
    to scan) until it is read.

    Parameters
    ----------
    enabled : bool
        Record anything at all; a disabled trace costs one attribute test.
    kinds : iterable of str, optional
        Record only these kinds (all when omitted).

    Attributes
    ----------
    enabled : bool
    kinds : frozenset of str or None
        As given (``kinds`` as a frozenset, None: all); either may be set,
        and takes effect at once.
    """

    #: Whether __init__ has set every attribute (_settle may run).
    _ready = False

    def __init__(self, enabled: bool = True, kinds: Iterable[str] | None = None) -> None:
        self.enabled = bool(enabled)
        self.kinds = None if kinds is None else frozenset(kinds)
        # the records drained so far (those kept), then the items of the rows
        # recorded since (turned into records by drain)
        self._records: list[TraceRecord] = []
        self._flat: list[Any] = []
        self._listeners: list[tuple[Any, frozenset[str] | None]] = []
        self._batched: list[tuple[Any, frozenset[str] | None]] = []
        # kind -> the live listeners that want it, in subscription order (built lazily)
        self._for_kind: dict[str, tuple[Any, ...]] = {}
        self._keep: dict[str, tuple[str, ...] | None] | None = None
        # records per (kind, source), kept from the first retain on: from then
        # on the kept records no longer say how many were made
        self._counting = False
        self._counts: dict[tuple[str, str], int] = {}
        self._settle()
        self._ready = True

    def _settle(self) -> None:
        # which kinds a live listener wants at once (all of them, or these)
        self._live_all = any(kinds is None for _, kinds in self._listeners)
        self._live_kinds = frozenset().union(
            *(kinds for _, kinds in self._listeners if kinds is not None))
        # whether a record is only staged: on, every kind, all kept, nobody listening
        self._plain = (self.enabled and self.kinds is None and self._keep is None
                       and not self._listeners and not self._batched)
        # then add_row is the staging list's own extend (a C call, no Python frame)
        self.add_row = self._flat.extend if self._plain else self._add_row

    def __getstate__(self) -> dict[str, Any]:
        # add_row may be a bound method of _flat: a copy must bind its own copy's
        state = self.__dict__.copy()
        del state["add_row"]
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        self.__dict__.update(state)
        self._settle()

    def __setattr__(self, name: str, value: Any) -> None:
        # enabled and kinds are plain attributes: enabled is read on every message
        # and job, and a property costs ~65 ns a read on CPython 3.11 (an
        # attribute ~11); so setting either, rare, is where they are checked
        # and the paths that depend on them settled
        if name == "enabled":
            value = bool(value)
        elif name == "kinds":
            value = None if value is None else frozenset(value)
        object.__setattr__(self, name, value)
        # (_ready, not a look in __dict__: reading __dict__ makes CPython keep the
        # attributes in a real dict, and every read of them slower)
        if (name == "enabled" or name == "kinds") and self._ready:
            self._settle()

    @property
    def records(self) -> list[TraceRecord]:
        """The records kept, in order: the trace's own list (do not modify
        it), brought up to date when this is read (:meth:`drain`), so read
        it again for the records made since."""
        if self._flat:
            self.drain()
        return self._records

    def drain(self) -> None:
        """Turn the rows staged since the last drain into records, in order,
        in one pass: count them (under :meth:`retain`), keep those to keep in
        :attr:`records`, then hand them to each batched listener (those of
        its kinds, as one list). A listener that records meanwhile stages
        rows for the next drain."""
        flat = self._flat
        if not flat:
            return
        batch: list[TraceRecord] | None = [] if self._batched else None
        if batch is not None:
            # a batched listener may record: into the list emptied here
            items = iter(flat.copy())
            flat.clear()        # in place: add_row may be its extend
        else:
            items = iter(flat)  # (nobody is called: read in place, cleared after)
        keep, counts, kept = self._keep, self._counts, self._records.append
        counting = self._counting
        # The records are acyclic: no collection is needed while they are
        # made, and one every 700 objects would rescan all made so far.
        collecting = gc.isenabled()
        gc.disable()
        try:
            # one pass over the items: zip(fields, items) takes exactly
            # len(fields) of them (zip stops at its first exhausted iterable)
            for time_s, kind, source, fields in zip(items, items, items, items):
                data = next(items) if fields is None else dict(zip(fields, items))
                record = _new_record(TraceRecord, (time_s, kind, source, data))
                if counting:
                    key = (kind, source)
                    counts[key] = counts.get(key, 0) + 1
                if keep is None:
                    kept(record)
                else:
                    if kind in keep:
                        wanted = keep[kind]
                        kept(record if wanted is None else _new_record(TraceRecord, (
                            time_s, kind, source, {f: data[f] for f in wanted if f in data})))
                if batch is not None:
                    batch.append(record)
        finally:
            if collecting:
                gc.enable()
            if batch is None:
                flat.clear()
        if batch:
            for listener, kinds in self._batched:
                listener(batch if kinds is None else [r for r in batch if r.kind in kinds])

    def record(self, time_s: float, kind: str, source: str, data: dict[str, Any]) -> None:
        """Append a record (if enabled and of a wanted kind); ``data`` becomes
        the record's own dict (not copied)."""
        if self._plain:
            self._flat.extend((time_s, kind, source, None, data))
        elif self.enabled and (self.kinds is None or kind in self.kinds):
            flat = self._flat
            flat.extend((time_s, kind, source, None, data))
            if self._live_all or kind in self._live_kinds:
                self._tell(time_s, kind, source, data)
            if len(flat) >= DRAIN_ITEMS:
                self.drain()

    def add_row(self, row: tuple) -> None:
        """Append the record ``row = (time_s, kind, source, fields, *values)``:
        its data is ``dict(zip(fields, values))``. The same as :meth:`record`,
        for the paths run for every message and job (replaced by the staging
        list's own ``extend`` while records are only staged, so nothing
        checks the row: ``fields`` must be a tuple of strings, and the row
        must hold exactly one value per field after it)."""
        self._add_row(row)

    def _add_row(self, row: tuple) -> None:
        kind = row[1]
        if self._plain:
            self._flat.extend(row)
        elif self.enabled and (self.kinds is None or kind in self.kinds):
            flat = self._flat
            flat.extend(row)
            if self._live_all or kind in self._live_kinds:
                self._tell(row[0], kind, row[2], dict(zip(row[3], row[4:])))
            if len(flat) >= DRAIN_ITEMS:
                self.drain()

    def _tell(self, time_s: float, kind: str, source: str, data: dict[str, Any]) -> None:
        """Hand the record just staged to the live listeners of its kind."""
        record = _new_record(TraceRecord, (time_s, kind, source, data))
        listeners = self._for_kind.get(kind)
        if listeners is None:
            listeners = self._for_kind[kind] = tuple(
                f for f, kinds in self._listeners if kinds is None or kind in kinds)
        for listener in listeners:
            listener(record)

    def retain(self, keep: Mapping[str, Iterable[str] | None] | None) -> None:
        """From now on keep in :attr:`records` only the records of the kinds
        in ``keep``, each with only the data fields named (None: all of
        them); every record is still counted (:meth:`count`) and handed whole
        to the listeners. ``keep=None`` keeps everything again (what was
        trimmed stays trimmed, and counted)."""
        self.drain()        # what was recorded before is kept as it was asked then
        self._keep = None if keep is None else {
            k: None if f is None else tuple(f) for k, f in keep.items()}
        if self._keep is not None:
            records = self._records
            if not self._counting:      # from now on the records do not say: count them
                self._counting = True
                for r in records:
                    key = (r.kind, r.source)
                    self._counts[key] = self._counts.get(key, 0) + 1
            records[:] = [r for r in records if r.kind in self._keep]
        self._settle()

    def count(self, kind: str, source: str | None = None) -> int:
        """Records of ``kind`` (from ``source``, or any) so far, kept or not."""
        if not self._counting:
            return sum(1 for r in self.records
                       if r.kind == kind and (source is None or r.source == source))
        self.drain()
        if source is not None:
            return self._counts.get((kind, source), 0)
        return sum(n for (k, _), n in self._counts.items() if k == kind)

    def sources(self, kind: str) -> list[str]:
        """The sources that recorded ``kind`` so far, sorted."""
        if not self._counting:
            return sorted({r.source for r in self.records if r.kind == kind})
        self.drain()
        return sorted({s for (k, s) in self._counts if k == kind})

    def subscribe(self, listener: Any, kinds: Iterable[str] | None = None,
                  batched: bool = False) -> None:
        """Hand the records made from now on (or only those of ``kinds``) to
        ``listener``, in the order listeners subscribed: live,
        ``listener(record)`` as each record is made (a live view, a
        collector the run reads); or ``batched``, ``listener(records)`` with
        a list of them in :meth:`drain`, in order (a logger: no call per
        record, and the listener can :meth:`drain` whenever it must be up to
        date, as at a flush)."""
        self.drain()        # the records made so far are not the new listener's
        entry = (listener, None if kinds is None else frozenset(kinds))
        (self._batched if batched else self._listeners).append(entry)
        self._for_kind.clear()
        self._settle()

    def of_kind(self, *kinds: str) -> list[TraceRecord]:
        """Records of the given kinds, in order (those kept: :meth:`retain`)."""
        wanted = set(kinds)
        return [r for r in self.records if r.kind in wanted]

    def __iter__(self) -> Iterator[TraceRecord]:
        return iter(self.records)

    def __len__(self) -> int:
        return len(self.records)
