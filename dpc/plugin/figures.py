"""Figures in the style of the thesis's 6.2-6.14: 2-D tracking, X/Y
tracking, control inputs."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..mpc.design import Design


def thesis_figures(folder: str | Path, t: np.ndarray, x: np.ndarray, u: np.ndarray,
                   design: Design, equilibrium: np.ndarray | None = None,
                   body: str = "cart", goal: np.ndarray | None = None) -> list[Path]:
    """Write ``tracking_2d.png``, ``tracking_xy.png`` and ``inputs.png``
    (``body`` names the agents in legends: "cart" for chapter 6, "robot" for 7).

    ``goal`` (T, M, 2), the goal positions (deviations) at the times ``t`` of
    path tracking (6.5, as Fig. 6.14), is drawn dashed beside each agent's
    path and coordinates."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder = Path(folder)
    M = len(design.agents)
    eq = np.zeros(4 * M) if equilibrium is None else np.asarray(equilibrium)
    absx = x + eq
    colours = ["tab:blue", "tab:red", "tab:green", "tab:purple"]
    paths = []
    fig, ax = plt.subplots(figsize=(6, 5.5))
    for i in range(M):
        c = colours[i % len(colours)]
        ax.plot(absx[:, 4 * i], absx[:, 4 * i + 2], color=c, label=f"{body} {i + 1}")
        ax.plot(absx[0, 4 * i], absx[0, 4 * i + 2], "o", color=c)
        ax.plot(eq[4 * i], eq[4 * i + 2], "x", color=c, markersize=10)
        if goal is not None:
            ax.plot(goal[:, i, 0] + eq[4 * i], goal[:, i, 1] + eq[4 * i + 2], "--", color=c,
                    lw=1.0, alpha=0.8, label=f"goal {i + 1}")
    ax.plot(absx[-1, [0, 4]], absx[-1, [2, 6]], "k-", lw=0.8, label="spring (final)")
    ax.set_xlabel("X [mm]")
    ax.set_ylabel("Y [mm]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend()
    ax.set_title("2D tracking (o start, x equilibrium)")
    paths.append(folder / "tracking_2d.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)
    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for k, label in enumerate(("X", "Y")):
        for i in range(M):
            axes[k].plot(t, x[:, 4 * i + 2 * k], color=colours[i % len(colours)],
                         label=f"{body} {i + 1}")
            if goal is not None:
                axes[k].plot(t, goal[:, i, k], "--", color=colours[i % len(colours)], lw=1.0,
                             label=f"goal {i + 1}")
        axes[k].axhline(0, color="k", lw=0.6)
        axes[k].set_ylabel(f"δ{label} [mm]")
        axes[k].grid(alpha=0.3)
        axes[k].legend()
    axes[1].set_xlabel("time [s]")
    fig.suptitle("X, Y coordinate tracking")
    paths.append(folder / "tracking_xy.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)
    fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    umax = design.settings.u_max[0]
    vmax = design.settings.x_max[1]
    for i in range(M):
        c = colours[i % len(colours)]
        axes[0].step(t, u[:, 2 * i], where="post", color=c, label=f"F{i + 1},x")
        axes[0].step(t, u[:, 2 * i + 1], where="post", color=c, ls="--", label=f"F{i + 1},y")
        axes[1].plot(t, x[:, 4 * i + 1], color=c, label=f"v{i + 1},x")
        axes[1].plot(t, x[:, 4 * i + 3], color=c, ls="--", label=f"v{i + 1},y")
    for a, lim, lab in ((axes[0], umax, "force [mN]"), (axes[1], vmax, "velocity [mm/s]")):
        a.axhline(lim, color="k", lw=0.6, ls=":")
        a.axhline(-lim, color="k", lw=0.6, ls=":")
        a.set_ylabel(lab)
        a.grid(alpha=0.3)
        a.legend(ncol=4, fontsize=8)
    axes[1].set_xlabel("time [s]")
    fig.suptitle("Control inputs and velocities (dotted: limits)")
    paths.append(folder / "inputs.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)
    return paths
