"""What a run's metrics and figures read of its trace, collected as the
records happen, in flat arrays (8 bytes a number, against about 70 for a
record kept whole): the robots' states and inputs, the actuators' inputs,
each plan's instant and nominal state, each QP's fallback flag. With it the
trace keeps no record in memory (``Run.trace_needs``), so memory stays flat
however long a run is."""
from __future__ import annotations

from array import array
from typing import Iterable

import numpy as np

from netsim.core.trace import TraceRecord

#: A plan as the metrics read it: (state_time_s, x_hat), None where absent.
Plan = tuple[float | None, np.ndarray | None]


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
        # source -> (state_time_s or NaN, x_hat flat, 1 where the record had x_hat)
        self._plans: dict[str, tuple[array, array, bytearray]] = {}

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
            t, x = r.data.get("state_time_s"), r.data.get("x_hat")
            cols = self._plans.setdefault(r.source, (array("d"), array("d"), bytearray()))
            cols[0].append(float("nan") if t is None else t)
            cols[2].append(0 if x is None else len(x))
            if x is not None:
                cols[1].extend(x)

    def plans(self) -> dict[str, list[Plan]]:
        """Every source's plans, in order."""
        out = {}
        for source, (t, x, width) in self._plans.items():
            plans: list[Plan] = []
            at = 0
            for ti, w in zip(t, width):
                plans.append((None if ti != ti else ti, None if not w else
                              np.asarray(x[at:at + w], float)))
                at += w
            out[source] = plans
        return out

    def actuated_inputs(self, source: str, m: int) -> np.ndarray:
        """(K, m): the inputs ``source``'s actuator applied."""
        return np.array(self.actuated.get(source, array("d")), float).reshape(-1, m)

    def fallback_flags(self) -> dict[str, list[bool]]:
        return {s: [bool(f) for f in flags] for s, flags in self.fallbacks.items()}


def trace_plans(records: Iterable[TraceRecord]) -> dict[str, list[Plan]]:
    """:meth:`RunRecords.plans` from kept ``plan`` records."""
    out: dict[str, list[Plan]] = {}
    for r in records:
        if r.kind == "plan":
            x = r.data.get("x_hat")
            out.setdefault(r.source, []).append(
                (r.data.get("state_time_s"), None if x is None else np.asarray(x, float)))
    return out


def trace_fallbacks(records: Iterable[TraceRecord]) -> dict[str, list[bool]]:
    """:meth:`RunRecords.fallback_flags` from kept ``qp`` records."""
    out: dict[str, list[bool]] = {}
    for r in records:
        if r.kind == "qp":
            out.setdefault(r.source, []).append(bool(r.data.get("fallback")))
    return out


__all__ = ["Plan", "RunRecords", "trace_fallbacks", "trace_plans"]
