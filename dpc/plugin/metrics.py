"""The metrics of a carts or replica run (``metrics.json`` and the sweep
summary's columns): settling, overshoot and IAE per agent and axis, the
largest constraint violations, QP, tube and packet statistics, and the
waypoints of path tracking."""
from __future__ import annotations

from typing import Any, Sequence

import numpy as np

from netsim import Simulation
from netsim.experiments import metrics as m

from ..mpc.agent import DPCAgent
from ..mpc.centralized import CentralizedMPC
from ..mpc.design import Design
from ..mpc.paths import Waypoints

#: (t, x, u) of the whole plant: times (T,), states (T, 4M), inputs (T, 2M).
Series = tuple[np.ndarray, np.ndarray, np.ndarray]


def run_metrics(sim: Simulation, series: Series,
                agents: Sequence[DPCAgent] | Sequence[CentralizedMPC], design: Design,
                settling_band_mm: float | None = None) -> dict[str, Any]:
    """Settling time, overshoot and IAE per agent and axis, the largest
    constraint violations, QP and packet statistics."""
    t, x, u = series
    st = design.settings
    ref = float(np.max(np.abs(x[0]))) or 1.0
    band = 0.02 if settling_band_mm is None else settling_band_mm / ref
    out: dict[str, Any] = {"agents": {}}
    for i in range(len(design.agents)):
        axes = {}
        for name, col in (("x", 4 * i), ("y", 4 * i + 2)):
            y = x[:, col]
            axes[name] = {
                "initial_mm": float(y[0]),
                "settling_time_s": m.settling_time(t, y, band=band, reference=ref),
                "overshoot_mm": float(m.overshoot(y) * abs(y[0])) if y[0] != 0 else 0.0,
                "max_excursion_mm": float(np.max(np.abs(y))),
                "iae_mm_s": m.iae(t, y),
            }
        out["agents"][f"agent{i + 1}"] = {"axes": axes}
        agent = agents[i] if i < len(agents) else None
        if isinstance(agent, DPCAgent):   # an agent of the team: its own QP statistics
            stats = agent.stats
            out["agents"][f"agent{i + 1}"].update({
                "qp_infeasible": stats.qp_failures, "fallbacks": stats.fallbacks,
                "missing_references": agent.neighbours.missing,
                "qp_time": m.timing_stats(stats.solve_times_s)})
    # every controller's QPs together (the centralised baseline has one controller)
    all_stats = [a.stats for a in agents]
    out["qp"] = {"solves": sum(len(s.solve_times_s) for s in all_stats),
                 "infeasible": sum(s.qp_failures for s in all_stats),
                 "fallbacks": sum(s.fallbacks for s in all_stats),
                 "time": m.timing_stats([t for s in all_stats for t in s.solve_times_s])}
    for name, exits in tube_exits(sim, series, design, agents).items():
        out["agents"][name]["tube"] = exits
    pos = x[:, [c for i in range(len(design.agents)) for c in (4 * i, 4 * i + 2)]]
    vel = x[:, [c for i in range(len(design.agents)) for c in (4 * i + 1, 4 * i + 3)]]
    out["max_violation"] = {"position_mm": m.max_violation(pos, st.x_max[0]),
                            "velocity_mm_s": m.max_violation(vel, st.x_max[1]),
                            "force_mN": m.max_violation(u, st.u_max[0])}
    out["settling_time_s"] = max(a["axes"][k]["settling_time_s"] for a in out["agents"].values()
                                 for k in ("x", "y"))
    nets = sorted({r.source[4:] for r in sim.trace.of_kind("sent")})
    out["packets"] = {name: m.packet_stats(sim.trace, name) for name in nets}
    return out


def tube_exits(sim: Simulation, series: Series, design: Design,
               agents: Sequence[DPCAgent] | Sequence[CentralizedMPC]
               ) -> dict[str, dict[str, Any]]:
    """How often the true state left the design's tube around the nominal state.

    For every plan of agent i (its x̂ for the state at ``state_time_s``), the
    true state there minus x̂ is tested against the tube's facets: Z (4.4) for
    chapter 4's DPC; Z ⊕ D for robust DPC, whose tube around x̂ holds the
    predicted state and D the prediction error (chapter 5). ``exits`` counts
    the plans outside, ``worst_mm`` is the largest distance outside a facet.
    """
    t, x, _ = series
    at = {round(float(ti) * 1e9): k for k, ti in enumerate(t)}
    out = {}
    for i, a in enumerate(design.agents):
        if a.Z is None or i >= len(agents) or not isinstance(agents[i], DPCAgent):
            continue   # the centralised baseline has no tubes
        A, b = a.Z.A, a.Z.b
        if design.settings.robust and a.noise_tube is not None:
            b = b + np.asarray(a.noise_tube.support(A))
        norms = np.linalg.norm(A, axis=1)
        source = agents[i].source
        exits = checked = 0
        worst = 0.0
        for r in sim.trace.of_kind("plan"):
            if r.source != source:
                continue
            k = at.get(round(r.data["state_time_s"] * 1e9))
            if k is None:
                continue
            gap = (A @ (x[k, 4 * i:4 * i + 4] - np.asarray(r.data["x_hat"])) - b) / norms
            checked += 1
            if gap.max() > 1e-6:   # the QP's tolerance: 6.1's solutions touch facets
                exits += 1
                worst = max(worst, float(gap.max()))
        out[f"agent{i + 1}"] = {"checked": checked, "exits": exits, "worst_mm": worst}
    return out


def waypoint_metrics(series: Series, goals: Waypoints, n_agents: int) -> list[dict[str, Any]]:
    """For each waypoint: the largest distance of any agent from its goal at the
    end of the waypoint's interval (just before the next one starts)."""
    t, x, _ = series
    out = []
    ends = list(goals.times_s[1:]) + [float(t[-1]) + 1e-9]
    for k, (t0, t_end) in enumerate(zip(goals.times_s, ends)):
        idx = int(np.searchsorted(t, t_end, side="left")) - 1
        dist = max(float(np.hypot(x[idx, 4 * i] - goals.positions[k][i][0],
                                  x[idx, 4 * i + 2] - goals.positions[k][i][1]))
                   for i in range(n_agents))
        out.append({"time_s": t0, "checked_at_s": float(t[idx]), "max_distance_mm": dist})
    return out
