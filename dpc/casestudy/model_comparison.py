"""Nonlinear carts (3.7) against the linearised model (3.8)-(3.9), open loop,
from a given initial deviation (default: the thesis's (240, -240) mm).

``python -m dpc.casestudy.model_comparison --out docs/figures/nonlinear_vs_linear.png``
prints the largest position difference and draws both trajectories.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass

import numpy as np

import netsim as ns

from ..mpc.discretization import exact_zoh
from .carts import SpringCarts, SpringGraph, linearize
from .params import THESIS_X0_DEVIATION, CaseStudy

POSITIONS = [0, 2, 4, 6]


@dataclass
class Comparison:
    """Deviation trajectories (steps, 8) of both models at ``times_s``."""

    times_s: np.ndarray
    nonlinear: np.ndarray
    linear: np.ndarray

    @property
    def max_position_difference_mm(self) -> float:
        return float(np.max(np.abs(self.nonlinear[:, POSITIONS] - self.linear[:, POSITIONS])))


def compare(
    x0_deviation: np.ndarray = THESIS_X0_DEVIATION,
    duration_s: float = 20.0,
    dt_s: float = 0.2,
    case: CaseStudy | None = None,
) -> Comparison:
    """Simulate both models, unforced, sampled every ``dt_s``."""
    case = case or CaseStudy()
    graph = SpringGraph.chain(case)
    sim = ns.Simulation()
    plant = SpringCarts(sim, graph, x0_deviation)
    A, B = linearize(graph, graph.chain_equilibrium())
    Phi, _ = exact_zoh(A, B, dt_s)
    steps = int(round(duration_s / dt_s)) + 1
    nl, lin = np.zeros((steps, A.shape[0])), np.zeros((steps, A.shape[0]))
    x = np.asarray(x0_deviation, float)
    for k in range(steps):
        sim.run(k * dt_s + 1e-12)
        nl[k] = plant.deviation
        lin[k] = x
        x = Phi @ x
    return Comparison(np.arange(steps) * dt_s, nl, lin)


def plot(result: Comparison, path: str) -> None:
    """Both models' cart positions over time, and the 2-D paths."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    labels = ["x1", "y1", "x2", "y2"]
    for idx, lab in zip(POSITIONS, labels):
        (line,) = axes[0].plot(result.times_s, result.nonlinear[:, idx], label=f"{lab} nonlinear")
        axes[0].plot(
            result.times_s,
            result.linear[:, idx],
            "--",
            color=line.get_color(),
            label=f"{lab} linear",
        )
    axes[0].set_xlabel("time [s]")
    axes[0].set_ylabel("deviation [mm]")
    axes[0].legend(ncol=2, fontsize=8)
    axes[0].grid(alpha=0.3)
    for cart, (ix, iy) in enumerate(((0, 2), (4, 6))):
        axes[1].plot(
            result.nonlinear[:, ix], result.nonlinear[:, iy], label=f"cart {cart + 1} nonlinear"
        )
        axes[1].plot(
            result.linear[:, ix], result.linear[:, iy], "--", label=f"cart {cart + 1} linear"
        )
    axes[1].set_xlabel("δx [mm]")
    axes[1].set_ylabel("δy [mm]")
    axes[1].set_aspect("equal", adjustable="datalim")
    axes[1].legend(fontsize=8)
    axes[1].grid(alpha=0.3)
    fig.suptitle(
        f"Open loop from the thesis's initial deviation: max position difference "
        f"{result.max_position_difference_mm:.1f} mm"
    )
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", help="PNG file for the figure")
    parser.add_argument("--duration", type=float, default=20.0)
    args = parser.parse_args(argv)
    for scale, label in ((1 / 240, "1 mm"), (1.0, "(240, -240) mm")):
        res = compare(THESIS_X0_DEVIATION * scale, args.duration)
        print(
            f"initial deviation {label:15s}: max |nonlinear - linear| position "
            f"= {res.max_position_difference_mm:.4g} mm over {args.duration:g} s"
        )
    if args.out:
        plot(compare(THESIS_X0_DEVIATION, args.duration), args.out)
        print(f"figure: {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
