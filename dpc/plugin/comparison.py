"""The comparison table of docs/robust-design.md, from a finished sweep of
``experiments/sweeps/robust_comparison.yaml`` (or its stress runs):

    python -m dpc.plugin.comparison runs/robust_comparison

One row per variant: what its design covers of the real noise, the horizon it
needs from the start, then over the runs: failed runs (with the first reason),
infeasible QPs, skipped and fallback steps, the worst true |v|, |F|, |p| and the
samples over the limits, the share of control steps outside the tube the
design claims, how much of that tube is used, settling time, the error after
the transient, and the QP solve time.
"""
from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

from netsim import SetupError, controller_registry
from netsim.experiments import validate
from netsim.experiments.metrics import settled_all
from netsim.sweeps import load, load_sweep
from netsim.sweeps.patterns import dotted

from ..casestudy.params import NoiseParams
from ..mpc.design import Design
from ..mpc.tube_design import TubeDesign


def _design_boxes(design: Design) -> tuple[tuple[np.ndarray, np.ndarray],
                                              tuple[np.ndarray, np.ndarray]] | None:
    """The v and w boxes a robust design's guarantee covers, ((lo, hi), (lo, hi)), or
    None (a nominal design covers none)."""
    if isinstance(design, TubeDesign) and design.tube is not None:
        t = design.tube
        return ((np.asarray(t.v_low, float), np.asarray(t.v_high, float)),
                (np.asarray(t.w_low, float), np.asarray(t.w_high, float)))
    if design.settings.robust:
        v, w = (np.asarray(b, float) for b in (design.settings.v_bound, design.settings.w_bound))
        return (-v, v), (-w, w)
    return None


def _share(box: tuple[np.ndarray, np.ndarray], real: tuple[np.ndarray, np.ndarray]) -> float:
    """The share of the ``real`` box's volume inside ``box``."""
    (dlo, dhi), (lo, hi) = box, real
    return float(np.prod(np.clip((np.minimum(dhi, hi) - np.maximum(dlo, lo)) / (hi - lo),
                                 0, 1)))


def _design_cell(design: Design) -> tuple[str, str]:
    """(the design's v box, whether its boxes cover the real noise's).

    The real noise is the thesis's measured one: v in the box V of (3.3)
    and w in W of (3.6) (:class:`~dpc.casestudy.params.NoiseParams`'
    defaults), not the file's ``setup.case.noise``, which a variant may
    shrink (and the simulated draws with it): a design that covers a shrunk
    box does not cover the real noise, though its runs may never see more."""
    boxes = _design_boxes(design)
    if boxes is None:
        return "none (nominal)", "no"
    real = NoiseParams()
    (vlo, vhi), _ = boxes
    text = f"[{', '.join(f'{v:g}' for v in vlo)}]..[{', '.join(f'{v:g}' for v in vhi)}] mm"
    shares = {name: _share(box, (np.asarray(lo, float), np.asarray(hi, float)))
              for name, box, lo, hi in (("v", boxes[0], real.v_low, real.v_high),
                                        ("w", boxes[1], real.w_low, real.w_high))}
    short = [f"{name} {100 * share:.2g} % of its box" for name, share in shares.items()
             if share < 1]
    return text, ("yes, 100 %" if not short else "no: " + ", ".join(short))


def _start(params: Any, design: Any) -> np.ndarray:
    """The team's x(0): the carts' ``x0_deviation``, or the replica's
    ``p0_deviation`` positions at rest."""
    if hasattr(params, "x0_deviation"):
        return np.asarray(params.x0(), float)
    layout = design.model.layout
    dev = np.asarray(params.p0_deviation, float).reshape(-1, len(layout.positions))
    return np.concatenate([layout.assemble(d, np.zeros_like(d)) for d in dev])


def variant_designs(sweep_file: Path) -> dict[str, dict[str, Any]]:
    """Per variant: its design's coverage of the real noise (:func:`_design_cell`), its state
    (feasible or the first problem) and the horizon from the start."""
    sweep = load_sweep(sweep_file)
    out: dict[str, dict[str, Any]] = {}
    for run in sweep.runs:
        if run.variant in out:
            continue
        _, plugin, params = validate(run.experiment, {dotted(k): v for k, v in run.overrides})
        design = plugin.design(params)   # type: ignore[attr-defined]
        box, covers = _design_cell(design)
        cell: dict[str, Any] = {"v_box": box, "covers": covers,
                                "design": "feasible" if design.feasible else
                                f"empty: {design.problems[0]}"}
        if design.feasible:
            cls = controller_registry.resolve(params.controller)
            try:
                init = cls.references(design, _start(params, design))
                cell["horizon"] = str(init.horizon)
            except SetupError as exc:
                cell["horizon"] = f"none: {str(exc).splitlines()[0][:60]}"
        else:
            cell["horizon"] = "-"
        out[run.variant] = cell
    return out


def _cols(rows: list[dict[str, Any]], pattern: str) -> np.ndarray:
    """Per run, the sum over agents of ``metric.agents.<agent>.<pattern>``."""
    out = []
    for r in rows:
        vals = [v for k, v in r.items() if k.startswith("metric.agents.")
                and k.endswith("." + pattern) and v is not None]
        out.append(float(np.nansum(vals)) if vals else math.nan)
    return np.asarray(out)


def _maxcols(rows: list[dict[str, Any]], pattern: str) -> np.ndarray:
    out = []
    for r in rows:
        vals = [v for k, v in r.items() if k.startswith("metric.agents.")
                and k.endswith("." + pattern) and v is not None and not math.isnan(v)]
        out.append(max(vals) if vals else math.nan)
    return np.asarray(out)


def _settling(rows: list[dict[str, Any]]) -> str:
    """The median over runs of the run's settling time, from its axes'
    (:func:`netsim.experiments.metrics.settled_all`: a run with an axis
    that never settles has none, so the median counts it as later than
    all), and how many runs never settle."""
    per_run = []
    for r in rows:
        axes = [v for k, v in r.items() if k.startswith("metric.agents.")
                and k.endswith(".settling_time_s")]
        per_run.append(settled_all(axes) if axes else math.nan)
    never = int(sum(math.isnan(t) for t in per_run))
    if not per_run:
        return "-"
    median = float(np.median([math.inf if math.isnan(t) else t for t in per_run]))
    text = "never" if math.isinf(median) else _fmt(median)
    return text + (f" ({never} never)" if never else "")


def _stale(rows: list[dict[str, Any]]) -> str:
    """The steps whose state had no measurement within the design's age bound
    (``agents.<a>.stale_steps``), over the runs: steps the guarantee does not
    cover, so a tube column of 0 exits says nothing of them; "-" where the
    controllers have no age bound (the metric is null)."""
    vals = [v for r in rows for k, v in r.items()
            if k.startswith("metric.agents.") and k.count(".") == 3
            and k.endswith(".stale_steps") and v is not None and not math.isnan(v)]
    return str(int(sum(vals))) if vals else "-"


def _fmt(v: float, digits: int = 1) -> str:
    return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.{digits}f}"


def table(folder: Path, sweep_file: Path | None = None) -> str:
    """The markdown table of a finished comparison sweep in ``folder``."""
    data = load(folder)
    sweep_file = sweep_file or folder / "sweep.yaml"
    designs = variant_designs(sweep_file)
    header = ["row", "design's v box", "covers the real noise", "design", "N from start",
              "runs ok / all", "infeasible QPs", "skipped steps (start-up)", "fallback steps",
              "worst |v| mm/s", "worst |F| mN", "worst |p| mm", "samples over limits",
              "steps outside tube", "estimates outside their claim",
              "stale steps (not covered)", "tube used (max)",
              "settling s (median)",
              "error after 20 s: RMS / max mm", "QP ms (median)"]
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for variant, info in designs.items():
        rows = [r for r in data.rows if r["variant"] == variant]
        ok = [r for r in rows if r["status"] == "ok"]
        n_ok, n = len(ok), len(rows)
        if not ok:
            reason = next((r.get("error") for r in rows if r.get("error")), "")
            cells = [variant, info["v_box"], info["covers"], info["design"], info["horizon"],
                     f"0 / {n}: {str(reason)[:70]}"] + ["-"] * (len(header) - 6)
            lines.append("| " + " | ".join(cells) + " |")
            continue

        def metric(name: str, rows_: list = ok) -> np.ndarray:
            return np.asarray([r.get(name, math.nan) for r in rows_], float)

        steps = float(np.nansum(_cols(ok, "tube.checked")))
        exits = float(np.nansum(_cols(ok, "tube.exits")))
        # (chapter 4's DPC claims nothing of the state it plans from: none checked)
        est_checked = float(np.nansum(_cols(ok, "estimate_error.checked")))
        est_exits = float(np.nansum(_cols(ok, "estimate_error.exits")))
        over = float(np.nansum(_cols(ok, "violations.velocity.count"))
                     + np.nansum(_cols(ok, "violations.force.count"))
                     + np.nansum(_cols(ok, "violations.position.count")))
        rms = _maxcols(ok, "steady.rms_mm")
        mx = _maxcols(ok, "steady.max_mm")
        cells = [
            variant, info["v_box"], info["covers"], info["design"], info["horizon"],
            f"{n_ok} / {n}",
            f"{int(np.nansum(metric('metric.qp.infeasible')))}",
            f"{int(np.nansum(metric('metric.qp.no_state')))}",
            f"{int(np.nansum(metric('metric.qp.fallbacks')))}",
            _fmt(np.nanmax(_maxcols(ok, "violations.velocity.worst_mm_s"))),
            _fmt(np.nanmax(_maxcols(ok, "violations.force.worst_mN"))),
            _fmt(np.nanmax(_maxcols(ok, "violations.position.worst_mm"))),
            f"{int(over)}",
            f"{int(exits)} of {int(steps)} ({100 * exits / steps:.2f} %)" if steps else "-",
            f"{int(est_exits)} of {int(est_checked)} ({100 * est_exits / est_checked:.2f} %)"
            if est_checked else "-",
            _stale(ok),
            _fmt(np.nanmax(_maxcols(ok, "tube.used")), 2),
            _settling(ok),
            f"{_fmt(float(np.nanmedian(rms)))} / {_fmt(float(np.nanmax(mx)))}",
            _fmt(float(np.nanmedian(metric("wall.qp.time.median_ms"))), 2),
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m dpc.plugin.comparison",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("dir", type=Path, help="the sweep's output folder")
    parser.add_argument("--sweep", type=Path, default=None,
                        help="the sweep file (default: DIR/sweep.yaml)")
    args = parser.parse_args(argv)
    print(table(args.dir, args.sweep))
    return 0


if __name__ == "__main__":
    sys.exit(main())
