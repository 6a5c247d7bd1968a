"""The interferer's bandwidth share swept over TrueTime's networked example
(:mod:`.networked`): delays, collisions and control cost by share, averaged
over seeds; the table and figure of docs/networks.md.

``python -m netsim.examples.networked_sweep [--out FIGURE.png]`` prints the
table (markdown) and draws the figure.
"""
from __future__ import annotations

import argparse
from dataclasses import dataclass
from typing import Sequence

import numpy as np

from ..core.threads import blas_threads
from .networked import PERIOD_S, NetworkedResult, run

#: The shares of the sweep: 0, 0.1, ..., 0.9.
SHARES = tuple(round(0.1 * k, 1) for k in range(10))


@dataclass(frozen=True)
class ShareRow:
    """One share's runs (one per seed) and their seed means."""

    share: float
    runs: tuple[NetworkedResult, ...]

    def mean(self, attribute: str) -> float:
        return float(np.mean([getattr(r, attribute) for r in self.runs]))

    @property
    def mean_age_s(self) -> float:
        """Mean over seeds of each run's mean sample age (delay, or age at the end)."""
        return float(np.mean([r.sample_age_s.mean() for r in self.runs]))

    @property
    def applied_in_period(self) -> float:
        """Share of all samples applied within one period of being taken."""
        ages = np.concatenate([r.sample_age_s for r in self.runs])
        return float(np.mean(ages <= PERIOD_S + 1e-9))

    def loop_delay_s(self, attribute: str) -> tuple[float, float]:
        """Mean and max over all runs of a loop delay array (nan if empty)."""
        d = np.concatenate([getattr(r, attribute) for r in self.runs])
        return (float(d.mean()), float(d.max())) if len(d) else (np.nan, np.nan)

    @property
    def lost(self) -> int:
        """Runs that lost control."""
        return sum(r.lost_at_s is not None for r in self.runs)


def sweep(shares: Sequence[float] = SHARES, seeds: Sequence[int] = (0, 1, 2),
          duration_s: float = 5.0, mode: str = "csma-cd") -> list[ShareRow]:
    """Run the example at every share with every seed (BLAS on one thread:
    the servo's matrix exponentials are tiny)."""
    with blas_threads(1):
        return [ShareRow(share, tuple(run(mode, duration_s, seed, share=share)
                                      for seed in seeds)) for share in shares]


def table(rows: Sequence[ShareRow]) -> str:
    """The markdown table of docs/networks.md."""
    lines = ["| share | interferer's use | controller -> actuator frame, mean / max (ms) | "
             "sample -> actuation, applied: mean / max (ms) | mean delay incl. unapplied "
             "(ms) | applied within 10 ms | collisions a run | cost (rad^2 s) | lost |",
             "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
    for row in rows:
        c_mean, c_max = row.loop_delay_s("controller_to_actuator_s")
        s_mean, s_max = row.loop_delay_s("sample_to_actuation_s")
        lines.append(f"| {row.share:.1f} | {row.mean('interferer_share'):.3f} | "
                     f"{1e3 * c_mean:.2f} / {1e3 * c_max:.1f} | {1e3 * s_mean:.2f} / "
                     f"{1e3 * s_max:.1f} | {1e3 * row.mean_age_s:.1f} | "
                     f"{100 * row.applied_in_period:.1f} % | {row.mean('collisions'):.0f} | "
                     f"{row.mean('cost'):.3f} | {row.lost} of {len(row.runs)} |")
    return "\n".join(lines)


def plot(rows: Sequence[ShareRow], path: str) -> None:
    """Mean delay and cost against the share, on log scales."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    shares = [r.share for r in rows]
    fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(9, 3.4))
    ax1.semilogy(shares, [1e3 * r.mean_age_s for r in rows], "o-")
    ax1.set(xlabel="interferer's bandwidth share", ylabel="mean sample delay (ms)",
            title="delay (unapplied samples: age at the end)")
    ax2.plot(shares, [r.mean("cost") for r in rows], "o-")
    ax2.set(xlabel="interferer's bandwidth share", ylabel="cost (rad^2 s)",
            title="control cost: integral of min(|r - y|, 2 rad)^2")
    for ax in (ax1, ax2):
        ax.grid(True, which="both", alpha=0.3)
    fig.suptitle(f"TrueTime's networked example on CSMA/CD, 80 kbit/s, "
                 f"{len(rows[0].runs)} seeds x {rows[0].runs[0].duration_s:g} s")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", help="where to draw the figure (PNG)")
    parser.add_argument("--duration", type=float, default=5.0, help="simulated seconds a run")
    parser.add_argument("--seeds", type=int, default=3, help="seeds 0 .. N-1")
    parser.add_argument("--mode", default="csma-cd", help="the medium: csma-cd or can")
    args = parser.parse_args(argv)
    rows = sweep(SHARES, tuple(range(args.seeds)), args.duration, args.mode)
    print(table(rows))
    if args.out:
        plot(rows, args.out)


if __name__ == "__main__":
    main()
