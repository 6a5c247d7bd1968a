"""Schedulability analysis of one CPU: fixed-priority response times (with
deadlines, blocking, release jitter and context-switch overhead), blocking
terms from monitors, and EDF's processor-demand test.

The models are the textbook ones (Burns & Wellings; Buttazzo), and they are
what the kernel simulates: a context switch of ``c`` is charged to every job
at its start and at its end (``Node.context_switch_s``), so a job demands
``C + 2c``; a job blocked on a monitor held by a lower-priority job waits at
most that job's critical section, once per monitor and once per
lower-priority task (priority inheritance, :mod:`.monitors`).
"""
from __future__ import annotations

import math
from fractions import Fraction
from typing import Mapping, Sequence

from ..errors import ConfigurationError

__all__ = ["edf_schedulable", "pip_blocking", "processor_demand", "response_time_analysis"]


def response_time_analysis(exec_times_s: Sequence[float], periods_s: Sequence[float],
                           deadlines_s: Sequence[float] | None = None,
                           blocking_s: Sequence[float] | None = None,
                           jitter_s: Sequence[float] | None = None,
                           context_switch_s: float = 0.0,
                           max_iter: int = 10_000) -> list[float]:
    """Worst-case response times under preemptive fixed priority.

    Tasks are given in priority order (most urgent first), with deadlines no
    longer than their periods. The response time of task i is
    ``R_i = J_i + w_i`` where ``w_i`` is the fixed point of

        w = C_i + 2c + B_i + sum_{j < i} ceil((w + J_j) / T_j) (C_j + 2c)

    (Joseph and Pandya's recurrence with Audsley and Tindell's blocking and
    release jitter, and Burns and Wellings' context-switch cost ``c``).

    Parameters
    ----------
    exec_times_s, periods_s : sequences of float
        C_i and T_i.
    deadlines_s : sequence of float, optional
        Relative deadlines D_i <= T_i (default: the periods).
    blocking_s : sequence of float, optional
        Blocking terms B_i (:func:`pip_blocking`), default 0.
    jitter_s : sequence of float, optional
        Release jitter J_i: the latest a job's release comes after its
        nominal time; the response time counts from the nominal time.
    context_switch_s : float
        Cost of one context switch.

    Returns
    -------
    list of float
        R_i, or ``inf`` for a task whose response time exceeds its deadline.
    """
    n = len(exec_times_s)
    deadlines = list(periods_s) if deadlines_s is None else list(deadlines_s)
    blocking = [0.0] * n if blocking_s is None else list(blocking_s)
    jitter = [0.0] * n if jitter_s is None else list(jitter_s)
    if not len(periods_s) == len(deadlines) == len(blocking) == len(jitter) == n:
        raise ConfigurationError("response_time_analysis: every sequence needs one entry "
                                 "per task")
    for d, t in zip(deadlines, periods_s):
        if d > t:
            raise ConfigurationError(f"response_time_analysis assumes D <= T, got D = {d} > "
                                     f"T = {t}")
    cost = [c + 2 * context_switch_s for c in exec_times_s]
    out: list[float] = []
    for i in range(n):
        w = cost[i] + blocking[i] + sum(cost[:i])
        limit = deadlines[i] - jitter[i]
        for _ in range(max_iter):
            nxt = cost[i] + blocking[i] + sum(
                math.ceil((w + jitter[j]) / periods_s[j] - 1e-12) * cost[j] for j in range(i))
            if nxt == w or nxt > limit * 1e3:
                break
            w = nxt
        r = w + jitter[i]
        out.append(r if r <= deadlines[i] + 1e-12 else math.inf)
    return out


def pip_blocking(critical_sections_s: Sequence[Mapping[str, float]]) -> list[float]:
    """Blocking terms under priority inheritance.

    ``critical_sections_s[i]`` maps each monitor task i uses to its longest
    critical section in it; tasks are in priority order. A job of task i can
    be blocked once per lower-priority task and once per monitor used both
    by a lower-priority task and by task i or a more urgent one (whose
    inherited priority pushes through); the bound is the smaller of the two
    sums (Buttazzo, *Hard Real-Time Computing Systems*, 7.6).
    """
    n = len(critical_sections_s)
    out = []
    for i in range(n):
        used_above = set().union(*(critical_sections_s[k].keys() for k in range(i + 1)))
        lower = critical_sections_s[i + 1:]
        by_task = sum(max((cs for m, cs in sections.items() if m in used_above), default=0.0)
                      for sections in lower)
        by_monitor = sum(max((sections.get(m, 0.0) for sections in lower), default=0.0)
                         for m in used_above)
        out.append(min(by_task, by_monitor))
    return out


def processor_demand(t_s: float, exec_times_s: Sequence[float], periods_s: Sequence[float],
                     deadlines_s: Sequence[float]) -> float:
    """EDF's demand bound: the work of the jobs released and due in [0, t],
    ``sum_i max(0, floor((t + T_i - D_i) / T_i)) C_i``."""
    return sum(max(0, math.floor((t_s + t - d) / t + 1e-12)) * c
               for c, t, d in zip(exec_times_s, periods_s, deadlines_s))


def edf_schedulable(exec_times_s: Sequence[float], periods_s: Sequence[float],
                    deadlines_s: Sequence[float] | None = None) -> bool:
    """EDF's processor-demand test (Baruah, Rosier and Howell) for D <= T:
    U <= 1 and ``processor_demand(d) <= d`` at every absolute deadline d up
    to the hyperperiod (or, when U < 1, to the shorter bound
    ``sum (T_i - D_i) U_i / (1 - U)``)."""
    deadlines = list(periods_s) if deadlines_s is None else list(deadlines_s)
    u = sum(c / t for c, t in zip(exec_times_s, periods_s))
    if u > 1 + 1e-12:
        return False
    # the hyperperiod, from the periods as exact fractions of a second (ns grid)
    hyper: Fraction | None = None
    for t in periods_s:
        f = Fraction(round(t * 1e9), 10**9)
        hyper = f if hyper is None else _lcm(hyper, f)
    horizon = float(hyper)  # type: ignore[arg-type]
    if u < 1 - 1e-12:
        bound = sum((t - d) * c / t for c, t, d in zip(exec_times_s, periods_s, deadlines))
        horizon = min(horizon, max(bound / (1 - u), max(deadlines)))
    for t, d in zip(periods_s, deadlines):
        k = 0
        while d + k * t <= horizon + 1e-12:
            at = d + k * t
            if processor_demand(at, exec_times_s, periods_s, deadlines) > at + 1e-12:
                return False
            k += 1
    return True


def _lcm(a: Fraction, b: Fraction) -> Fraction:
    """Least common multiple of two positive fractions in lowest terms:
    lcm of the numerators over gcd of the denominators."""
    return Fraction(math.lcm(a.numerator, b.numerator), math.gcd(a.denominator, b.denominator))
