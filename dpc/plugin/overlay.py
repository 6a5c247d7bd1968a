"""Two runs on one figure, as the thesis sets Fig. 6.9 (DPC, 6.3) beside
Fig. 6.12 (robust DPC, 6.4): every robot's position deviations against time,
one line style per run, with the settling band.

    python -m dpc.plugin.overlay runs/6_3/run.mcap runs/6_4/run.mcap \\
        --labels "6.3 DPC" "6.4 tube DPC" --out overlay_6_3_6_4.png
"""
from __future__ import annotations

import argparse
import re
import sys
from pathlib import Path

import numpy as np

from netsim.logs import read_log

_ROBOT = re.compile(r"^/robot(\d+)/state$")


def robot_states(log: str | Path) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """Per robot (1, 2, ...): times (s) and true states [x, vx, y, vy] from the
    ``/robot<i>/state`` topics of a netsim log."""
    out: dict[int, tuple[list[float], list[list[float]]]] = {}
    for topic, t_ns, payload in read_log(log):
        m = _ROBOT.match(topic)
        if m:
            t, x = out.setdefault(int(m.group(1)), ([], []))
            t.append(t_ns * 1e-9)
            x.append(payload["x"])
    return {k: (np.asarray(t), np.asarray(x)) for k, (t, x) in sorted(out.items())}


def overlay(logs: list[Path], labels: list[str], out: Path, band_mm: float = 25.0) -> int:
    """Write the figure; returns the number of state samples plotted."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    runs = [robot_states(p) for p in logs]
    robots = sorted({r for run in runs for r in run})
    fig, axes = plt.subplots(2, len(robots), figsize=(5 * len(robots), 6), sharex=True,
                             squeeze=False)
    styles = ["-", "--", ":", "-."]
    plotted = 0
    for col, robot in enumerate(robots):
        for row, (k, name) in enumerate(((0, "x"), (2, "y"))):
            ax = axes[row][col]
            for run, label, style in zip(runs, labels, styles):
                if robot in run:
                    t, x = run[robot]
                    ax.plot(t, x[:, k], style, label=label)
                    plotted += len(t)
            ax.axhspan(-band_mm, band_mm, color="0.9", zorder=0)
            ax.set_ylabel(f"robot {robot}: {name} deviation [mm]")
            ax.grid(True, alpha=0.3)
            if row == 1:
                ax.set_xlabel("t [s]")
    axes[0][0].legend(loc="upper right")
    fig.suptitle("position deviations; grey: the settling band")
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return plotted


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m dpc.plugin.overlay",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("logs", nargs="+", type=Path, help="run.mcap files")
    parser.add_argument("--labels", nargs="+", default=None)
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--band-mm", type=float, default=25.0)
    args = parser.parse_args(argv)
    labels = args.labels or [p.parent.name for p in args.logs]
    n = overlay(args.logs, labels, args.out, args.band_mm)
    print(f"{args.out}: {n} state samples of {len(args.logs)} runs")
    return 0


if __name__ == "__main__":
    sys.exit(main())
