"""Figures in the style of the thesis's 6.2-6.14: 2-D tracking, X/Y
tracking, control inputs; for more than two agents, one panel per agent
as well (``agents.png``)."""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..mpc.design import Design


def thesis_figures(folder: str | Path, t: np.ndarray, x: np.ndarray, u: np.ndarray,
                   design: Design, equilibrium: np.ndarray | None = None,
                   body: str = "cart", goal: np.ndarray | None = None) -> list[Path]:
    """Write ``tracking_2d.png``, ``tracking_xy.png`` and ``inputs.png``
    (``body`` names the agents in legends: "cart" for chapter 6, "robot" for 7),
    and for more than two agents ``agents.png`` (:func:`agent_panels`).
    The springs are drawn between the design's neighbours.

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
    if M > len(colours):
        cmap = plt.get_cmap("viridis")
        colours = [cmap(i / max(M - 1, 1)) for i in range(M)]
    legend = {} if M <= 4 else {"fontsize": 6, "ncol": max(1, M // 8)}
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
    springs = [(i, j) for i, nbs in enumerate(design.neighbours) for j in nbs if i < j]
    for k, (i, j) in enumerate(springs):
        ax.plot(absx[-1, [4 * i, 4 * j]], absx[-1, [4 * i + 2, 4 * j + 2]], "k-", lw=0.8,
                label="spring (final)" if k == 0 else None)
    ax.set_xlabel("X [mm]")
    ax.set_ylabel("Y [mm]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend(**legend)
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
        axes[k].legend(**legend)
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
        a.legend(ncol=4 if M <= 4 else max(4, M // 4), fontsize=8 if M <= 4 else 5)
    axes[1].set_xlabel("time [s]")
    fig.suptitle("Control inputs and velocities (dotted: limits)")
    paths.append(folder / "inputs.png")
    fig.savefig(paths[-1], dpi=110)
    plt.close(fig)
    if M > 2:
        paths.append(agent_panels(folder / "agents.png", t, x, u, design, body))
    return paths


def agent_panels(path: Path, t: np.ndarray, x: np.ndarray, u: np.ndarray, design: Design,
                 body: str = "cart") -> Path:
    """One panel per agent (a grid of about sqrt(M) columns): its δX and δY
    (mm, left axis) and its force's largest component |F| (mN, right axis,
    grey) against the force limit (dotted)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    M = len(design.agents)
    cols = int(np.ceil(np.sqrt(M)))
    rows = int(np.ceil(M / cols))
    umax = design.settings.u_max[0]
    fig, axes = plt.subplots(rows, cols, figsize=(2.6 * cols, 1.9 * rows), sharex=True,
                             sharey=True, squeeze=False)
    for i in range(rows * cols):
        ax = axes[i // cols][i % cols]
        if i >= M:
            ax.axis("off")
            continue
        ax.plot(t, x[:, 4 * i], color="tab:blue", lw=1.0, label="δX")
        ax.plot(t, x[:, 4 * i + 2], color="tab:red", lw=1.0, label="δY")
        ax.axhline(0, color="k", lw=0.5)
        ax.grid(alpha=0.3)
        ax.set_title(f"{body} {i + 1}", fontsize=8)
        ax.tick_params(labelsize=7)
        f = ax.twinx()
        f.plot(t, np.max(np.abs(u[:, 2 * i:2 * i + 2]), axis=1), color="0.5", lw=0.7)
        f.axhline(umax, color="0.5", lw=0.6, ls=":")
        f.set_ylim(0, 1.1 * umax)
        f.tick_params(labelsize=6, colors="0.4")
        if i == 0:
            ax.legend(fontsize=6, loc="upper right")
    for ax in axes[-1]:
        ax.set_xlabel("time [s]", fontsize=7)
    fig.suptitle(f"per {body}: δX blue, δY red [mm]; grey |F| max component [mN], "
                 f"dotted ±{umax:g} limit", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
