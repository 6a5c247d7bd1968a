"""One metric of a sweep analysed: statistics per point and variant, and the
differences of each variant against the first on the same seeds (paired)."""
from __future__ import annotations

import math
from typing import Any

from .report_data import SweepData, metric_values, point_keys
from .stats import cell_stats, paired_stats


def analyse(data: SweepData, expr: str, level: float = 0.95) -> dict[str, Any]:
    """Per point and variant statistics of one metric, and the paired
    differences of every variant against the first on shared seeds."""
    values = metric_values(data, expr)
    points = point_keys(data)
    by: dict[tuple, dict[str, dict[int, tuple[int, float | None]]]] = {}
    for r, v in zip(data.rows, values):
        key = tuple(r.get(f"param.{p}") for p in data.params)
        by.setdefault(key, {}).setdefault(r["variant"], {})[r["replicate"]] = (r["seed"], v)
    cells, paired = [], []
    ref = data.variants[0] if data.variants else None
    for key in points:
        for variant in data.variants:
            runs = by.get(key, {}).get(variant)
            if runs:
                cells.append({"point": key, "variant": variant,
                              **cell_stats([v for _, v in runs.values()], level)})
        base = by.get(key, {}).get(ref, {})
        for variant in data.variants[1:]:
            other = by.get(key, {}).get(variant, {})
            shared = [(base[r][1], other[r][1]) for r in sorted(set(base) & set(other))
                      if base[r][0] == other[r][0] and base[r][1] is not None
                      and other[r][1] is not None]
            if not shared:
                continue
            diffs = [o - b for b, o in shared if math.isfinite(b) and math.isfinite(o)]
            # pairs left out because one side is NaN (never settled): counted
            only_ref = sum(not math.isfinite(b) and math.isfinite(o) for b, o in shared)
            only_var = sum(math.isfinite(b) and not math.isfinite(o) for b, o in shared)
            paired.append({"point": key, "variant": variant, "reference": ref,
                           "diffs": diffs, **paired_stats(diffs, level),
                           "nonfinite_ref_only": only_ref, "nonfinite_variant_only": only_var})
    return {"metric": expr, "cells": cells, "paired": paired, "level": level}
