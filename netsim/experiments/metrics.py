"""Run metrics from sampled signals and trace records: settling time and
overshoot of a regulation, IAE, constraint violations (largest excess, and
how many samples and how far), packet and QP statistics. Plain functions on
arrays, so sweeps and reports share them."""
from __future__ import annotations

import math
from typing import Iterable, Sequence

import numpy as np

from ..core.node import Node
from ..core.trace import Trace, TraceRecord
from ..networks.base import Network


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


def settled_all(times_s: Iterable[float | None]) -> float:
    """The settling time of several signals together: the latest of theirs,
    nan if any never settles (a nan must not be lost in a max: Python's max
    skips it or keeps it depending on where it stands)."""
    vals = [math.nan if t is None else float(t) for t in times_s]
    if not vals or any(math.isnan(t) for t in vals):
        return math.nan
    return max(vals)


def overshoot(y: np.ndarray, target: float = 0.0) -> float:
    """Largest excursion beyond ``target`` on the side opposite to the start,
    as a fraction of the initial distance (0 for a monotone approach)."""
    y = np.asarray(y, float)
    d0 = y[0] - target
    if d0 == 0:
        return 0.0
    beyond = -(y - target) * np.sign(d0)
    return float(max(0.0, beyond.max()) / abs(d0))


def overshoot_beyond(y: np.ndarray, target: float = 0.0, band: float = 0.0) -> float:
    """Overshoot of a regulation in the signal's own units, defined for every
    start, including one at the target.

    With d0 = y(0) - target:

    - if |d0| > ``band`` (the signal starts away from its target), the
      largest excursion past the target on the far side,
      max(0, max_t -(y(t) - target) sign(d0)): 0 for a monotone approach, as
      :func:`overshoot` (times |d0|);
    - if |d0| <= ``band`` (it starts within the settling band, e.g. at its
      goal), the largest excursion beyond the band on either side,
      max(0, max_t |y(t) - target| - band): 0 while it stays inside the band,
      however it wanders there.

    The second case is why this exists: a far-side overshoot is 0 by
    definition for a signal that starts at its target, so an agent pushed
    away from a goal it started at would never show it.

    Parameters
    ----------
    y : array (T,)
    target : float
    band : float
        The settling band's half-width (>= 0), in y's units.
    """
    y = np.asarray(y, float)
    if band < 0:
        raise ValueError(f"band must be >= 0, got {band}")
    err = y - target
    d0 = float(err[0])
    if abs(d0) > band:
        return float(max(0.0, float(np.max(-err * np.sign(d0)))))
    return float(max(0.0, float(np.max(np.abs(err))) - band))


def iae(t_s: np.ndarray, y: np.ndarray, target: float = 0.0) -> float:
    """Integral of |y - target| dt (trapezoid rule)."""
    return float(np.trapezoid(np.abs(np.asarray(y, float) - target), np.asarray(t_s, float)))


def max_violation(values: np.ndarray, bound: np.ndarray | float) -> float:
    """Largest amount by which |values| exceeds ``bound`` (0 if never)."""
    return float(max(0.0, float(np.max(np.abs(values) - bound))))


def bound_exceedance(values: np.ndarray, bound: np.ndarray | float) -> dict[str, float]:
    """How often and how far ``values`` went beyond a symmetric bound.

    Parameters
    ----------
    values : array (T,) or (T, k)
        One row per sample (k signals sharing the kind of bound, e.g. an
        agent's two velocities).
    bound : float or array (k,)
        |value| <= bound is allowed.

    Returns
    -------
    dict
        ``samples`` (T), ``count`` (samples with some |value| > bound) and
        ``worst`` (the largest |value| over every sample and signal, beyond
        the bound or not: how far it went, 0 for no sample).
    """
    v = np.abs(np.asarray(values, float))
    if v.ndim == 1:
        v = v[:, None]
    if v.size == 0:
        return {"samples": int(v.shape[0]), "count": 0, "worst": 0.0}
    over = np.any(v > np.asarray(bound, float), axis=1)
    return {"samples": int(v.shape[0]), "count": int(np.sum(over)), "worst": float(v.max())}


def packet_stats(records: Iterable[TraceRecord], network: str | None = None) -> dict[str, float]:
    """Sent, delivered, dropped, stale counts and delay statistics (ms), of
    ``network`` or of all. Stale: its packets that a receiver's mailbox
    rejected as older than one it had (recorded by the mailbox, with the
    network's name)."""
    src = None if network is None else f"net/{network}"
    sent = delivered = dropped = stale = 0
    delays = []
    for r in records:
        if r.kind == "stale":       # (recorded by the receiver's mailbox, naming the network)
            if network is None or r.data.get("network") == network:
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
    return _packet_stats(sent, delivered, dropped, stale, delays)


def network_packet_stats(trace: Trace, network: Network) -> dict[str, float]:
    """:func:`packet_stats` of ``network`` from the trace's counts and the
    network's own delays, so a trace that keeps no packet records
    (:meth:`~netsim.core.trace.Trace.retain`) gives the same numbers."""
    src = f"net/{network.name}"
    # a stale packet is rejected by its receiver's mailbox, which counts it by network
    stale = sum(box.stale_by_network.get(network.name, 0)
                for c in network.sim.components.values() if isinstance(c, Node)
                for box in c.mailboxes.values())
    return _packet_stats(trace.count("sent", src), trace.count("delivered", src),
                         trace.count("dropped", src), stale, network.delays_s)


def _packet_stats(sent: int, delivered: int, dropped: int, stale: int,
                  delays_s: Sequence[float]) -> dict[str, float]:
    d = np.array(delays_s, float) * 1e3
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
