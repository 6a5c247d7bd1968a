"""The case study's experiment setups for ``netsim`` experiment files
(entry point group ``netsim.setups``): the ``setup`` section of a file names
one of these kinds and is validated by its pydantic model."""
from __future__ import annotations

import dataclasses
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field

from netsim.core.exectime import exec_time_from_spec
from netsim.experiments import ExecTimeSpec, Setup, SetupError, setup_registry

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


class SpringModel(Strict):
    """The virtual spring and damper (3.7); the thesis leaves the values out."""

    k_el: float = Field(0.1, gt=0)
    """Spring constant, mN/mm (= N/m)."""
    h: float = Field(0.1, ge=0)
    """Damping, mN per mm/s (= N s/m)."""
    l0_mm: float = Field(500.0, gt=0)
    """Rest length, mm."""


class NoiseModelParams(Strict):
    """Noise of 3.1.2 and 3.2: covariances and boxes (mm^2, mm)."""

    R: tuple[tuple[float, float], tuple[float, float]] = ((845.0, 360.0), (360.0, 566.0))
    v_low: tuple[float, float] = (-95.0, -75.0)
    v_high: tuple[float, float] = (90.0, 80.0)
    Q: tuple[tuple[float, float], tuple[float, float]] = ((0.4205, -0.0015), (-0.0015, 0.4207))
    w_low: tuple[float, float] = (-2.0, -2.0)
    w_high: tuple[float, float] = (2.0, 2.0)
    match_moments: bool = True
    """Scale the truncated draws so their covariance is exactly R and Q."""


class PlantModel(Strict):
    """The case study's parameters (``dpc.params.CaseStudy``): masses, the
    spring, the control period and the noise. Defaults: docs/case-study.md."""

    masses_kg: tuple[Annotated[float, Field(gt=0)], Annotated[float, Field(gt=0)]] = (0.2, 0.2)
    spring: SpringModel = Field(default_factory=SpringModel)
    tau_s: float = Field(0.2, gt=0)
    noise: NoiseModelParams = Field(default_factory=NoiseModelParams)

    def case_study(self) -> Any:
        from .params import CaseStudy, NoiseParams, SpringParams

        return CaseStudy(masses_kg=tuple(self.masses_kg),
                         spring=SpringParams(**self.spring.model_dump()),
                         noise=NoiseParams(**self.noise.model_dump()), tau_s=self.tau_s)


class GoalsModel(Strict):
    """Waypoints in time for path tracking (6.5): P positions of every agent
    (deviations, mm) from each time on, optionally approached at a bounded speed."""

    times_s: list[float]
    positions: list[list[tuple[float, float]]]
    max_rate_mm_s: float | None = Field(None, gt=0)


class CartsParams(Strict):
    """Chapter 6's simulations: DPC agents on the linear carts."""

    controller: Literal["dpc", "robust_dpc", "centralized_mpc"] = "dpc"
    """``centralized_mpc``: the baseline of dpc/centralized.py (one node, the
    whole state, DPC's costs, bounds and terminal sets, no tubes)."""
    horizon: int | None = Field(None, ge=1)
    """Centralised MPC's horizon; default Algorithm 4.1's for the same start."""
    plant: Literal["discrete", "continuous"] = "discrete"
    x0_deviation: list[float] = Field(default_factory=lambda: [0, 0, 0, 0, 240, 0, -240, 0])
    sensor_network: str | None = None
    measurement_noise: bool = False
    process_noise: bool = False
    control_offset_s: float = Field(0.03, ge=0)
    controller_exec_time: ExecTimeSpec = 0.0
    """CPU time of each controller job between reading the state and sending the
    input: seconds, or ``{model: measured, scale: 10}`` (the solver's own wall
    time, scaled to a slower CPU), ``{model: gaussian, mean_s, std_s}``, ..."""
    goals: GoalsModel | None = None
    settling_band_mm: float | None = Field(None, gt=0)
    """Settling means staying within this distance of the equilibrium (default:
    2 % of the largest initial deviation; with noise, a band above the noise)."""
    design: DesignModel = Field(default_factory=DesignModel)
    case: PlantModel = Field(default_factory=PlantModel)


@setup_registry.register("dpc_carts")
class CartsSetup(Setup):
    """DPC on the linear carts (thesis 6.1-6.3)."""

    Params = CartsParams

    def design(self, params: CartsParams) -> dsg.Design:
        return dsg.cached_design(params.design.settings(), params.case.case_study())

    def build(self, sim: Any, params: BaseModel, networks: dict[str, Any]) -> Any:
        from .setups import carts_dpc

        p: CartsParams = params  # type: ignore[assignment]
        net = networks.get(p.sensor_network) if p.sensor_network else None
        d = self.design(p)
        goals = None
        if p.goals is not None:
            from .paths import Waypoints

            goals = Waypoints.of(p.goals.times_s, p.goals.positions, p.goals.max_rate_mm_s)
        if p.controller == "centralized_mpc":
            if goals is not None:
                raise SetupError("setup.goals: the centralised baseline regulates to the "
                                 "equilibrium; path tracking needs dpc or robust_dpc")
            from .setups import carts_centralized

            loop = carts_centralized(sim, d, p.x0_deviation, plant=p.plant, sensor_network=net,
                                     measurement_noise=p.measurement_noise,
                                     process_noise=p.process_noise, horizon=p.horizon,
                                     exec_time=exec_time_from_spec(p.controller_exec_time))
            return CartsRun(sim, loop, d, p.settling_band_mm, None)
        loop = carts_dpc(sim, d, p.x0_deviation, plant=p.plant, sensor_network=net, goals=goals,
                         measurement_noise=p.measurement_noise, process_noise=p.process_noise,
                         robust=p.controller == "robust_dpc",
                         control_offset_s=p.control_offset_s,
                         exec_time=exec_time_from_spec(p.controller_exec_time))
        return CartsRun(sim, loop, d, p.settling_band_mm, goals)


class CartsRun:
    """A built carts experiment: metrics and figures from the trace.

    The true state is traced per robot (``/robot<i>/state``: x = [p_x, v_x,
    p_y, v_y] deviations in mm and mm/s, u = forces in mN), and the log's
    topics are named after what they carry: ``/robot<i>/meas`` (positions
    received, with sample, send and arrival times), ``/ctrl<i>/plan``,
    ``/ctrl<i>/qp``.
    """

    def __init__(self, sim: Any, loop: Any, design: dsg.Design,
                 settling_band_mm: float | None = None, goals: Any = None) -> None:
        from netsim import record_states

        self.sim, self.loop, self.design = sim, loop, design
        self.settling_band_mm = settling_band_mm
        self.goals = goals
        self.robots = [f"robot{i + 1}" for i in range(len(design.agents))]
        record_states(loop.plant, design.case.tau_s, parts={
            name: (range(4 * i, 4 * i + 4), range(2 * i, 2 * i + 2))
            for i, name in enumerate(self.robots)})

    def topic_aliases(self) -> dict[str, str]:
        """Log topics by meaning: sensors under the robot, controllers as ``ctrl<i>``."""
        out = {"central/controller": "ctrl", "central/sensor": "robots"}
        for i, robot in enumerate(self.robots):
            node = f"agent{i + 1}"
            out.update({f"{node}/controller": f"ctrl{i + 1}", f"{node}/sensor": robot,
                        f"{node}/telemetry": f"{robot}/telemetry",
                        f"{node}/actuator": f"{robot}/actuator"})
        return out

    def attachments(self) -> dict[str, bytes]:
        """The design report, and the arena view for ``netsim replay`` and ``--live``."""
        import json

        return {"design_report.txt": dsg.report(self.design).encode(),
                "rerun_arena.json": json.dumps(self.arena()).encode()}

    def arena(self) -> dict[str, Any]:
        """Bodies, the spring, each agent's tube Z around its nominal state, plans,
        goals and limits (see :class:`netsim.views.converter.RerunConverter`)."""
        from .carts import SpringGraph

        graph = SpringGraph.chain(self.design.case)
        eq = graph.chain_equilibrium()
        st = self.design.settings
        spec: dict[str, Any] = {
            "half_size": float(st.x_max[0]),
            "bodies": [{"name": robot, "topic": f"/{robot}/state", "field": "x", "x": 0,
                        "y": 2, "offset": eq[i].tolist()} for i, robot in enumerate(self.robots)],
            "links": [[s.i, s.j] for s in graph.springs], "tubes": [], "plans": [],
            "goals": [], "limits": {"position_mm": float(st.x_max[0]),
                                    "velocity_mm_s": float(st.x_max[1]),
                                    "force_mN": float(st.u_max[0])}}
        for i, a in enumerate(self.design.agents):
            ctrl = f"/ctrl{i + 1}/plan"
            if a.Z is not None:
                spec["tubes"].append({"name": f"tube{i + 1}", "topic": ctrl, "field": "x_hat",
                                      "x": 0, "y": 2, "offset": eq[i].tolist(),
                                      "polygon": a.Z.projection_polygon(0, 2).tolist()})
            spec["plans"].append({"name": f"plan{i + 1}", "topic": ctrl, "field": "x_plan",
                                  "offset": eq[i].tolist()})
            if self.goals is not None:
                spec["goals"].append({"name": f"goal{i + 1}",
                                      "times_s": list(self.goals.times_s),
                                      "positions": [(eq[i] + p[i]).tolist()
                                                    for p in self.goals.positions]})
        return spec

    def series(self) -> tuple[Any, Any, Any]:
        """(t, x, u) of the whole plant, stacked from the robots' records."""
        import numpy as np

        per = {name: [] for name in self.robots}
        for r in self.sim.trace.of_kind("state"):
            if r.source in per:
                per[r.source].append(r)
        first = per[self.robots[0]]
        t = np.array([r.time_s for r in first])
        x = np.hstack([np.array([r.data["x"] for r in per[n]]) for n in self.robots])
        u = np.hstack([np.array([r.data["u"] for r in per[n]]) for n in self.robots])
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
        return thesis_figures(folder, t, x, u, self.design, self.equilibrium(), self.body)

    body = "cart"

    def equilibrium(self) -> Any:
        """Absolute equilibrium [x, vx, y, vy] per agent (mm): figures draw
        deviations around it; None draws deviations from 0."""
        return None


class ReplicaParams(Strict):
    """Chapter 7's experiments on the E-PUCK replica (firmware loop, wheel
    saturation, UWB noise and delay, Bluetooth, telemetry)."""

    controller: Literal["dpc", "robust_dpc"] = "robust_dpc"
    p0_deviation: tuple[tuple[float, float], tuple[float, float]] = ((0.0, 0.0), (120.0, -120.0))
    """Initial P positions of the robots, deviations from the equilibria (mm)."""
    theta0: tuple[float, float] = (1.5707963267948966, 0.0)
    """Initial headings (rad); 7.1 faces the robots at pi/2 and 0, 7.2 both at 0."""
    uwb_network: str | None = None
    """The tags' network (a name in ``networks``); default the Gaussian 206.2 / 41.4 ms."""
    bluetooth: bool = True
    process_noise: bool = True
    control_offset_s: float = Field(0.03, ge=0)
    controller_exec_time: ExecTimeSpec = 0.0
    """As in ``dpc_carts``."""
    predictor: Literal["trapezoid", "euler"] = "trapezoid"
    record_period_s: float = Field(0.1, gt=0)
    settling_band_mm: float | None = Field(None, gt=0)
    design: DesignModel = Field(default_factory=lambda: DesignModel(
        robust=True, kaux_decay=0.95, cal_e_shape=(100, 40, 100, 40), v_bound=(0.5, 0.5)))
    """Default: the robust design of docs/robust-design.md."""
    case: PlantModel = Field(default_factory=PlantModel)


@setup_registry.register("dpc_replica")
class ReplicaSetup(CartsSetup):
    """Robust networked DPC (or chapter 4's DPC) on the E-PUCK replica (thesis 7.1, 7.2)."""

    Params = ReplicaParams

    def build(self, sim: Any, params: BaseModel, networks: dict[str, Any]) -> Any:
        from .setups import replica_dpc

        p: ReplicaParams = params  # type: ignore[assignment]
        d = self.design(p)
        d.require_feasible()
        loop = replica_dpc(sim, d, p.p0_deviation, p.theta0,
                           robust=p.controller == "robust_dpc", bluetooth=p.bluetooth,
                           process_noise=p.process_noise, control_offset_s=p.control_offset_s,
                           rule=p.predictor,
                           exec_time=exec_time_from_spec(p.controller_exec_time),
                           uwb=networks.get(p.uwb_network) if p.uwb_network else None)
        return ReplicaRun(sim, loop, d, p.settling_band_mm, record_period_s=p.record_period_s)


class ReplicaRun(CartsRun):
    """A built replica experiment. ``/robot<i>/state`` holds P's deviation and
    true velocity (x = [p_x, v_x, p_y, v_y], mm and mm/s, the velocity from the
    wheel speeds, so with saturation), the commanded velocity (v_cmd), the
    force (u, mN) and the heading (theta_rad)."""

    def __init__(self, sim: Any, loop: Any, design: dsg.Design,
                 settling_band_mm: float | None = None, record_period_s: float = 0.1) -> None:
        import numpy as np

        from netsim import Phase

        from .epuck import STATE_PER_ROBOT, TH

        self.sim, self.loop, self.design = sim, loop, design
        self.settling_band_mm = settling_band_mm
        self.goals = None
        robots = loop.lab.robots
        self.robots = [f"robot{i + 1}" for i in range(len(design.agents))]
        eq = np.asarray(loop.lab.equilibrium, float)

        def sample(k: int) -> None:
            state = robots.state
            p = robots.p_positions(state) - eq
            v = robots.p_velocity(state)
            v_cmd = robots.commanded_velocity()
            theta = state.reshape(len(self.robots), STATE_PER_ROBOT)[:, TH]
            u = robots.u
            for i, name in enumerate(self.robots):
                sim.record("state", name, x=[p[i, 0], v[i, 0], p[i, 1], v[i, 1]],
                           u=u[2 * i:2 * i + 2].tolist(), v_cmd=v_cmd[i].tolist(),
                           theta_rad=float(theta[i]))

        sim.every(record_period_s, Phase.MONITOR, sample)

    body = "robot"

    def topic_aliases(self) -> dict[str, str]:
        """The tags' samples and arrivals on ``/robot<i>/sample`` and
        ``/robot<i>/meas``, the controllers on ``/ctrl<i>/plan``, ``/ctrl<i>/qp``."""
        out = {f"{robot}/uwb": robot for robot in self.robots}
        out.update({f"ctrl{i + 1}/controller": f"ctrl{i + 1}" for i in range(len(self.robots))})
        return out

    def equilibrium(self) -> Any:
        import numpy as np

        eq = np.zeros(4 * len(self.robots))
        e = np.asarray(self.loop.lab.equilibrium, float)
        eq[0::4], eq[2::4] = e[:, 0], e[:, 1]
        return eq


def run_metrics(sim: Any, series: tuple, agents: list, design: dsg.Design,
                settling_band_mm: float | None = None) -> dict[str, Any]:
    """Settling time, overshoot and IAE per agent and axis, the largest
    constraint violations, QP and packet statistics."""
    import numpy as np

    from netsim.experiments import metrics as m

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
        if hasattr(agent, "neighbours"):   # a DPC agent: its own QP statistics
            stats = agent.stats
            out["agents"][f"agent{i + 1}"].update({
                "qp_infeasible": stats.qp_failures, "fallbacks": stats.fallbacks,
                "missing_references": agent.neighbours.missing,
                "qp_time": m.timing_stats(stats.solve_times_s)})
    # every controller's QPs together (the centralised baseline has one controller)
    all_stats = [a.stats for a in agents if hasattr(a, "stats")]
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


def tube_exits(sim: Any, series: tuple, design: dsg.Design,
               agents: list) -> dict[str, dict[str, Any]]:
    """How often the true state left the design's tube around the nominal state.

    For every plan of agent i (its x̂ for the state at ``state_time_s``), the
    true state there minus x̂ is tested against the tube's facets: Z (4.4) for
    chapter 4's DPC; Z ⊕ D for robust DPC, whose tube around x̂ holds the
    predicted state and D the prediction error (chapter 5). ``exits`` counts
    the plans outside, ``worst_mm`` is the largest distance outside a facet.
    """
    import numpy as np

    t, x, _ = series
    at = {round(float(ti) * 1e9): k for k, ti in enumerate(t)}
    out = {}
    for i, a in enumerate(design.agents):
        if a.Z is None or i >= len(agents) or not hasattr(agents[i], "neighbours"):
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
