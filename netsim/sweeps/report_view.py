"""``netsim report DIR --rrd``: the sweep view, chosen runs of a sweep
overlaid in one Rerun recording with the replay's blueprint (one panel per
quantity and unit, one curve per run; the arena with every run's paths).

The runs (:func:`plan_view`) are, by default, the worst of each variant at
each parameter point by one metric (the first ``--metric``, else the sweep
file's first headline metric, else the first of
:data:`~netsim.sweeps.report_data.DEFAULT_METRICS` the runs have): the run
with the largest value, a non-finite value (a run that never settles) the
largest of all, the lowest replicate on a tie. ``--runs`` names them
instead. A run that failed or whose log is missing (the sweep ran without
``--keep-logs``) is named and skipped. Each run's entities go under its
name, ``<variant>/seed<seed>`` (``p<point>/<variant>/seed<seed>`` when the
sweep has several points): see :mod:`netsim.views.prefix`.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

from ..errors import LogError, ReportError
from ..experiments.out_dir import check_out_file, make_out_dir
from ..logs.reader import check_log
from ..views.overlay import overlay_to_rrd
from ..views.prefix import RunTag, path_part
from .journal import Journal
from .report_data import SweepData, headline_metrics, metric_values

#: The sweep view's file in ``DIR/report/`` when ``--rrd`` names none.
DEFAULT_RRD = "sweep.rrd"
#: How many failed runs the output names (the report lists them all by reason).
NAMED_FAILURES = 10


@dataclass(frozen=True)
class ViewRun:
    """One run shown: its id, where it goes (:class:`RunTag`), its value of
    the plan's metric and its log."""

    run_id: str
    tag: RunTag
    value: float
    log: Path


@dataclass
class ViewPlan:
    """The runs of a sweep view, and those left out with the reason."""

    folder: Path
    metric: str
    named: bool                      # --runs named them (else: worst of each variant)
    runs: list[ViewRun] = field(default_factory=list)
    failed: list[str] = field(default_factory=list)            # run ids
    missing: list[tuple[str, str]] = field(default_factory=list)   # run id, why


def _rank(value: float | None) -> float:
    """A run's place in the ranking: a non-finite value (never settled) is the worst."""
    return math.inf if value is None or not math.isfinite(value) else value


def _worst(data: SweepData, values: list[float | None]) -> list[int]:
    """Row indices of the worst ok run of each (point, variant), in point,
    then variant order."""
    cells: dict[tuple[int, str], list[int]] = {}
    for i, row in enumerate(data.rows):
        if row["status"] == "ok":
            cells.setdefault((row["point"], row["variant"]), []).append(i)
    order = {v: k for k, v in enumerate(data.variants)}
    out = []
    for point, variant in sorted(cells, key=lambda c: (c[0], order[c[1]])):
        rows = cells[(point, variant)]
        out.append(max(rows, key=lambda i: (_rank(values[i]), -data.rows[i]["replicate"])))
    return out


def _named(data: SweepData, run_ids: Sequence[str]) -> list[int]:
    index = {row["run_id"]: i for i, row in enumerate(data.rows)}
    unknown = [r for r in run_ids if r not in index]
    if unknown:
        example = data.rows[0]["run_id"] if data.rows else "p000-VARIANT-r000"
        raise ReportError(f"{data.folder}: --runs names runs the sweep does not have: "
                          f"{', '.join(unknown)} (run ids look like {example}: see "
                          "summary.parquet)")
    return list(dict.fromkeys(index[r] for r in run_ids))


def _tag_name(row: dict[str, Any], several_points: bool) -> str:
    name = f"{path_part(row['variant'])}/seed{row['seed']}"
    return f"p{row['point']:03d}/{name}" if several_points else name


def _no_log(log: Path, entry: dict[str, Any]) -> str:
    """Why a run cannot be shown without its log, and how to get one."""
    again = entry.get("reproduce")
    return (f"no log {log} (the sweep keeps them with --keep-logs"
            + (f"; this run alone: {again} --out DIR)" if again else ")"))


def plan_view(data: SweepData, metric: str | None = None,
              run_ids: Sequence[str] = ()) -> ViewPlan:
    """The runs of the sweep view of ``data``: ``run_ids``, or the worst of
    each variant at each point by ``metric`` (see the module docstring).

    Raises
    ------
    ReportError
        ``metric`` is not a metric of the runs, ``run_ids`` names a run the
        sweep does not have, or no chosen run can be shown (each named with
        why).
    """
    metric = metric or next(iter(headline_metrics(data)), None)
    if metric is None:
        raise ReportError(f"{data.folder}: the runs have no metrics to choose runs by")
    values = metric_values(data, metric)
    chosen = _named(data, run_ids) if run_ids else _worst(data, values)
    plan = ViewPlan(data.folder, metric, bool(run_ids))
    plan.failed = [r["run_id"] for r in data.rows if r["status"] != "ok"
                   and (not run_ids or r["run_id"] in run_ids)]
    several = len({r["point"] for r in data.rows}) > 1
    journal: dict[str, Any] | None = None      # read only if a log is missing
    for i in chosen:
        row = data.rows[i]
        if row["status"] != "ok":
            continue
        log = data.folder / "runs" / row["run_id"] / "run.mcap"
        if not log.exists():
            if journal is None:
                journal = Journal(data.folder / "journal.jsonl").read()
            plan.missing.append((row["run_id"], _no_log(log, journal.get(row["run_id"], {}))))
            continue
        try:
            check_log(log)
        except LogError as exc:
            plan.missing.append((row["run_id"], str(exc)))
            continue
        tag = RunTag.nth(_tag_name(row, several), len(plan.runs))
        plan.runs.append(ViewRun(row["run_id"], tag, float(values[i]), log))
    if not plan.runs:
        why = [f"{r}: {w}" for r, w in plan.missing] + [f"{r}: failed" for r in plan.failed]
        raise ReportError(f"{data.folder}: no run to show in the sweep view: "
                          + "; ".join(why[:3]) + (f" (+{len(why) - 3} more)" if len(why) > 3
                                                  else ""))
    return plan


def view_file(folder: str | Path, rrd: str | Path | None = None) -> Path:
    """Where the sweep view goes (``rrd``, default ``DIR/report/sweep.rrd``),
    checked before anything is done, so that a wrong path costs nothing
    (:func:`~netsim.experiments.out_dir.check_out_file`: a ``.rrd`` name, so
    that the sweep's own journal or summary is never written over); the
    default's folder is made.

    Raises
    ------
    OutputError
        The file cannot be written (not a .rrd name, a folder of that name,
        no such folder, no permission).
    """
    path = Path(rrd) if rrd else Path(folder) / "report" / DEFAULT_RRD
    if not rrd:
        make_out_dir(path.parent)
    return check_out_file(path, ".rrd", "--rrd (the sweep view)")


def write_view(plan: ViewPlan, rrd: str | Path | None = None) -> str:
    """Write the sweep view of ``plan`` to ``rrd`` (:func:`view_file`);
    returns what to print: the runs shown, those skipped and why, and the
    file."""
    rrd = view_file(plan.folder, rrd)
    rows = overlay_to_rrd([(r.tag, r.log) for r in plan.runs], rrd)
    how = ("the runs named by --runs" if plan.named else
           "the worst run of each variant (largest value; non-finite counts as the largest)")
    lines = [f"sweep view: {how}, by {plan.metric}:"]
    name_w = max(len(r.tag.name) for r in plan.runs)
    id_w = max(len(r.run_id) for r in plan.runs)
    lines += [f"  {r.tag.name:<{name_w}}  {r.run_id:<{id_w}}  {plan.metric} = {r.value:g}"
              for r in plan.runs]
    lines += [f"skipped {run_id}: {why}" for run_id, why in plan.missing]
    if plan.failed:
        names = ", ".join(plan.failed[:NAMED_FAILURES])
        more = len(plan.failed) - NAMED_FAILURES
        lines.append(f"skipped {len(plan.failed)} failed run(s): {names}"
                     + (f" (+{more} more; report.txt lists them by reason)" if more > 0 else ""))
    lines.append(f"-> {rrd}: {len(plan.runs)} runs, {len(rows)} entities, "
                 f"{sum(rows.values())} rows (open it with: rerun {rrd})")
    return "\n".join(lines)
