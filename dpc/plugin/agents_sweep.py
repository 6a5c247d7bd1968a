"""The metric tables of docs/dpc.md's M-agent sweeps ("M agents: sweeps"),
from a finished sweep of ``experiments/sweeps/agents_*.yaml``:

    python -m dpc.plugin.agents_sweep runs/agents_starts

One column per variant, one row per metric, over its runs: a count is given
as its total, the runs where it is not zero and its largest value in one run
("0 (runs > 0: 0; worst 0)"); QP infeasibility and fallbacks, tube exits
summed over the agents (and the checks made), estimates outside the error
bound their design claims (where it claims one), the bounds' worst violations,
the final formation error (the largest position deviation of any agent from
20 s on), the settling time, the updates the agents' links dropped and the
reference steps the agents extrapolated, the largest start coordinate.
"""
from __future__ import annotations

import argparse
import math
import sys
from collections import Counter
from pathlib import Path
from typing import Any

import numpy as np

from netsim.sweeps import load

from .comparison import _cols, _maxcols

#: Characters of a failed run's reason kept in the table.
REASON_CHARS = 160


def _count(values: np.ndarray) -> str:
    v = np.nan_to_num(np.asarray(values, float))
    return f"{int(v.sum())} (runs > 0: {int((v > 0).sum())}; worst {v.max():g})"


def _metric(rows: list[dict[str, Any]], name: str) -> np.ndarray:
    return np.asarray([math.nan if r.get(name) is None else r[name] for r in rows], float)


def column(rows: list[dict[str, Any]]) -> dict[str, str]:
    """The table's cells of one variant's runs (the summary's rows)."""
    ok = [r for r in rows if r["status"] == "ok"]
    out = {"runs ok / failed": f"{len(ok)} / {len(rows) - len(ok)}"}
    reasons = Counter(str(r.get("error"))[:REASON_CHARS] for r in rows if r["status"] != "ok")
    if reasons:
        out["failed runs"] = "; ".join(f"{n} x {why}" for why, n in
                                       sorted(reasons.items(), key=lambda kv: (-kv[1], kv[0])))
    starts = [r["start_abs_mm"] for r in rows if r["status"] != "ok" and "start_abs_mm" in r]
    if starts:
        out["failed runs' largest start abs p0, mm"] = f"{min(starts):.3g}-{max(starts):.3g}"
    if not ok:
        return out
    out["QP infeasible (all agents)"] = _count(_metric(ok, "metric.qp.infeasible"))
    out["fallbacks"] = _count(_metric(ok, "metric.qp.fallbacks"))
    out["tube exits (sum over agents)"] = _count(_cols(ok, "tube.exits"))
    out["tube checks / unchecked"] = (f"{int(np.nansum(_cols(ok, 'tube.checked')))} / "
                                      f"{int(np.nansum(_cols(ok, 'tube.unchecked')))}")
    out["tube used, worst"] = f"{np.nanmax(_maxcols(ok, 'tube.used')):.4f}"
    est_checked = float(np.nansum(_cols(ok, "estimate_error.checked")))
    if est_checked:         # (a design that claims a bound on its estimates' error)
        out["estimates outside their claim (sum over agents)"] = \
            _count(_cols(ok, "estimate_error.exits"))
        out["estimate checks / unchecked"] = (
            f"{int(est_checked)} / {int(np.nansum(_cols(ok, 'estimate_error.unchecked')))}")
        out["estimate error box used, worst"] = \
            f"{np.nanmax(_maxcols(ok, 'estimate_error.used')):.4f}"
    for name, unit in (("position_mm", "mm"), ("velocity_mm_s", "mm/s"), ("force_mN", "mN")):
        v = _metric(ok, f"metric.max_violation.{name}")
        out[f"{name.split('_')[0]} bound exceeded"] = \
            f"runs > 0: {int((v > 0).sum())}; worst {np.nanmax(v):g} {unit}"
    final = _maxcols(ok, "steady.max_mm")
    out["final error: largest abs p from 20 s, mm"] = \
        f"median {np.nanmedian(final):.2g}; worst {np.nanmax(final):.2g}"
    st = _metric(ok, "metric.settling_time_s")
    never = int(np.isnan(st).sum())
    out["settling time, s"] = (f"median {np.nanmedian(st):.3g}; worst {np.nanmax(st):.3g}; "
                               f"never {never}" if never < len(st) else f"never {never}")
    dropped = _metric(ok, "metric.packets.links.dropped")
    if not np.all(np.isnan(dropped)):
        sent = _metric(ok, "metric.packets.links.sent")
        out["updates dropped on the links"] = (f"mean {np.nanmean(dropped):.1f} of "
                                               f"{np.nanmean(sent):.0f} sent; "
                                               f"{np.nanmin(dropped):g}-{np.nanmax(dropped):g}")
    received = _cols(ok, "references.received")
    if not np.all(np.isnan(received)):
        out["reference updates received"] = (f"mean {np.nanmean(received):.1f}; "
                                             f"{np.nanmin(received):g}-{np.nanmax(received):g}")
    ext, never = _cols(ok, "references.extrapolated"), _cols(ok, "references.never_arrived")
    out["reference steps extrapolated (never arrived)"] = (
        f"mean {np.nanmean(ext):.1f} ({np.nanmean(never):.1f}); "
        f"max {np.nanmax(ext):g} ({np.nanmax(never):g})")
    start = np.maximum(_maxcols(ok, "axes.x.initial_mm"), -_mincols(ok, "axes.x.initial_mm"))
    start = np.maximum(start, np.maximum(_maxcols(ok, "axes.y.initial_mm"),
                                         -_mincols(ok, "axes.y.initial_mm")))
    out["largest start abs p0, mm"] = f"{np.nanmin(start):.3g}-{np.nanmax(start):.3g}"
    setup = _metric(ok, "wall.run.setup_wall_s")
    out["wall per run, s (median; of it set-up)"] = (
        f"{np.nanmedian(_metric(ok, 'wall.run.wall_s') + setup):.2f}; {np.nanmedian(setup):.2f}")
    return out


def _mincols(rows: list[dict[str, Any]], pattern: str) -> np.ndarray:
    return -_maxcols([{k: (-v if isinstance(v, (int, float)) else v) for k, v in r.items()}
                      for r in rows], pattern)


def failed_starts(folder: Path, rows: list[dict[str, Any]]) -> None:
    """Add ``start_abs_mm``, the largest |p| of its start (mm), to every failed
    run of ``rows`` whose experiment draws its start (``setup.random_start``)
    or gives it: the run's x(0) from its seed, as the run drew it (a failed
    run has no metrics to say where it started)."""
    from netsim import Simulation
    from netsim.experiments import ExperimentError, validate
    from netsim.sweeps.loading import load_sweep
    from netsim.sweeps.patterns import dotted

    from ..casestudy.carts import CART_LAYOUT
    from .params import CartsParams
    from .setups import RANDOM_START_STREAM

    failed = {r["run_id"]: r for r in rows if r["status"] != "ok"}
    if not failed:
        return
    for run in load_sweep(folder / "sweep.yaml").runs:
        if run.run_id not in failed:
            continue
        try:
            p = validate(Path(run.experiment), {dotted(k): v for k, v in run.overrides})[2]
        except ExperimentError:    # the experiment no longer validates: no start to give
            continue
        if not isinstance(p, CartsParams):
            continue
        rng = Simulation(seed=run.seed).rng(RANDOM_START_STREAM) if p.random_start else None
        x0 = np.asarray(p.x0(rng), float).reshape(p.graph.agents, -1)
        failed[run.run_id]["start_abs_mm"] = float(np.abs(x0[:, list(CART_LAYOUT.positions)]).max())


def table(folder: Path) -> str:
    """The markdown table of a finished M-agent sweep in ``folder``."""
    data = load(folder)
    failed_starts(Path(folder), data.rows)
    variants = [v for v in data.variants if any(r["variant"] == v for r in data.rows)]
    cols = {v: column([r for r in data.rows if r["variant"] == v]) for v in variants}
    reps = max(sum(r["variant"] == v for r in data.rows) for v in variants)
    keys = list(dict.fromkeys(k for c in cols.values() for k in c))
    lines = [f"| metric ({reps} replicates each) | " + " | ".join(f"`{v}`" for v in variants)
             + " |", "| --- |" + " --- |" * len(variants)]
    lines += [f"| {k} | " + " | ".join(cols[v].get(k, "-") for v in variants) + " |"
              for k in keys]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m dpc.plugin.agents_sweep",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("dir", type=Path, help="the sweep's output folder")
    print(table(parser.parse_args(argv).dir))
    return 0


if __name__ == "__main__":
    sys.exit(main())
