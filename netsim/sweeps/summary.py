"""``summary.parquet``: one row per journalled run (its parameters, status
and flattened metrics; what depends on how the run was executed, not on the
sweep file and its seed, apart in ``wall.*`` columns: wall-clock values, the
worker, the attempts), and the comparison of two summaries on their
deterministic columns."""
from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

from .patterns import path_glob
from .runs import Sweep

#: Metrics left out of the summary (the seed has its own column).
SKIPPED_METRICS = ("run.seed",)
#: The ``wall.*`` columns of how each run was executed, and the journal
#: fields they come from.
EXECUTION_COLUMNS = {"wall.run_s": "wall_s", "wall.worker": "worker",
                     "wall.finished_at": "finished_at", "wall.attempts": "attempts"}


def flatten(tree: Any, prefix: str = "") -> dict[str, Any]:
    """Nested dicts and lists to ``a.b.0.c`` keys; numbers only (bools as 0/1,
    None as NaN; strings are left out)."""
    out: dict[str, Any] = {}
    if isinstance(tree, dict):
        items = tree.items()
    elif isinstance(tree, (list, tuple)):
        items = enumerate(tree)
    else:
        if isinstance(tree, bool):
            out[prefix] = int(tree)
        elif isinstance(tree, (int, float)) or tree is None:
            out[prefix] = float("nan") if tree is None else tree
        return out
    for k, v in items:
        out.update(flatten(v, f"{prefix}.{k}" if prefix else str(k)))
    return out


def summary_rows(sweep: Sweep, entries: dict[str, dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per journalled run of ``sweep``, sorted by run id."""
    wall = [path_glob(p) for p in sweep.wall_clock_patterns]
    skipped = set(SKIPPED_METRICS)
    rows = []
    for run in sorted(sweep.runs, key=lambda r: r.run_id):
        e = entries.get(run.run_id)
        if e is None:
            continue
        row: dict[str, Any] = {"run_id": run.run_id, "point": run.point, "variant": run.variant}
        for p in sweep.parameters:
            row[f"param.{p}"] = run.params.get(p)
        row.update(replicate=run.replicate, seed=run.seed, status=e["status"],
                   error=_first_line(e.get("error")))
        for k, v in flatten(e.get("metrics") or {}).items():
            if k in skipped:
                continue
            row[("wall." if any(g.match(k) for g in wall) else "metric.") + k] = v
        # how the run was executed: a worker lost and the run retried is one
        # more attempt, not another result
        row.update({k: e.get(f) for k, f in EXECUTION_COLUMNS.items()})
        rows.append(row)
    return rows


def _first_line(text: str | None) -> str | None:
    if not text:
        return None
    lines = text.strip().splitlines()
    return lines[0] + (f" (+{len(lines) - 1} lines)" if len(lines) > 1 else "")


def _column(values: list[Any]) -> Any:
    """A pyarrow array of the narrowest type that holds every value (JSON
    text for lists and mappings)."""
    import pyarrow as pa

    present = [v for v in values if v is not None]
    if present and all(isinstance(v, bool) for v in present):
        return pa.array(values, pa.bool_())
    if present and all(isinstance(v, int) and not isinstance(v, bool) for v in present):
        return pa.array(values, pa.int64())
    if present and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in present):
        return pa.array([None if v is None else float(v) for v in values], pa.float64())
    if all(v is None or isinstance(v, str) for v in values):
        return pa.array(values, pa.string())
    return pa.array([None if v is None else json.dumps(v) for v in values], pa.string())


def summary_table(rows: list[dict[str, Any]]) -> Any:
    """The rows as a pyarrow table: the run's columns, then ``metric.*`` and
    ``wall.*`` columns in sorted order (null where a run lacks one)."""
    import pyarrow as pa

    head = []
    for row in rows:
        for k in row:
            if not k.startswith(("metric.", "wall.")) and k not in head:
                head.append(k)
    if not head:
        head = ["run_id", "point", "variant", "replicate", "seed", "status", "error"]
    tail = sorted({k for row in rows for k in row if k.startswith("metric.")}) + \
        sorted({k for row in rows for k in row if k.startswith("wall.")})
    return pa.table({k: _column([row.get(k) for row in rows]) for k in head + tail})


def write_summary(path: Path, rows: list[dict[str, Any]]) -> None:
    """Write the rows to ``path`` as Parquet, replacing it atomically."""
    import pyarrow.parquet as pq

    tmp = path.with_suffix(".parquet.tmp")
    pq.write_table(summary_table(rows), tmp)
    os.replace(tmp, path)


def deterministic_columns(names: list[str]) -> list[str]:
    """Columns that depend only on the sweep file and the seeds (not ``wall.*``)."""
    return [n for n in names if not n.startswith("wall.")]


def compare_summaries(a: str | Path, b: str | Path) -> list[str]:
    """Differences between two ``summary.parquet`` files on their deterministic
    columns (empty: the same runs with the same results)."""
    import pyarrow.parquet as pq

    ta, tb = pq.read_table(a), pq.read_table(b)
    ca, cb = deterministic_columns(ta.column_names), deterministic_columns(tb.column_names)
    if ca != cb:
        return [f"columns differ: only in {a}: {sorted(set(ca) - set(cb))}, "
                f"only in {b}: {sorted(set(cb) - set(ca))}"]
    ra, rb = ta.select(ca).to_pylist(), tb.select(cb).to_pylist()
    if len(ra) != len(rb):
        return [f"{len(ra)} rows against {len(rb)}"]
    diffs = []
    for x, y in zip(ra, rb):
        for k in ca:
            u, v = x[k], y[k]
            same = u == v or (isinstance(u, float) and isinstance(v, float)
                              and math.isnan(u) and math.isnan(v))
            if not same:
                diffs.append(f"{x['run_id']}: {k}: {u!r} != {v!r}")
    return diffs
