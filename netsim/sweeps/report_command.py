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
``report.txt``, ``table.csv`` and ``paired.csv``. With ``--rrd``, chosen
runs (by default the worst of each variant) overlaid in one Rerun recording,
``DIR/report/sweep.rrd`` (:mod:`~netsim.sweeps.report_view`).

This module puts the report together (:func:`report`) and is the command
(:func:`main`); the parts are :mod:`~netsim.sweeps.report_data` (reading),
:mod:`~netsim.sweeps.stats` and :mod:`~netsim.sweeps.analysis` (numbers),
:mod:`~netsim.sweeps.report_tables`, :mod:`~netsim.sweeps.report_plots` and
:mod:`~netsim.sweeps.report_view`.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Sequence

from ..errors import EXIT_OK, ReportError, UsageError
from .analysis import analyse
from .report_data import headline_metrics, load, point_keys
from .report_plots import plot
from .report_tables import format_analysis, format_failures, write_csv
from .report_view import plan_view, view_file, write_view


def report(folder: str | Path, metrics: Sequence[str] | None = None, level: float = 0.95,
           plots: bool = True) -> str:
    """The report's text; writes ``DIR/report/`` (text, CSV tables, plots)."""
    data = load(folder)
    if not data.rows:
        raise ReportError(f"{folder}: the sweep has no finished runs yet")
    exprs = headline_metrics(data, metrics)
    ok = sum(r["status"] == "ok" for r in data.rows)
    replicates = len({r["replicate"] for r in data.rows})
    points = point_keys(data)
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
    failures = format_failures(data)
    if failures:
        parts.append(failures)
    out = Path(folder) / "report"
    out.mkdir(exist_ok=True)
    text = "\n\n".join(parts)
    (out / "report.txt").write_text(text + "\n")
    write_csv(out, data, analyses)
    if plots:
        written = [p for a in analyses for p in plot(data, a, out)]
        text += "\n\nplots: " + ", ".join(str(p) for p in written)
    return text


def main(args: Any) -> int:
    """``netsim report`` (called by :mod:`netsim.cli`); a :class:`ReportError`
    propagates to the command line, which reports it. The sweep view's runs
    are chosen before anything is written, so that a wrong ``--metric`` or
    ``--runs`` costs nothing."""
    run_ids = [r for text in args.runs for r in text.split(",") if r]
    if args.runs and not run_ids:
        raise UsageError(f"--runs {' '.join(args.runs)!r} names no run: give RUN_ID[,RUN_ID...]")
    if run_ids and args.rrd is None:
        raise UsageError("--runs names the runs of the sweep view: use it with --rrd")
    plan, rrd = None, None
    if args.rrd is not None:
        rrd = view_file(args.dir, args.rrd or None)      # (first: never over an input)
        plan = plan_view(load(args.dir), args.metric[0] if args.metric else None, run_ids)
    print(report(args.dir, args.metric or None, args.confidence, plots=not args.no_plots))
    if plan is not None:
        print(write_view(plan, rrd))
    return EXIT_OK
