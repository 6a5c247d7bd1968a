"""What a run's metrics and figures read of its trace, collected as the
records happen, in flat arrays (8 bytes a number, against about 70 for a
record kept whole): the robots' states and inputs, the actuators' inputs,
each plan's instant, nominal state and the state it planned from, each
QP's fallback flag. With it the trace keeps no record in memory
(``Run.trace_needs``), so memory stays flat however long a run is."""
from __future__ import annotations

from array import array
from typing import Iterable, Iterator

import numpy as np

from netsim.core.trace import TraceRecord

#: A plan as the metrics read it: (state_time_s, x_hat, x), None where
#: absent: the instant of the state the plan started from, its nominal state
#: x̂ and that state x (a measurement, a prediction or an estimate).
Plan = tuple[float | None, np.ndarray | None, np.ndarray | None]


class RunRecords:
    """A trace listener (``sim.trace.subscribe(records.on_record, RunRecords.KINDS)``).

    Parameters
    ----------
    robots : iterable of str
        The sources of the ``state`` records (one per robot).
    """

    def __init__(self, robots: Iterable[str]) -> None:
        #: robot -> (t, x flat, u flat) of its ``state`` records
        self.states: dict[str, tuple[array, array, array]] = {
            name: (array("d"), array("d"), array("d")) for name in robots}
        #: source -> the ``u`` of its ``actuate`` records, flat
        self.actuated: dict[str, array] = {}
        #: source -> each ``qp`` record's fallback flag (0 or 1)
        self.fallbacks: dict[str, bytearray] = {}
        # source -> (state_time_s or NaN, x_hat flat, each x_hat's length (0:
        # none), x flat, each x's length; a centralised plan's x is the whole
        # state, so a length can pass 255)
        self._plans: dict[str, tuple[array, array, array, array, array]] = {}

    #: The record kinds :meth:`on_record` reads (``subscribe(on_record, KINDS)``).
    KINDS = frozenset({"state", "actuate", "qp", "plan"})

    def on_record(self, r: TraceRecord) -> None:
        kind = r.kind
        if kind == "state":
            cols = self.states.get(r.source)
            if cols is not None:
                cols[0].append(r.time_s)
                cols[1].extend(r.data["x"])
                cols[2].extend(r.data["u"])
        elif kind == "actuate":
            self.actuated.setdefault(r.source, array("d")).extend(
                np.asarray(r.data["u"], float).reshape(-1).tolist())
        elif kind == "qp":
            self.fallbacks.setdefault(r.source, bytearray()).append(
                1 if r.data.get("fallback") else 0)
        elif kind == "plan":
            data = r.data
            t = data.get("state_time_s")
            cols = self._plans.get(r.source)
            if cols is None:
                cols = self._plans[r.source] = (array("d"), array("d"), array("I"),
                                                array("d"), array("I"))
            cols[0].append(float("nan") if t is None else t)
            for at, name in ((1, "x_hat"), (3, "x")):
                x = data.get(name)
                cols[at + 1].append(0 if x is None else len(x))
                if x is not None:
                    cols[at].extend(x)

    def plans(self) -> dict[str, "PlanRows"]:
        """Every source's plans, in order (each a :class:`PlanRows`: made as
        they are read, so that the metrics' passes over them hold one plan's
        arrays at a time, not every plan's: 6.7 MB on a 600 s 6.4 run)."""
        return {source: PlanRows(*cols) for source, cols in self._plans.items()}

    def actuated_inputs(self, source: str, m: int) -> np.ndarray:
        """(K, m): the inputs ``source``'s actuator applied."""
        return np.array(self.actuated.get(source, array("d")), float).reshape(-1, m)

    def fallback_flags(self) -> dict[str, list[bool]]:
        return {s: [bool(f) for f in flags] for s, flags in self.fallbacks.items()}


class PlanRows:
    """One source's plans, read from :class:`RunRecords`' flat arrays: each
    pass (``iter``) makes its :data:`Plan` tuples one by one."""

    def __init__(self, t: array, x_hat: array, w_hat: array, x: array, w_x: array) -> None:
        self._cols = (t, x_hat, w_hat, x, w_x)

    def __len__(self) -> int:
        return len(self._cols[0])

    def __iter__(self) -> Iterator[Plan]:
        t, x_hat, w_hat, x, w_x = self._cols
        at_hat = at_x = 0
        for ti, wh, wx in zip(t, w_hat, w_x):
            yield (None if ti != ti else ti,
                   None if not wh else np.asarray(x_hat[at_hat:at_hat + wh], float),
                   None if not wx else np.asarray(x[at_x:at_x + wx], float))
            at_hat += wh
            at_x += wx


def trace_plans(records: Iterable[TraceRecord]) -> dict[str, list[Plan]]:
    """:meth:`RunRecords.plans` from kept ``plan`` records."""
    out: dict[str, list[Plan]] = {}
    for r in records:
        if r.kind == "plan":
            x_hat, x = r.data.get("x_hat"), r.data.get("x")
            out.setdefault(r.source, []).append(
                (r.data.get("state_time_s"), None if x_hat is None else np.asarray(x_hat, float),
                 None if x is None else np.asarray(x, float)))
    return out


def trace_fallbacks(records: Iterable[TraceRecord]) -> dict[str, list[bool]]:
    """:meth:`RunRecords.fallback_flags` from kept ``qp`` records."""
    out: dict[str, list[bool]] = {}
    for r in records:
        if r.kind == "qp":
            out.setdefault(r.source, []).append(bool(r.data.get("fallback")))
    return out


__all__ = ["Plan", "PlanRows", "RunRecords", "trace_fallbacks", "trace_plans"]
