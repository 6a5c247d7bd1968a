"""The case study's experiment setups for ``netsim`` experiment files
(entry point group ``netsim.setups``): the ``setup`` section of a file names
one of these kinds and is validated by its pydantic model."""
from __future__ import annotations

import dataclasses
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from netsim.experiment import Setup, setup_registry

from . import design as dsg


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


_DEFAULTS = dsg.DesignSettings()


class DesignModel(Strict):
    """The design settings of :class:`dpc.design.DesignSettings`, each optional."""

    robust: bool = _DEFAULTS.robust
    alpha: float = Field(_DEFAULTS.alpha, gt=0, lt=1)
    kaux: Literal["lmi", "lqr"] = _DEFAULTS.kaux
    kaux_decay: float = Field(_DEFAULTS.kaux_decay, gt=0, le=1)
    kaux_objective: Literal["min_trace", "feasibility"] = _DEFAULTS.kaux_objective
    lqr_q: tuple[float, float, float, float] = _DEFAULTS.lqr_q
    lqr_r: float = Field(_DEFAULTS.lqr_r, gt=0)
    x_max: tuple[float, float, float, float] = _DEFAULTS.x_max
    u_max: tuple[float, float] = _DEFAULTS.u_max
    q0: float = Field(_DEFAULTS.q0, gt=0)
    r0: float = Field(_DEFAULTS.r0, gt=0)
    kappa: float = Field(_DEFAULTS.kappa, ge=0)
    cal_e_shape: tuple[float, float, float, float] = _DEFAULTS.cal_e_shape
    l_margin: float = Field(_DEFAULTS.l_margin, ge=0, lt=1)
    w_bound: tuple[float, float] = _DEFAULTS.w_bound
    v_bound: tuple[float, float] = _DEFAULTS.v_bound
    template_depth_max: int = Field(_DEFAULTS.template_depth_max, ge=1)
    template_tolerance: float = Field(_DEFAULTS.template_tolerance, ge=0)
    horizon_max: int = Field(_DEFAULTS.horizon_max, ge=1)

    def settings(self) -> dsg.DesignSettings:
        return dataclasses.replace(_DEFAULTS, **self.model_dump())


class GoalsModel(Strict):
    """Waypoints in time for path tracking (6.5): P positions of every agent
    (deviations, mm) from each time on, optionally approached at a bounded speed."""

    times_s: list[float]
    positions: list[list[tuple[float, float]]]
    max_rate_mm_s: float | None = Field(None, gt=0)


class CartsParams(Strict):
    """Chapter 6's simulations: DPC agents on the linear carts."""

    controller: Literal["dpc", "robust_dpc"] = "dpc"
    plant: Literal["discrete", "continuous"] = "discrete"
    x0_deviation: list[float] = Field(default_factory=lambda: [0, 0, 0, 0, 240, 0, -240, 0])
    sensor_network: str | None = None
    measurement_noise: bool = False
    process_noise: bool = False
    control_offset_s: float = Field(0.03, ge=0)
    goals: GoalsModel | None = None
    settling_band_mm: float | None = Field(None, gt=0)
    """Settling means staying within this distance of the equilibrium (default:
    2 % of the largest initial deviation; with noise, a band above the noise)."""
    design: DesignModel = Field(default_factory=DesignModel)


@setup_registry.register("dpc_carts")
class CartsSetup(Setup):
    """DPC on the linear carts (thesis 6.1-6.3)."""

    Params = CartsParams

    def design(self, params: CartsParams) -> dsg.Design:
        return dsg.design(settings=params.design.settings())

    def build(self, sim: Any, params: BaseModel, networks: dict[str, Any]) -> Any:
        from .setups import carts_dpc

        p: CartsParams = params  # type: ignore[assignment]
        net = networks.get(p.sensor_network) if p.sensor_network else None
        d = self.design(p)
        goals = None
        if p.goals is not None:
            from .paths import Waypoints

            goals = Waypoints.of(p.goals.times_s, p.goals.positions, p.goals.max_rate_mm_s)
        loop = carts_dpc(sim, d, p.x0_deviation, plant=p.plant, sensor_network=net, goals=goals,
                         measurement_noise=p.measurement_noise, process_noise=p.process_noise,
                         robust=p.controller == "robust_dpc",
                         control_offset_s=p.control_offset_s)
        return CartsRun(sim, loop, d, p.settling_band_mm, goals)


class CartsRun:
    """A built carts experiment: metrics and figures from the trace."""

    def __init__(self, sim: Any, loop: Any, design: dsg.Design,
                 settling_band_mm: float | None = None, goals: Any = None) -> None:
        from netsim import record_states

        self.sim, self.loop, self.design = sim, loop, design
        self.settling_band_mm = settling_band_mm
        self.goals = goals
        record_states(loop.plant, design.case.tau_s)

    def attachments(self) -> dict[str, bytes]:
        """The design report, and the arena view for ``netsim replay``."""
        import json

        from .carts import SpringGraph

        graph = SpringGraph.chain(self.design.case)
        eq = graph.chain_equilibrium()
        arena = {"topic": f"/{self.loop.plant.name}/state", "field": "x", "half_size": 1000.0,
                 "bodies": [{"name": f"cart{i + 1}", "x": 4 * i, "y": 4 * i + 2,
                             "offset": eq[i].tolist()} for i in range(graph.n_carts)],
                 "links": [[s.i, s.j] for s in graph.springs]}
        return {"design_report.txt": dsg.report(self.design).encode(),
                "rerun_arena.json": json.dumps(arena).encode()}

    def series(self) -> tuple[Any, Any, Any]:
        import numpy as np

        recs = [r for r in self.sim.trace.of_kind("state") if r.source == self.loop.plant.name]
        t = np.array([r.time_s for r in recs])
        x = np.array([r.data["x"] for r in recs])
        u = np.array([r.data["u"] for r in recs])
        return t, x, u

    def metrics(self) -> dict[str, Any]:
        out = run_metrics(self.sim, self.series(), self.loop.agents, self.design,
                          self.settling_band_mm)
        if self.goals is not None:
            out["waypoints"] = waypoint_metrics(self.series(), self.goals, len(self.design.agents))
        return out

    def figures(self, folder: Any) -> list[Any]:
        from .figures import thesis_figures

        t, x, u = self.series()
        eq = self.loop.plant.equilibrium if hasattr(self.loop.plant, "equilibrium") else None
        return thesis_figures(folder, t, x, u, self.design, eq)


def run_metrics(sim: Any, series: tuple, agents: list, design: dsg.Design,
                settling_band_mm: float | None = None) -> dict[str, Any]:
    """Settling time, overshoot and IAE per agent and axis, the largest
    constraint violations, QP and packet statistics."""
    import numpy as np

    from netsim import metrics as m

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
        agent = agents[i] if i < len(agents) else None
        stats = getattr(agent, "stats", None)
        out["agents"][f"agent{i + 1}"] = {
            "axes": axes,
            "qp_infeasible": stats.qp_failures if stats else 0,
            "fallbacks": stats.fallbacks if stats else 0,
            "missing_references": agent.neighbours.missing if stats else 0,
            "qp_time": m.timing_stats(stats.solve_times_s if stats else []),
        }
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


def waypoint_metrics(series: tuple, goals: Any, n_agents: int) -> list[dict[str, Any]]:
    """For each waypoint: the largest distance of any agent from its goal at the
    end of the waypoint's interval (just before the next one starts)."""
    import numpy as np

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
