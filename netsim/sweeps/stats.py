"""The statistics of a report: Student-t confidence intervals of the mean,
the Wilcoxon signed-rank test, and the summary of one cell (a point and a
variant) or of paired differences. Plain functions on numbers."""
from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np


def t_interval(values: Sequence[float], level: float = 0.95) -> tuple[float, float, float]:
    """Mean and the Student-t confidence interval of the mean (NaN bounds for
    fewer than two values; the mean itself for identical values)."""
    from scipy import stats

    x = np.asarray(values, float)
    if x.size == 0:
        return math.nan, math.nan, math.nan
    mean = float(x.mean())
    if x.size < 2:
        return mean, math.nan, math.nan
    sd = float(x.std(ddof=1))
    if sd == 0.0:       # identical values: no spread, whatever the level
        return mean, mean, mean
    # the upper tail's quantile from its own small probability: (1 + level) / 2
    # rounds to 1 (an infinite quantile) for a level within 1e-16 of 1
    half = float(stats.t.isf((1 - level) / 2, x.size - 1)) * sd / math.sqrt(x.size)
    return mean, mean - half, mean + half


def wilcoxon_p(diffs: Sequence[float]) -> float:
    """Two-sided Wilcoxon signed-rank p-value of paired differences (NaN when
    every difference is zero or there are none)."""
    from scipy import stats

    d = np.asarray(diffs, float)
    if d.size == 0 or not np.any(d != 0):
        return math.nan
    try:
        return float(stats.wilcoxon(d).pvalue)
    except ValueError:
        return math.nan


def cell_stats(values: Sequence[float | None], level: float) -> dict[str, Any]:
    """Counts (runs, failed: None, non-finite), and mean with its interval,
    std, median and range of the finite values."""
    ok = [v for v in values if v is not None]
    finite = [v for v in ok if math.isfinite(v)]
    mean, lo, hi = t_interval(finite, level)
    arr = np.asarray(finite, float)
    return {"runs": len(values), "failed": len(values) - len(ok),
            "nonfinite": len(ok) - len(finite),
            "n": len(finite), "mean": mean, "ci_low": lo, "ci_high": hi,
            "std": float(arr.std(ddof=1)) if arr.size > 1 else math.nan,
            "median": float(np.median(arr)) if arr.size else math.nan,
            "min": float(arr.min()) if arr.size else math.nan,
            "max": float(arr.max()) if arr.size else math.nan}


def paired_stats(diffs: Sequence[float], level: float) -> dict[str, Any]:
    """Mean difference with its interval, the signs' counts and the Wilcoxon p-value."""
    d = np.asarray(diffs, float)
    mean, lo, hi = t_interval(d, level)
    return {"pairs": int(d.size), "mean_diff": mean, "ci_low": lo, "ci_high": hi,
            "lower": int(np.sum(d < 0)), "equal": int(np.sum(d == 0)),
            "higher": int(np.sum(d > 0)), "wilcoxon_p": wilcoxon_p(d)}
