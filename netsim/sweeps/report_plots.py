"""A report's plots, one set per metric, as PNG files: box plots by point and
variant; the mean with its confidence band against a numeric parameter that
tells the points apart; for a single point, CDFs of the metric and of the
paired differences. matplotlib is imported only here, when plots are asked for."""
from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

import numpy as np

from .report_data import SweepData, metric_values, point_keys
from .report_tables import fmt

def _legend(ax: Any) -> None:
    if ax.get_legend_handles_labels()[0]:
        ax.legend()


def _slug(expr: str) -> str:
    return re.sub(r"[^\w]+", "_", expr).strip("_")


def _label(data: SweepData, key: tuple) -> str:
    return ", ".join(f"{p.split('.')[-1]}={fmt(v)}" for p, v in zip(data.params, key)) or "all"


def _axis(data: SweepData, points: list[tuple]) -> int | None:
    """The index of a numeric parameter that tells the points apart (the one
    parameter, or the first of a group varied together), if there is one."""
    if len(points) < 2:
        return None
    for i in range(len(data.params)):
        xs = [k[i] for k in points]
        if all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in xs) \
                and len(set(xs)) == len(points):
            return i
    return None


def plot(data: SweepData, a: dict[str, Any], folder: Path) -> list[Path]:
    """The plots of one :func:`~netsim.sweeps.analysis.analyse` result, written
    into ``folder``; returns their paths."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder.mkdir(parents=True, exist_ok=True)
    values = metric_values(data, a["metric"])
    points = point_keys(data)
    groups: dict[tuple, list[float]] = {}
    for r, v in zip(data.rows, values):
        if v is not None and math.isfinite(v):
            key = tuple(r.get(f"param.{p}") for p in data.params)
            groups.setdefault((key, r["variant"]), []).append(v)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    nv = max(1, len(data.variants))
    written = []
    fig, ax = plt.subplots(figsize=(max(6.0, 1.0 + 0.6 * len(points) * nv), 4.5))
    width = 0.8 / nv
    for j, variant in enumerate(data.variants):
        pos, series = [], []
        for i, key in enumerate(points):
            if (key, variant) in groups:
                pos.append(i + (j - (nv - 1) / 2) * width)
                series.append(groups[(key, variant)])
        if series:
            bp = ax.boxplot(series, positions=pos, widths=width * 0.9, patch_artist=True,
                            manage_ticks=False)
            for box in bp["boxes"]:
                box.set_facecolor(colours[j % len(colours)])
                box.set_alpha(0.6)
            ax.plot([], [], "s", color=colours[j % len(colours)], label=variant)
    ax.set_xticks(range(len(points)))
    ax.set_xticklabels([_label(data, k) for k in points], rotation=30 if len(points) > 4 else 0,
                       ha="right" if len(points) > 4 else "center")
    ax.set_ylabel(a["metric"])
    ax.set_title(f"{data.name}\n{a['metric']}", fontsize=9)
    _legend(ax)
    fig.tight_layout()
    written.append(folder / f"box_{_slug(a['metric'])}.png")
    fig.savefig(written[-1], dpi=110)
    plt.close(fig)
    axis = _axis(data, points)
    if axis is not None:
        fig, ax = plt.subplots(figsize=(6.5, 4.5))
        for j, variant in enumerate(data.variants):
            cs = [c for c in a["cells"] if c["variant"] == variant]
            x = [c["point"][axis] for c in cs]
            colour = colours[j % len(colours)]
            ax.plot(x, [c["mean"] for c in cs], "o-", color=colour, label=variant)
            ax.fill_between(x, [c["ci_low"] for c in cs], [c["ci_high"] for c in cs],
                            color=colour, alpha=0.25)
            for c, xi in zip(cs, x):      # left out of the mean: say how many
                if c["nonfinite"] or c["failed"]:
                    finite = math.isfinite(c["mean"])
                    ax.annotate(f"{c['nonfinite'] + c['failed']}/{c['runs']} "
                                f"{'non-finite or failed' if not finite else 'out'}",
                                (xi, c["mean"] if finite else 0.03 + 0.05 * j),
                                xycoords="data" if finite else ("data", "axes fraction"),
                                textcoords="offset points", xytext=(2, 4), fontsize=7,
                                color=colour, rotation=0 if finite else 60)
        means = np.array([c["mean"] for c in a["cells"] if math.isfinite(c["mean"])])
        if means.size and means.max() > 0 and \
                means.max() > 1e3 * max(np.median(np.abs(means)), 1e-12):
            ax.set_yscale("symlog", linthresh=max(float(np.median(np.abs(means))), 1e-12))
        ax.set_xlabel(data.params[axis])
        ax.set_ylabel(f"{a['metric']} (mean, {100 * a['level']:g} % CI)")
        ax.set_title(data.name, fontsize=9)
        _legend(ax)
        fig.tight_layout()
        written.append(folder / f"trend_{_slug(a['metric'])}.png")
        fig.savefig(written[-1], dpi=110)
        plt.close(fig)
    if len(points) == 1:
        fig, axes = plt.subplots(1, 2 if a["paired"] else 1, figsize=(10 if a["paired"] else 5, 4),
                                 squeeze=False)
        ax = axes[0][0]
        for j, variant in enumerate(data.variants):
            v = np.sort(groups.get((points[0], variant), []))
            if v.size:
                ax.step(v, np.arange(1, v.size + 1) / v.size, where="post",
                        color=colours[j % len(colours)], label=variant)
        ax.set_xlabel(a["metric"])
        ax.set_ylabel("fraction of runs <= x")
        _legend(ax)
        if a["paired"]:
            ax = axes[0][1]
            for j, p in enumerate(a["paired"]):
                d = np.sort(p["diffs"])
                ax.step(d, np.arange(1, d.size + 1) / d.size, where="post",
                        color=colours[(j + 1) % len(colours)],
                        label=f"{p['variant']} - {p['reference']}")
            ax.axvline(0, color="k", lw=0.8)
            ax.set_xlabel(f"paired difference of {a['metric']}")
            ax.set_ylabel("fraction of pairs <= x")
            _legend(ax)
        fig.tight_layout()
        written.append(folder / f"cdf_{_slug(a['metric'])}.png")
        fig.savefig(written[-1], dpi=110)
        plt.close(fig)
    return written
