"""A report's tables: the text of an analysis (cells and paired differences,
padded columns), the list of failed runs by reason, and the same numbers as
``table.csv`` and ``paired.csv``."""
from __future__ import annotations

import csv
import math
from pathlib import Path
from typing import Any

from .report_data import SweepData


def fmt(v: Any) -> str:
    """A cell: ``-`` for None, four significant digits for a float."""
    if v is None:
        return "-"
    if isinstance(v, float):
        return "nan" if math.isnan(v) else f"{v:.4g}"
    return str(v)


def text_table(header: list[str], rows: list[list[Any]], left: int) -> str:
    """Columns padded to width: the first ``left`` to the left, numbers right."""
    cells = [header] + [[fmt(c) for c in row] for row in rows]
    widths = [max(len(r[i]) for r in cells) for i in range(len(header))]
    lines = ["  ".join(c.rjust(w) if i >= left else c.ljust(w) for i, (c, w) in
                       enumerate(zip(r, widths))).rstrip() for r in cells]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def format_analysis(data: SweepData, a: dict[str, Any]) -> str:
    """The text of one :func:`~netsim.sweeps.analysis.analyse` result."""
    pct = f"{100 * a['level']:g} % CI"
    params = [p.split(".")[-1] if len(p.split(".")) > 1 else p for p in data.params]
    header = params + ["variant", "runs", "failed", "non-finite", "mean", pct, "median",
                       "min", "max"]
    rows = [list(c["point"]) + [c["variant"], c["runs"], c["failed"], c["nonfinite"],
                                c["mean"], f"[{fmt(c['ci_low'])}, {fmt(c['ci_high'])}]",
                                c["median"], c["min"], c["max"]] for c in a["cells"]]
    out = [f"{a['metric']}", text_table(header, rows, len(params) + 1)]
    if a["paired"]:
        ref = a["paired"][0]["reference"]
        out.append(f"paired on the same seeds, variant - {ref}:")
        header = params + ["variant", "pairs", "mean diff", pct, "lower", "equal", "higher",
                           "Wilcoxon p", f"non-finite {ref} only / variant only"]
        rows = [list(p["point"]) + [p["variant"], p["pairs"], p["mean_diff"],
                                    f"[{fmt(p['ci_low'])}, {fmt(p['ci_high'])}]",
                                    p["lower"], p["equal"], p["higher"], p["wilcoxon_p"],
                                    f"{p['nonfinite_ref_only']} / "
                                    f"{p['nonfinite_variant_only']}"]
                for p in a["paired"]]
        out.append(text_table(header, rows, len(params) + 1))
    return "\n".join(out)


def format_failures(data: SweepData) -> str:
    """The failed runs grouped by reason, most frequent first ("" if none)."""
    failed = [r for r in data.rows if r["status"] != "ok"]
    if not failed:
        return ""
    groups: dict[str, list[str]] = {}
    for r in failed:
        groups.setdefault(r.get("error") or "(no reason)", []).append(r["run_id"])
    lines = [f"{len(failed)} failed runs:"]
    for reason, ids in sorted(groups.items(), key=lambda kv: -len(kv[1])):
        shown = ", ".join(ids[:5]) + (f", ... ({len(ids)})" if len(ids) > 5 else "")
        lines.append(f"  {len(ids)} x {reason[:200]}: {shown}")
    return "\n".join(lines)


def write_csv(out: Path, data: SweepData, analyses: list[dict[str, Any]]) -> None:
    """``table.csv`` (the cells) and ``paired.csv`` (the paired differences) in ``out``."""
    cols = ["runs", "failed", "nonfinite", "n", "mean", "ci_low", "ci_high", "std", "median",
            "min", "max"]
    with open(out / "table.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["metric", *[f"param.{p}" for p in data.params], "variant", *cols])
        for a in analyses:
            for c in a["cells"]:
                w.writerow([a["metric"], *c["point"], c["variant"], *[c[k] for k in cols]])
    cols = ["pairs", "mean_diff", "ci_low", "ci_high", "lower", "equal", "higher", "wilcoxon_p",
            "nonfinite_ref_only", "nonfinite_variant_only"]
    with open(out / "paired.csv", "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["metric", *[f"param.{p}" for p in data.params], "variant", "reference",
                    *cols])
        for a in analyses:
            for p in a["paired"]:
                w.writerow([a["metric"], *p["point"], p["variant"], p["reference"],
                            *[p[k] for k in cols]])
