"""The quantities a control researcher looks at in Rerun (the
``rerun_panels.json`` attachment: a :class:`netsim.views.panels.Layout`),
one tab per question, a row of panels per agent, one panel per axis:
position against the goal and its settling band, velocity and force against
their limits, the true-state error against the tube's half-widths, and the
QP's fallbacks, iterations and solve time. netsim adds its network tab.

Titles are short enough to be read whole in a panel of a 1280-pixel-wide
viewer, and they name the curves' colours: the legends are hidden so that
none covers a curve. Limits are red, goals grey, bands light grey.
"""
from __future__ import annotations

from typing import Sequence

import numpy as np

from netsim.views.panels import Layout, Level, Panel, Series, Tab

from ..mpc.design import Design
from ..mpc.paths import Waypoints

#: State columns of one robot (``/robot<i>/state`` x = [p_x, v_x, p_y, v_y]).
POSITION = {"x": 0, "y": 2}
VELOCITY = {"x": 1, "y": 3}
#: Input columns (u = [u_x, u_y]).
FORCE = {"x": 0, "y": 1}


def _pm(label: str, value: float, color: str = "limit") -> tuple[Level, Level]:
    return (Level(f"+{label}", (0.0,), (value,), color),
            Level(f"-{label}", (0.0,), (-value,), color))


def _goal(goals: Waypoints | None, agent: int, axis: int) -> tuple[tuple[float, ...],
                                                                     tuple[float, ...]]:
    if goals is None:
        return (0.0,), (0.0,)
    return (tuple(float(t) for t in goals.times_s),
            tuple(float(p[agent][axis]) for p in goals.positions))


def layout(design: Design, robots: Sequence[str], goals: Waypoints | None,
           band_mm: float) -> Layout:
    """The tabs of ``design``'s agents (``robots[i]`` is agent i's body,
    ``ctrl<i+1>`` its controller)."""
    st = design.settings
    v_max, u_max = float(st.x_max[1]), float(st.u_max[0])
    position, velocity, force, tube, qp = [], [], [], [], []
    for i, robot in enumerate(robots):
        ctrl = f"/ctrl{i + 1}"
        state = f"/{robot}/state/x"
        for k, (axis, col) in enumerate(POSITION.items()):
            times, goal = _goal(goals, i, k)
            position.append(Panel(
                f"{robot}_{axis}", f"{robot} p_{axis}, goal ±{band_mm:.0f} band (mm)", "mm",
                (Series(f"{robot} p_{axis}", state, col),),
                (Level("goal", times, goal, "goal"),
                 Level("goal + band", times, tuple(g + band_mm for g in goal), "band"),
                 Level("goal - band", times, tuple(g - band_mm for g in goal), "band"))))
        for axis, col in VELOCITY.items():
            velocity.append(Panel(
                f"{robot}_{axis}", f"{robot} v_{axis}, limit ±{v_max:g} (mm/s)", "mm/s",
                (Series(f"{robot} v_{axis}", state, col),), _pm("limit", v_max)))
        for axis, col in FORCE.items():
            force.append(Panel(
                f"{robot}_{axis}", f"{robot} u_{axis}: û blue, u orange, ±{u_max:g} (mN)", "mN",
                (Series(f"{ctrl[1:]} planned û_{axis}", f"{ctrl}/plan/u_hat", col),
                 Series(f"{robot} u_{axis}", f"/{robot}/actuator/actuate/u", col,
                        color="second")), _pm("limit", u_max)))
        z = design.agents[i].Z
        if z is not None:
            half = np.max(np.abs(z.axis_extents()), axis=0)
            for axis, col in POSITION.items():
                tube.append(Panel(
                    f"{robot}_{axis}", f"{robot} e_{axis} = x - x̂, tube ±{half[col]:.0f} (mm)",
                    "mm",
                    # x - x̂ at each plan's instant: the nominal x̂ minus the
                    # true state interpolated there, negated
                    (Series(f"{robot} e_{axis}", f"{ctrl}/plan/x_hat", col, scale=-1.0,
                            minus=state, minus_index=col),),
                    _pm("half-width", float(half[col]))))
        qp += [Panel(f"{ctrl[1:]}_fallback", f"{ctrl[1:]} QP infeasible, candidate used (0/1)",
                     "0/1", (Series("fallback", f"{ctrl}/qp/fallback", color="limit"),)),
               Panel(f"{ctrl[1:]}_iterations", f"{ctrl[1:]} QP iterations (count)", "count",
                     (Series("iterations", f"{ctrl}/qp/iterations"),)),
               Panel(f"{ctrl[1:]}_solve", f"{ctrl[1:]} QP solve time, wall (ms)", "ms",
                     (Series("solve time", f"{ctrl}/qp/solve_time_s", scale=1e3,
                             color="fourth"),))]
    tabs = [Tab("position", "position (mm)", tuple(position), 2),
            Tab("velocity", "velocity (mm/s)", tuple(velocity), 2),
            Tab("force", "force (mN)", tuple(force), 2)]
    if tube:
        tabs.append(Tab("tube", "tube (mm)", tuple(tube), 2))
    tabs.append(Tab("qp", "QP", tuple(qp), 3))
    return Layout(tuple(tabs))
