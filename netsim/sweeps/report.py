"""``netsim report DIR``: the statistics of a sweep, read from its
``summary.parquet``.

For each headline metric (the sweep file's ``metrics``, or settling time,
worst overshoot, infeasible QPs and position-bound violation when the runs
have them) it prints, per parameter point and variant, the number of runs,
the mean and its confidence interval (Student t, 95 % by default), the
median and the range; and, where variants ran on the same seeds, the paired
differences against the first variant: their mean and confidence interval,
how many pairs are lower, equal and higher, and the Wilcoxon signed-rank
p-value. Failed runs are counted and left out; so are non-finite values (a
run that never settles has a NaN settling time), which are counted apart
because leaving them out favours the variant that fails to settle.

Plots go to ``DIR/report/``: box plots by point and variant, CDFs of the
metric and of the paired differences for a single point, the mean with its
confidence band against a single numeric parameter; with the tables as
``report.txt``, ``table.csv`` and ``paired.csv``.
"""
from __future__ import annotations

import csv
import math
import re
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from .sweep import METRIC_RE, _glob, write_summary

DEFAULT_METRICS = ("settling_time_s", "max(agents.*.axes.*.overshoot_mm)",
                   "sum(agents.*.qp_infeasible)", "max_violation.position_mm")
_AGG = {"max": np.max, "min": np.min, "sum": np.sum, "mean": np.mean}


class ReportError(ValueError):
    """The folder holds no sweep, or a metric is not in it."""


# -- statistics -----------------------------------------------------------------------------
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
    half = float(stats.t.ppf((1 + level) / 2, x.size - 1) * x.std(ddof=1) / math.sqrt(x.size))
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


# -- reading a sweep ------------------------------------------------------------------------
@dataclass
class SweepData:
    """A sweep's summary rows and what its resolved file says."""

    folder: Path
    rows: list[dict[str, Any]]
    params: list[str]            # parameter paths
    variants: list[str]
    metrics: list[str]           # headline metrics of the sweep file (may be empty)
    name: str

    @property
    def metric_columns(self) -> list[str]:
        return sorted({k[len("metric."):] for r in self.rows for k in r if k.startswith("metric.")})


def load(folder: str | Path) -> SweepData:
    """Read ``summary.parquet`` (written first from the journal if a sweep
    was stopped before it wrote one) and ``sweep.yaml``."""
    import pyarrow.parquet as pq
    import yaml

    folder = Path(folder)
    summary = folder / "summary.parquet"
    meta = {}
    if (folder / "sweep.yaml").exists():
        meta = yaml.safe_load((folder / "sweep.yaml").read_text()) or {}
    if not summary.exists():
        if not (folder / "journal.jsonl").exists() or not meta:
            raise ReportError(f"{folder}: no summary.parquet (is it a sweep's --out folder?)")
        from .sweep import Journal, load_sweep, summary_rows

        sweep = load_sweep(folder / "sweep.yaml")
        write_summary(summary, summary_rows(sweep, Journal(folder / "journal.jsonl").read()))
    rows = pq.read_table(summary).to_pylist()
    params = [c[len("param."):] for c in (rows[0] if rows else {}) if c.startswith("param.")]
    variants = list((meta.get("variants") or {}).keys())
    for r in rows:
        if r["variant"] not in variants:
            variants.append(r["variant"])
    return SweepData(folder, rows, params, variants, list(meta.get("metrics") or []),
                     meta.get("name", folder.name))


def metric_values(data: SweepData, expr: str) -> list[float | None]:
    """The value of a metric expression for every row (None for a failed run):
    a dotted path of the metrics, or ``max/min/sum/mean(pattern)`` over the
    paths a pattern matches (``*`` for any levels)."""
    m = METRIC_RE.match(expr)
    if not m:
        raise ReportError(f"{expr!r} is not a metric (a dotted path, or max/min/sum/mean(...))")
    agg, pattern = (m.group(1), m.group(2)) if m.group(1) else (None, m.group(3))
    rx = _glob(pattern)
    cols = [c for c in data.metric_columns if rx.match(c)]
    if not cols:
        raise ReportError(f"no metric matches {pattern!r}; the runs have: "
                          + ", ".join(data.metric_columns[:40]))
    if agg is None and len(cols) > 1:
        raise ReportError(f"{pattern!r} matches {len(cols)} metrics; use max(...), sum(...), "
                          "min(...) or mean(...) of it")
    out: list[float | None] = []
    for r in data.rows:
        if r["status"] != "ok":
            out.append(None)
            continue
        vals = [r.get(f"metric.{c}") for c in cols]
        vals = [math.nan if v is None else float(v) for v in vals]
        out.append(float(_AGG[agg](vals)) if agg else vals[0])
    return out


def headline_metrics(data: SweepData, chosen: Sequence[str] | None = None) -> list[str]:
    if chosen:
        return list(chosen)
    if data.metrics:
        return list(data.metrics)
    found = []
    for expr in DEFAULT_METRICS:
        try:
            metric_values(data, expr)
        except ReportError:
            continue
        found.append(expr)
    return found or [c for c in data.metric_columns][:8]


# -- tables ---------------------------------------------------------------------------------
def _points(data: SweepData) -> list[tuple]:
    seen: list[tuple] = []
    for r in sorted(data.rows, key=lambda r: r["point"]):
        key = tuple(r.get(f"param.{p}") for p in data.params)
        if key not in seen:
            seen.append(key)
    return seen


def _fmt(v: Any) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return "nan" if math.isnan(v) else f"{v:.4g}"
    return str(v)


def _table(header: list[str], rows: list[list[Any]], left: int) -> str:
    """Columns padded to width: the first ``left`` to the left, numbers right."""
    cells = [header] + [[_fmt(c) for c in row] for row in rows]
    widths = [max(len(r[i]) for r in cells) for i in range(len(header))]
    lines = ["  ".join(c.rjust(w) if i >= left else c.ljust(w) for i, (c, w) in
                       enumerate(zip(r, widths))).rstrip() for r in cells]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def cell_stats(values: Sequence[float | None], level: float) -> dict[str, Any]:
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
    d = np.asarray(diffs, float)
    mean, lo, hi = t_interval(d, level)
    return {"pairs": int(d.size), "mean_diff": mean, "ci_low": lo, "ci_high": hi,
            "lower": int(np.sum(d < 0)), "equal": int(np.sum(d == 0)),
            "higher": int(np.sum(d > 0)), "wilcoxon_p": wilcoxon_p(d)}


def analyse(data: SweepData, expr: str, level: float = 0.95) -> dict[str, Any]:
    """Per point and variant statistics of one metric, and the paired
    differences of every variant against the first on shared seeds."""
    values = metric_values(data, expr)
    points = _points(data)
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


def format_analysis(data: SweepData, a: dict[str, Any]) -> str:
    pct = f"{100 * a['level']:g} % CI"
    params = [p.split(".")[-1] if len(p.split(".")) > 1 else p for p in data.params]
    header = params + ["variant", "runs", "failed", "non-finite", "mean", pct, "median",
                       "min", "max"]
    rows = [list(c["point"]) + [c["variant"], c["runs"], c["failed"], c["nonfinite"],
                                c["mean"], f"[{_fmt(c['ci_low'])}, {_fmt(c['ci_high'])}]",
                                c["median"], c["min"], c["max"]] for c in a["cells"]]
    out = [f"{a['metric']}", _table(header, rows, len(params) + 1)]
    if a["paired"]:
        ref = a["paired"][0]["reference"]
        out.append(f"paired on the same seeds, variant - {ref}:")
        header = params + ["variant", "pairs", "mean diff", pct, "lower", "equal", "higher",
                           "Wilcoxon p", f"non-finite {ref} only / variant only"]
        rows = [list(p["point"]) + [p["variant"], p["pairs"], p["mean_diff"],
                                    f"[{_fmt(p['ci_low'])}, {_fmt(p['ci_high'])}]",
                                    p["lower"], p["equal"], p["higher"], p["wilcoxon_p"],
                                    f"{p['nonfinite_ref_only']} / "
                                    f"{p['nonfinite_variant_only']}"]
                for p in a["paired"]]
        out.append(_table(header, rows, len(params) + 1))
    return "\n".join(out)


def _failures(data: SweepData) -> str:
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


# -- plots ----------------------------------------------------------------------------------
def _legend(ax: Any) -> None:
    if ax.get_legend_handles_labels()[0]:
        ax.legend()


def _slug(expr: str) -> str:
    return re.sub(r"[^\w]+", "_", expr).strip("_")


def _label(data: SweepData, key: tuple) -> str:
    return ", ".join(f"{p.split('.')[-1]}={_fmt(v)}" for p, v in zip(data.params, key)) or "all"


def _axis(data: SweepData, points: list[tuple]) -> int | None:
    """The index of a numeric parameter that tells the points apart (the one
    parameter, or the first of a group varied together), if there is one."""
    if len(points) < 2:
        return None
    for i in range(len(data.params)):
        xs = [k[i] for k in points]
        if all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in xs) \
                and len(set(xs)) == len(points):
            return i
    return None


def plot(data: SweepData, a: dict[str, Any], folder: Path) -> list[Path]:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder.mkdir(parents=True, exist_ok=True)
    values = metric_values(data, a["metric"])
    points = _points(data)
    groups: dict[tuple, list[float]] = {}
    for r, v in zip(data.rows, values):
        if v is not None and math.isfinite(v):
            key = tuple(r.get(f"param.{p}") for p in data.params)
            groups.setdefault((key, r["variant"]), []).append(v)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    nv = max(1, len(data.variants))
    written = []
    fig, ax = plt.subplots(figsize=(max(6.0, 1.0 + 0.6 * len(points) * nv), 4.5))
    width = 0.8 / nv
    for j, variant in enumerate(data.variants):
        pos, series = [], []
        for i, key in enumerate(points):
            if (key, variant) in groups:
                pos.append(i + (j - (nv - 1) / 2) * width)
                series.append(groups[(key, variant)])
        if series:
            bp = ax.boxplot(series, positions=pos, widths=width * 0.9, patch_artist=True,
                            manage_ticks=False)
            for box in bp["boxes"]:
                box.set_facecolor(colours[j % len(colours)])
                box.set_alpha(0.6)
            ax.plot([], [], "s", color=colours[j % len(colours)], label=variant)
    ax.set_xticks(range(len(points)))
    ax.set_xticklabels([_label(data, k) for k in points], rotation=30 if len(points) > 4 else 0,
                       ha="right" if len(points) > 4 else "center")
    ax.set_ylabel(a["metric"])
    ax.set_title(f"{data.name}\n{a['metric']}", fontsize=9)
    _legend(ax)
    fig.tight_layout()
    written.append(folder / f"box_{_slug(a['metric'])}.png")
    fig.savefig(written[-1], dpi=110)
    plt.close(fig)
    axis = _axis(data, points)
    if axis is not None:
        fig, ax = plt.subplots(figsize=(6.5, 4.5))
        for j, variant in enumerate(data.variants):
            cs = [c for c in a["cells"] if c["variant"] == variant]
            x = [c["point"][axis] for c in cs]
            colour = colours[j % len(colours)]
            ax.plot(x, [c["mean"] for c in cs], "o-", color=colour, label=variant)
            ax.fill_between(x, [c["ci_low"] for c in cs], [c["ci_high"] for c in cs],
                            color=colour, alpha=0.25)
            for c, xi in zip(cs, x):      # left out of the mean: say how many
                if c["nonfinite"] or c["failed"]:
                    finite = math.isfinite(c["mean"])
                    ax.annotate(f"{c['nonfinite'] + c['failed']}/{c['runs']} "
                                f"{'non-finite or failed' if not finite else 'out'}",
                                (xi, c["mean"] if finite else 0.03 + 0.05 * j),
                                xycoords="data" if finite else ("data", "axes fraction"),
                                textcoords="offset points", xytext=(2, 4), fontsize=7,
                                color=colour, rotation=0 if finite else 60)
        means = np.array([c["mean"] for c in a["cells"] if math.isfinite(c["mean"])])
        if means.size and means.max() > 0 and \
                means.max() > 1e3 * max(np.median(np.abs(means)), 1e-12):
            ax.set_yscale("symlog", linthresh=max(float(np.median(np.abs(means))), 1e-12))
        ax.set_xlabel(data.params[axis])
        ax.set_ylabel(f"{a['metric']} (mean, {100 * a['level']:g} % CI)")
        ax.set_title(data.name, fontsize=9)
        _legend(ax)
        fig.tight_layout()
        written.append(folder / f"trend_{_slug(a['metric'])}.png")
        fig.savefig(written[-1], dpi=110)
        plt.close(fig)
    if len(points) == 1:
        fig, axes = plt.subplots(1, 2 if a["paired"] else 1, figsize=(10 if a["paired"] else 5, 4),
                                 squeeze=False)
        ax = axes[0][0]
        for j, variant in enumerate(data.variants):
            v = np.sort(groups.get((points[0], variant), []))
            if v.size:
                ax.step(v, np.arange(1, v.size + 1) / v.size, where="post",
                        color=colours[j % len(colours)], label=variant)
        ax.set_xlabel(a["metric"])
        ax.set_ylabel("fraction of runs <= x")
        _legend(ax)
        if a["paired"]:
            ax = axes[0][1]
            for j, p in enumerate(a["paired"]):
                d = np.sort(p["diffs"])
                ax.step(d, np.arange(1, d.size + 1) / d.size, where="post",
                        color=colours[(j + 1) % len(colours)],
                        label=f"{p['variant']} - {p['reference']}")
            ax.axvline(0, color="k", lw=0.8)
            ax.set_xlabel(f"paired difference of {a['metric']}")
            ax.set_ylabel("fraction of pairs <= x")
            _legend(ax)
        fig.tight_layout()
        written.append(folder / f"cdf_{_slug(a['metric'])}.png")
        fig.savefig(written[-1], dpi=110)
        plt.close(fig)
    return written


# -- the command ----------------------------------------------------------------------------
def report(folder: str | Path, metrics: Sequence[str] | None = None, level: float = 0.95,
           plots: bool = True) -> str:
    """The report's text; writes ``DIR/report/`` (text, CSV tables, plots)."""
    data = load(folder)
    if not data.rows:
        raise ReportError(f"{folder}: the sweep has no finished runs yet")
    exprs = headline_metrics(data, metrics)
    ok = sum(r["status"] == "ok" for r in data.rows)
    replicates = len({r["replicate"] for r in data.rows})
    points = _points(data)
    parts = [f"{data.name}: {len(data.rows)} runs ({ok} ok, {len(data.rows) - ok} failed), "
             f"{len(points)} points x {len(data.variants)} variants "
             f"({', '.join(data.variants)}), {replicates} seeds"]
    analyses = []
    for e in exprs:
        try:
            analyses.append(analyse(data, e, level))
        except ReportError as exc:
            if metrics:          # asked for on the command line: an error
                raise
            parts.append(f"{e}: left out: {exc}")    # the sweep file's list: a note
    parts += [format_analysis(data, a) for a in analyses]
    failures = _failures(data)
    if failures:
        parts.append(failures)
    out = Path(folder) / "report"
    out.mkdir(exist_ok=True)
    text = "\n\n".join(parts)
    (out / "report.txt").write_text(text + "\n")
    _write_csv(out, data, analyses)
    if plots:
        written = [p for a in analyses for p in plot(data, a, out)]
        text += "\n\nplots: " + ", ".join(str(p) for p in written)
    return text


def _write_csv(out: Path, data: SweepData, analyses: list[dict[str, Any]]) -> None:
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


def main(args: Any) -> int:
    """``netsim report`` (called by :mod:`netsim.cli`)."""
    try:
        print(report(args.dir, args.metric or None, args.confidence, plots=not args.no_plots))
    except ReportError as exc:
        print(str(exc), file=sys.stderr)
        return 1
    return 0


