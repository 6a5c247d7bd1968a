"""What a report reads: a sweep folder's summary rows and resolved file
(:func:`load`), and the values of a metric expression in them
(:func:`metric_values`)."""
from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from ..errors import ReportError
from .journal import Journal
from .loading import load_sweep
from .patterns import METRIC_RE, path_glob
from .summary import summary_rows, write_summary

#: The headline metrics when the sweep file names none (those the runs have).
DEFAULT_METRICS = ("settling_time_s", "max(agents.*.axes.*.overshoot_mm)",
                   "sum(agents.*.qp_infeasible)", "max_violation.position_mm")
_AGG = {"max": np.max, "min": np.min, "sum": np.sum, "mean": np.mean}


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
        """The metric paths of the summary (without ``metric.``), sorted."""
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
        try:
            meta = yaml.safe_load((folder / "sweep.yaml").read_text()) or {}
        except yaml.YAMLError as exc:
            raise ReportError(f"{folder / 'sweep.yaml'}: damaged (not YAML: "
                              f"{str(exc).splitlines()[0]}); the sweep writes it at its start"
                              ) from None
        if not isinstance(meta, dict):
            raise ReportError(f"{folder / 'sweep.yaml'}: damaged (not a mapping)")
    if not summary.exists():
        if not (folder / "journal.jsonl").exists() or not meta:
            raise ReportError(f"{folder}: no summary.parquet (is it a sweep's --out folder?)")
        sweep = load_sweep(folder / "sweep.yaml")
        write_summary(summary, summary_rows(sweep, Journal(folder / "journal.jsonl").read()))
    try:
        rows = pq.read_table(summary).to_pylist()
    except (OSError, ValueError) as exc:    # (pyarrow's ArrowInvalid is a ValueError)
        raise ReportError(f"{summary}: damaged, not a Parquet table ({exc}); delete it and "
                          "`netsim report` writes it again from journal.jsonl") from None
    params = [c[len("param."):] for c in (rows[0] if rows else {}) if c.startswith("param.")]
    variants = list((meta.get("variants") or {}).keys())
    for r in rows:
        if r["variant"] not in variants:
            variants.append(r["variant"])
    return SweepData(folder, rows, params, variants, list(meta.get("metrics") or []),
                     meta.get("name", folder.name))


def point_keys(data: SweepData) -> list[tuple]:
    """The parameter points, as tuples of the parameters' values, in point order."""
    seen: list[tuple] = []
    for r in sorted(data.rows, key=lambda r: r["point"]):
        key = tuple(r.get(f"param.{p}") for p in data.params)
        if key not in seen:
            seen.append(key)
    return seen


def metric_values(data: SweepData, expr: str) -> list[float | None]:
    """The value of a metric expression for every row (None for a failed run):
    a dotted path of the metrics, or ``max/min/sum/mean(pattern)`` over the
    paths a pattern matches (``*`` for any levels)."""
    m = METRIC_RE.match(expr)
    if not m:
        raise ReportError(f"{expr!r} is not a metric (a dotted path, or max/min/sum/mean(...))")
    agg, pattern = (m.group(1), m.group(2)) if m.group(1) else (None, m.group(3))
    rx = path_glob(pattern)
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
    """The metrics to report: ``chosen``, else the sweep file's, else those of
    :data:`DEFAULT_METRICS` the runs have, else the first eight columns."""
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
