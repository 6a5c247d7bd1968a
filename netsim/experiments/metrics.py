"""Run metrics from sampled signals and trace records: settling time and
overshoot of a regulation, IAE, constraint violations, packet and QP
statistics. Plain functions on arrays, so sweeps and reports share them."""
from __future__ import annotations

from typing import Iterable, Sequence

import numpy as np

from ..core.trace import TraceRecord


def settling_time(t_s: np.ndarray, y: np.ndarray, target: float = 0.0, band: float = 0.02,
                  reference: float | None = None) -> float:
    """First time after which |y - target| stays within ``band`` times the
    initial distance |y(0) - target| (or ``reference``); nan if never."""
    t_s, y = np.asarray(t_s, float), np.asarray(y, float)
    scale = abs(y[0] - target) if reference is None else reference
    if scale == 0:
        return 0.0
    outside = np.abs(y - target) > band * scale
    if not outside.any():
        return float(t_s[0])
    last = int(np.nonzero(outside)[0][-1])
    return float(t_s[last + 1]) if last + 1 < len(t_s) else float("nan")


def overshoot(y: np.ndarray, target: float = 0.0) -> float:
    """Largest excursion beyond ``target`` on the side opposite to the start,
    as a fraction of the initial distance (0 for a monotone approach)."""
    y = np.asarray(y, float)
    d0 = y[0] - target
    if d0 == 0:
        return 0.0
    beyond = -(y - target) * np.sign(d0)
    return float(max(0.0, beyond.max()) / abs(d0))


def iae(t_s: np.ndarray, y: np.ndarray, target: float = 0.0) -> float:
    """Integral of |y - target| dt (trapezoid rule)."""
    return float(np.trapezoid(np.abs(np.asarray(y, float) - target), np.asarray(t_s, float)))


def max_violation(values: np.ndarray, bound: np.ndarray | float) -> float:
    """Largest amount by which |values| exceeds ``bound`` (0 if never)."""
    return float(max(0.0, float(np.max(np.abs(values) - bound))))


def packet_stats(records: Iterable[TraceRecord], network: str | None = None) -> dict[str, float]:
    """Sent, delivered, dropped, stale counts and delay statistics (ms)."""
    src = None if network is None else f"net/{network}"
    sent = delivered = dropped = stale = 0
    delays = []
    for r in records:
        if r.kind == "stale":
            stale += 1
            continue
        if src is not None and r.source != src:
            continue
        if r.kind == "sent":
            sent += 1
        elif r.kind == "delivered":
            delivered += 1
            delays.append(r.data["delay_s"])
        elif r.kind == "dropped":
            dropped += 1
    d = np.array(delays) * 1e3
    return {"sent": sent, "delivered": delivered, "dropped": dropped, "stale": stale,
            "delay_mean_ms": float(d.mean()) if d.size else float("nan"),
            "delay_std_ms": float(d.std()) if d.size else float("nan"),
            "delay_max_ms": float(d.max()) if d.size else float("nan")}


def timing_stats(values_s: Sequence[float]) -> dict[str, float]:
    """Median, 95th percentile and maximum of durations, in ms."""
    v = np.asarray(values_s, float) * 1e3
    if v.size == 0:
        return {"count": 0, "median_ms": float("nan"), "p95_ms": float("nan"),
                "max_ms": float("nan")}
    return {"count": int(v.size), "median_ms": float(np.median(v)),
            "p95_ms": float(np.percentile(v, 95)), "max_ms": float(v.max())}
