"""The metric tables of docs/dpc.md's M-agent sweeps ("M agents: sweeps"),
from a finished sweep of ``experiments/sweeps/agents_*.yaml``:

    python -m dpc.plugin.agents_sweep runs/agents_starts

One column per variant, one row per metric, over its runs: a count is given
as its total, the runs where it is not zero and its largest value in one run
("0 (runs > 0: 0; worst 0)"); QP infeasibility and fallbacks, tube exits
summed over the agents (and the checks made), the bounds' worst violations,
the final formation error (the largest position deviation of any agent from
20 s on), the settling time, the updates the agents' links dropped and the
reference steps the agents extrapolated, the largest start coordinate.
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

from netsim.sweeps import load

from .comparison import _cols, _maxcols


def _count(values: np.ndarray) -> str:
    v = np.nan_to_num(np.asarray(values, float))
    return f"{int(v.sum())} (runs > 0: {int((v > 0).sum())}; worst {v.max():g})"


def _metric(rows: list[dict[str, Any]], name: str) -> np.ndarray:
    return np.asarray([math.nan if r.get(name) is None else r[name] for r in rows], float)


def column(rows: list[dict[str, Any]]) -> dict[str, str]:
    """The table's cells of one variant's runs (the summary's rows)."""
    ok = [r for r in rows if r["status"] == "ok"]
    out = {"runs ok / failed": f"{len(ok)} / {len(rows) - len(ok)}"}
    failed = sorted({str(r.get("error"))[:100] for r in rows if r["status"] != "ok"})
    if failed:
        out["failed runs"] = "; ".join(failed)
    if not ok:
        return out
    out["QP infeasible (all agents)"] = _count(_metric(ok, "metric.qp.infeasible"))
    out["fallbacks"] = _count(_metric(ok, "metric.qp.fallbacks"))
    out["tube exits (sum over agents)"] = _count(_cols(ok, "tube.exits"))
    out["tube checks / unchecked"] = (f"{int(np.nansum(_cols(ok, 'tube.checked')))} / "
                                      f"{int(np.nansum(_cols(ok, 'tube.unchecked')))}")
    out["tube used, worst"] = f"{np.nanmax(_maxcols(ok, 'tube.used')):.4f}"
    for name, unit in (("position_mm", "mm"), ("velocity_mm_s", "mm/s"), ("force_mN", "mN")):
        v = _metric(ok, f"metric.max_violation.{name}")
        out[f"{name.split('_')[0]} bound exceeded"] = \
            f"runs > 0: {int((v > 0).sum())}; worst {np.nanmax(v):g} {unit}"
    final = _maxcols(ok, "steady.max_mm")
    out["final error: largest abs p from 20 s, mm"] = \
        f"median {np.nanmedian(final):.2g}; worst {np.nanmax(final):.2g}"
    st = _metric(ok, "metric.settling_time_s")
    out["settling time, s"] = (f"median {np.nanmedian(st):.3g}; worst {np.nanmax(st):.3g}; "
                               f"never {int(np.isnan(st).sum())}")
    dropped = _metric(ok, "metric.packets.links.dropped")
    if not np.all(np.isnan(dropped)):
        sent = _metric(ok, "metric.packets.links.sent")
        out["updates dropped on the links"] = (f"mean {np.nanmean(dropped):.1f} of "
                                               f"{np.nanmean(sent):.0f} sent; "
                                               f"{np.nanmin(dropped):g}-{np.nanmax(dropped):g}")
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


def table(folder: Path) -> str:
    """The markdown table of a finished M-agent sweep in ``folder``."""
    data = load(folder)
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
