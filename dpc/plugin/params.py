"""The ``setup`` sections of the case study's experiment files, as pydantic
models (unknown keys refused, every error located at its line). Defaults are
the case study's (:mod:`dpc.casestudy.params`, :mod:`dpc.casestudy.designs`);
names are checked against their registries when the file is loaded.

Why this module is long: the carts and the replica setups share the design,
noise, tube and controller fields and their validators (one model each, a
mixin for what they share); the carts setup also carries the M-agent graph
with its starts and masses per agent, whose lengths are checked against it.
Split, the shared validators would be imported back and forth."""
from __future__ import annotations

import contextvars
import math
import dataclasses
from typing import Annotated, Any, Callable, ClassVar, Literal

import numpy as np
from pydantic import (Field, ModelWrapValidatorHandler, ValidationInfo, field_validator,
                      model_validator)

from netsim import RegistryError
from netsim.plants.noise import GaussianNoise
from netsim.experiments import ExecTimeSpec, Integer, LogPeriod, NetworkRef, Real, Strict

from ..casestudy.carts import CART_LAYOUT
from ..casestudy.designs import ROBUST_SETTINGS, THESIS_SETTINGS, tube_settings
from ..casestudy.plants import carts_plant_registry
from ..casestudy.params import (ROBUST_START, THESIS_THETA0_RAD,
                                THESIS_X0_DEVIATION, CaseStudy, GraphSpec, NoiseParams,
                                SpringParams)
from ..mpc.design import DesignSettings
from ..mpc.qp_backends import qp_backend_registry
from ..mpc.tube_design import KAUX_DECAY_GRID
from .carts_loop import carts_controller
from .replica_loop import replica_controller

_DESIGN = THESIS_SETTINGS
_CASE = CaseStudy()
_SPRING = SpringParams()
_NOISE = NoiseParams()
#: The carts (robots) of the thesis's case study, and of a file without ``graph``.
_N_AGENTS = len(_CASE.masses_kg)
#: An agent's state: p_x, v_x, p_y, v_y.
_N_STATE = len(CART_LAYOUT.state_labels)
#: A set's half-width or shape factor: > 0 (a zero flattens the set, and the
#: design's polytopes then divide by it).
Positive = Annotated[Real, Field(gt=0)]
#: A weight of a quadratic cost: >= 0.
NonNegative = Annotated[Real, Field(ge=0)]
#: The longest horizon a file may ask for (the thesis's N is 35; the QPs grow
#: with it, and 1e5 steps made a run that never got to its first step).
MAX_HORIZON = 1000
#: The longest horizon of centralised MPC, whose one QP holds the whole team's
#: horizon: its set-up grows about as N**3 in time and N**2 in memory (on a
#: 2-core machine, 2026-12-24: N = 250 in 6 s and 0.47 GB, N = 400 in 29 s
#: and 0.92 GB; N = 1000 had not started after 10 minutes, at 5.1 GB).
MAX_CENTRAL_HORIZON = 400
#: The number of agents of the setup section being validated (``graph.agents``),
#: for the fields nested below it that need one entry per agent (masses,
#: goals); None while ``graph.agents`` itself is invalid (reported there).
_AGENTS: contextvars.ContextVar[int | None] = contextvars.ContextVar("agents",
                                                                    default=_N_AGENTS)


def _agents_in(data: Any) -> int | None:
    """``graph.agents`` of a raw setup section (default two), None if invalid."""
    graph = data.get("graph") if isinstance(data, dict) else None
    if graph is None:
        return _N_AGENTS
    n = graph.get("agents", _N_AGENTS) if isinstance(graph, dict) else None
    return n if isinstance(n, int) and not isinstance(n, bool) and n >= 1 else None


#: The control period ``case.tau_s`` of the setup being validated (None if
#: invalid), for ``control_offset_s`` (set by the setups' wrap validators).
_TAU: contextvars.ContextVar[float | None] = contextvars.ContextVar("tau", default=None)


def _tau_in(data: Any) -> float | None:
    """``case.tau_s`` of a raw setup section (default the case study's), None if invalid."""
    case = data.get("case") if isinstance(data, dict) else None
    tau = case.get("tau_s", _CASE.tau_s) if isinstance(case, dict) else \
        (_CASE.tau_s if case is None else None)
    return float(tau) if isinstance(tau, (int, float)) and not isinstance(tau, bool) \
        and 0 < tau < math.inf else None


def _offset_within_period(offset_s: float) -> float:
    """A periodic agent is released at k tau + ``control_offset_s`` and plans
    from its state at k tau: an offset of a period or more (60 s, in a 60-s
    run, validated and ran open loop: no job ever ran) is refused."""
    tau = _TAU.get()
    if tau is not None and not offset_s < tau:
        raise ValueError(f"must be below the control period case.tau_s = {tau:g} s (an agent "
                         f"released at k tau + offset plans from its state at k tau), got "
                         f"{offset_s:g}")
    return offset_s


def _registered(resolve: Callable[[str], object], name: str) -> str:
    """``name`` if ``resolve`` accepts it; a registry's KeyError becomes the
    ValueError pydantic locates (a wrong kind of class already is one)."""
    try:
        resolve(name)
    except RegistryError as exc:
        raise ValueError(str(exc)) from None
    return name


class DesignModel(Strict):
    """The settings of :class:`dpc.mpc.design.DesignSettings`, each optional
    (default: the thesis's, :data:`dpc.casestudy.designs.THESIS_SETTINGS`)."""

    robust: bool = _DESIGN.robust
    alpha: Real = Field(_DESIGN.alpha, gt=0, lt=1)
    kaux: Literal["lmi", "lqr"] = _DESIGN.kaux
    kaux_decay: Real = Field(_DESIGN.kaux_decay, gt=0, le=1)
    kaux_objective: Literal["min_trace", "feasibility"] = _DESIGN.kaux_objective
    lqr_q: tuple[NonNegative, NonNegative, NonNegative, NonNegative] = _DESIGN.lqr_q
    lqr_r: Real = Field(_DESIGN.lqr_r, gt=0)
    x_max: tuple[Positive, Positive, Positive, Positive] = _DESIGN.x_max
    u_max: tuple[Positive, Positive] = _DESIGN.u_max
    q0: Real = Field(_DESIGN.q0, gt=0)
    r0: Real = Field(_DESIGN.r0, gt=0)
    kappa: Real = Field(_DESIGN.kappa, ge=0)
    cal_e_shape: tuple[Positive, Positive, Positive, Positive] = _DESIGN.cal_e_shape
    l_margin: Real = Field(_DESIGN.l_margin, ge=0, lt=1)
    w_bound: tuple[NonNegative, NonNegative] = _DESIGN.w_bound
    v_bound: tuple[NonNegative, NonNegative] = _DESIGN.v_bound
    template_depth_max: Integer = Field(_DESIGN.template_depth_max, ge=1)
    template_tolerance: Real = Field(_DESIGN.template_tolerance, ge=0)
    horizon_max: Integer = Field(_DESIGN.horizon_max, ge=1, le=MAX_HORIZON)
    qp_backend: str = _DESIGN.qp_backend
    """The QP solver, by :data:`dpc.mpc.qp_backends.qp_backend_registry`
    name: ``daqp`` (default) or ``clarabel`` (docs/dpc.md, The QP)."""
    scope: Literal["agents", "global"] = _DESIGN.scope
    """``agents`` (default): K_aux, P0 and l from each agent's neighbourhood,
    checked on the whole system; ``global``: each once on the whole system,
    as the thesis (the same design for two agents; docs/dpc.md, M agents)."""

    @field_validator("qp_backend")
    @classmethod
    def _qp_backend(cls, name: str) -> str:
        return _registered(qp_backend_registry.resolve, name)

    @classmethod
    def of(cls, settings: DesignSettings) -> "DesignModel":
        """The model whose :meth:`settings` are ``settings``."""
        return cls(**dataclasses.asdict(settings))

    def settings(self) -> DesignSettings:
        return dataclasses.replace(_DESIGN, **self.model_dump())


class TubeModel(Strict):
    """Output-feedback tube DPC's design choices (``controller: tube_dpc``;
    :mod:`dpc.mpc.tube_design`). Its noise boxes are the case's own
    (``case.noise``: the real ones), its bounds ``design.x_max`` and
    ``design.u_max``."""

    E_half: tuple[Positive, Positive, Positive, Positive] = (20.0, 5.0, 20.0, 5.0)
    """Half-widths of E_i, the box of xhat_i - xtilde_i (mm, mm/s)."""
    age_s: Real = Field(0.5, gt=0)
    """Measurements older than this at a control instant are not used."""
    L: Real | None = Field(None, gt=0, le=1)
    """The observer's gain; default: the one that leaves the most room."""
    kaux_decay: Real | list[Real] | None = None
    """K_aux's decay rate (the LMI of 4.3): a value, or several to choose K
    with L by the room they leave; default the grid
    :data:`dpc.mpc.tube_design.KAUX_DECAY_GRID` (0.9 to 0.99).
    ``design.kaux_decay`` is chapter 4's and 5's, not this."""
    horizon_max: Integer = Field(150, ge=1, le=MAX_HORIZON)
    """The longest horizon the initial references may take (the start's
    distance over the tightened velocity sets: about 39 steps from 240 mm,
    95 from 600 mm)."""

    #: The ``design`` settings the tube design reads (:meth:`settings`); the
    #: others are chapter 4's and 5's.
    DESIGN_READS: ClassVar[tuple[str, ...]] = ("x_max", "u_max", "q0", "r0", "kappa", "qp_backend")

    def settings(self, case: CaseStudy, design: DesignSettings, sample_period_s: float) -> Any:
        st = tube_settings(case, case.tau_s, sample_period_s, E_half=self.E_half,
                           age_s=self.age_s, L=self.L)
        return dataclasses.replace(st, x_max=design.x_max, u_max=design.u_max,
                                   horizon_max=self.horizon_max,
                                   kaux_decay=self._decay(),
                                   q0=design.q0, r0=design.r0,
                                   kappa=design.kappa, qp_backend=design.qp_backend)

    @field_validator("kaux_decay")
    @classmethod
    def _decays(cls, v: float | list[float] | None) -> float | list[float] | None:
        values = v if isinstance(v, list) else [] if v is None else [v]
        if v == [] or any(not 0 < d <= 1 for d in values):
            raise ValueError("every decay rate must be in (0, 1], at least one")
        return v

    def _decay(self) -> float | tuple[float, ...]:
        if self.kaux_decay is None:
            return KAUX_DECAY_GRID
        return tuple(self.kaux_decay) if isinstance(self.kaux_decay, list) else self.kaux_decay


class SpringModel(Strict):
    """The virtual spring and damper (3.7); the thesis leaves the values out."""

    k_el: Real = Field(_SPRING.k_el, gt=0)
    """Spring constant, mN/mm (= N/m)."""
    h: Real = Field(_SPRING.h, ge=0)
    """Damping, mN per mm/s (= N s/m)."""
    l0_mm: Real = Field(_SPRING.l0_mm, gt=0)
    """Rest length, mm."""


class NoiseModelParams(Strict):
    """Noise of 3.1.2 and 3.2: covariances and boxes (mm^2, mm)."""

    R: tuple[tuple[Real, Real], tuple[Real, Real]] = _NOISE.R
    v_low: tuple[Real, Real] = _NOISE.v_low
    v_high: tuple[Real, Real] = _NOISE.v_high
    Q: tuple[tuple[Real, Real], tuple[Real, Real]] = _NOISE.Q
    w_low: tuple[Real, Real] = _NOISE.w_low
    w_high: tuple[Real, Real] = _NOISE.w_high
    match_moments: bool = _NOISE.match_moments
    """Scale the truncated draws so their covariance is exactly R and Q."""
    corners: bool = _NOISE.corners
    """Stress runs: w and v at the corners of their boxes, not Gaussian draws."""
    corner_hold: Integer = Field(_NOISE.corner_hold, ge=1)
    """Draws each corner is held for (1: a new corner every draw)."""

    @model_validator(mode="after")
    def _noise_models(self) -> "NoiseModelParams":
        # the noise models' own checks (covariances symmetric and positive
        # semidefinite, boxes with low <= high), without the costly moment matching
        noise = dataclasses.replace(self.noise_params(), match_moments=False)
        for model in (noise.measurement_noise(), noise.process_noise(1)):
            if self.match_moments and isinstance(model, GaussianNoise):
                model.check_matchable()         # what the matching can reach, at once
        return self

    def noise_params(self) -> NoiseParams:
        """These values as the case study's :class:`NoiseParams`."""
        return NoiseParams(**self.model_dump())


class PlantModel(Strict):
    """The case study's parameters (:class:`dpc.casestudy.params.CaseStudy`):
    masses, the spring, the control period and the noise. Defaults:
    docs/case-study.md."""

    masses_kg: tuple[Annotated[Real, Field(gt=0)], ...] | None = None
    """One mass per agent, kg; default 0.2 kg each (docs/case-study.md)."""
    spring: SpringModel = Field(default_factory=SpringModel)
    tau_s: Real = Field(_CASE.tau_s, gt=0)
    noise: NoiseModelParams = Field(default_factory=NoiseModelParams)

    @field_validator("masses_kg")
    @classmethod
    def _one_per_agent(cls, masses: tuple[float, ...] | None) -> tuple[float, ...] | None:
        M = _AGENTS.get()
        if masses is not None and M is not None and len(masses) != M:
            raise ValueError(f"one mass per agent ({M}), got {len(masses)}")
        return masses

    def case_study(self, graph: GraphSpec | None = None, n_agents: int = _N_AGENTS) -> CaseStudy:
        """The case study of these values, on ``graph`` (default the thesis's
        chain) with ``n_agents`` carts (if the masses are not given)."""
        masses = tuple(self.masses_kg) if self.masses_kg is not None else \
            (_CASE.masses_kg[0],) * n_agents
        return CaseStudy(masses_kg=masses, spring=SpringParams(**self.spring.model_dump()),
                         noise=self.noise.noise_params(), tau_s=self.tau_s,
                         graph=graph or GraphSpec())


class GoalsModel(Strict):
    """Waypoints in time for path tracking (6.5): P positions of every agent
    (deviations, mm) from each time on, optionally approached at a bounded speed."""

    times_s: list[Real] = Field(min_length=1)
    """Increasing times, s, from 0: the first waypoint holds from t = 0 (the
    agents start towards it), each later one from its time."""
    positions: list[list[tuple[Real, Real]]]
    """One entry per time: the (x, y) goal of each agent."""
    max_rate_mm_s: Real | None = Field(None, gt=0)

    @field_validator("times_s")
    @classmethod
    def _increasing(cls, times: list[float]) -> list[float]:
        if any(b <= a for a, b in zip(times, times[1:])):
            raise ValueError(f"times must increase, got {times}")
        if times[0] != 0:
            # a later first time ran as 0: the first waypoint is the agents' goal from the start
            raise ValueError(f"the first waypoint holds from t = 0: times_s must begin at 0, "
                             f"got {times[0]:g}")
        return times

    @field_validator("positions")
    @classmethod
    def _one_per_time_and_agent(cls, positions: list[list[tuple[float, float]]],
                                info: ValidationInfo) -> list[list[tuple[float, float]]]:
        times = info.data.get("times_s")
        if times is not None and len(positions) != len(times):
            raise ValueError(f"one entry per time of times_s ({len(times)}), got "
                             f"{len(positions)}")
        M = _AGENTS.get()
        for i, goal in enumerate(positions):
            if M is not None and len(goal) != M:
                raise ValueError(f"entry {i}: one (x, y) per agent ({M}), got {len(goal)}")
        return positions


class GraphModel(Strict):
    """Which carts the springs join (:class:`dpc.casestudy.params.GraphSpec`):
    ``chain`` (the thesis's, along 45 degrees), ``ring`` (a regular polygon
    of side l0), ``grid`` (``rows`` rows, l0 apart) or ``edges`` (explicit
    springs between agents resting at ``positions``). Agents are numbered
    from 1, as in the logs (``agent1``, ``/robot1/state``)."""

    kind: Literal["chain", "ring", "grid", "edges"] = "chain"
    agents: Integer = Field(_N_AGENTS, ge=2, le=500)
    """M, the number of agents (carts), 2 at least: an agent alone has no
    spring, and so no coupling set W for its tube."""
    rows: Integer | None = Field(None, ge=1)
    """The grid's rows (``grid`` only); M / rows columns."""
    edges: list[tuple[Integer, Integer]] | None = None
    """The springs, as pairs of agent numbers 1..M (``edges`` only)."""
    positions: list[tuple[Real, Real]] | None = None
    """Rest positions, mm, one per agent (``edges`` only, required there):
    each spring's rest length is its length there."""

    @field_validator("edges")
    @classmethod
    def _edges(cls, edges: list[tuple[int, int]] | None,
               info: ValidationInfo) -> list[tuple[int, int]] | None:
        M = info.data.get("agents")
        if edges is None or M is None:
            return edges
        seen: set[frozenset[int]] = set()
        for k, (i, j) in enumerate(edges):
            for a in (i, j):
                if not 1 <= a <= M:
                    raise ValueError(f"edge {k + 1} [{i}, {j}]: agent {a} is not one of the "
                                     f"{M} agents (1..{M})")
            if i == j:
                raise ValueError(f"edge {k + 1} [{i}, {j}] joins agent {i} to itself")
            if frozenset((i, j)) in seen:
                raise ValueError(f"edge {k + 1} [{i}, {j}] is given twice")
            seen.add(frozenset((i, j)))
        return edges

    @field_validator("positions")
    @classmethod
    def _positions(cls, positions: list[tuple[float, float]] | None,
                   info: ValidationInfo) -> list[tuple[float, float]] | None:
        M = info.data.get("agents")
        if positions is not None and M is not None and len(positions) != M:
            raise ValueError(f"one (x, y) per agent ({M}), got {len(positions)}")
        return positions

    @model_validator(mode="after")
    def _fits(self) -> "GraphModel":
        M, kind = self.agents, self.kind
        if kind != "grid" and self.rows is not None:
            raise ValueError(f"rows is for a grid, not a {kind}")
        if kind != "edges" and (self.edges is not None or self.positions is not None):
            raise ValueError(f"edges and positions are for kind: edges, not a {kind} "
                             "(whose rest positions follow from l0)")
        if kind == "ring" and M < 3:
            raise ValueError(f"a ring needs at least 3 agents, got {M}")
        if kind == "grid" and (self.rows is None or M % self.rows):
            raise ValueError(f"a grid needs rows that divide the {M} agents, got {self.rows}")
        if kind == "edges":
            if self.edges is None or self.positions is None:
                raise ValueError("kind: edges needs edges and the agents' rest positions")
            apart = _unreached(M, self.edges)
            if apart:
                raise ValueError(f"the springs do not connect every agent: agents "
                                 f"{', '.join(map(str, apart))} are not joined to agent 1 "
                                 "(an agent without neighbours has no coupling to design its "
                                 "tube for; a separate team is a separate experiment)")
            p = [tuple(map(float, q)) for q in self.positions]
            for i, j in self.edges:
                if p[i - 1] == p[j - 1]:
                    raise ValueError(f"agents {i} and {j} rest at the same point: their "
                                     "spring has no direction")
        return self

    def spec(self) -> GraphSpec:
        """The case study's graph (0-based edges)."""
        return GraphSpec(kind=self.kind, rows=self.rows,
                         edges=tuple((i - 1, j - 1) for i, j in self.edges or ()),
                         positions=None if self.positions is None else
                         tuple(tuple(map(float, q)) for q in self.positions))


def _unreached(M: int, edges: list[tuple[int, int]]) -> list[int]:
    """The agents (1-based) not connected to agent 1."""
    adj: dict[int, set[int]] = {a: set() for a in range(1, M + 1)}
    for i, j in edges:
        adj[i].add(j)
        adj[j].add(i)
    seen, todo = {1}, [1]
    while todo:
        for b in adj[todo.pop()] - seen:
            seen.add(b)
            todo.append(b)
    return sorted(set(adj) - seen)


class RandomStartModel(Strict):
    """A start drawn per run (a sweep's replicates then start apart): each
    agent's initial position is its ``start`` (default its rest position)
    displaced by a draw in the box [-x, x] x [-y, y] of ``half_mm``, at rest.
    The draws come from the run's seed (stream ``setup.random_start``), so the
    same seed gives the same start; the metrics record it
    (``agents.<agent>.axes.<axis>.initial_mm``)."""

    half_mm: tuple[Real, Real]
    """The box's half-widths along x and y, mm (>= 0; 0 keeps that axis)."""
    corners: bool = False
    """Draw each agent's displacement from the box's four corners (each
    equally likely, independently per agent) instead of uniformly inside it:
    the starts farthest out that the box allows."""

    @field_validator("half_mm")
    @classmethod
    def _non_negative(cls, half: tuple[float, float]) -> tuple[float, float]:
        if any(h < 0 for h in half) or not any(h > 0 for h in half):
            raise ValueError(f"half-widths must be >= 0, one of them > 0, got {list(half)}")
        return half

    def draw(self, rng: np.random.Generator, agents: int) -> np.ndarray:
        """The displacements, (agents, 2) in mm."""
        half = np.asarray(self.half_mm, float)
        if self.corners:
            return rng.choice([-1.0, 1.0], size=(agents, 2)) * half
        return rng.uniform(-1.0, 1.0, size=(agents, 2)) * half


class CartsParams(Strict):
    """Chapter 6's simulations: DPC agents on the carts (linear or nonlinear),
    two as in the thesis or M on any spring graph (``graph``)."""

    graph: GraphModel = Field(default_factory=GraphModel)
    """The agents and the springs between them; default the thesis's two carts."""
    controller: str = "dpc"
    """A controller registry name: ``dpc``, ``robust_dpc``, ``tube_dpc``
    (output-feedback tube DPC, robust at the real noise), or
    ``centralized_mpc``, the baseline of dpc/mpc/centralized.py (one node, the
    whole state, DPC's costs, bounds and terminal sets, no tubes)."""
    horizon: Integer | None = Field(None, ge=1, le=MAX_CENTRAL_HORIZON)
    """Centralised MPC's horizon, at most :data:`MAX_CENTRAL_HORIZON`; default
    Algorithm 4.1's for the same start."""
    plant: str = "discrete"
    """A carts plant registry name: ``discrete`` (the ME-ZOH model (3.12)),
    ``continuous`` (the linearised ODE (3.9)) or ``nonlinear`` (the springs
    of (3.7))."""
    x0_deviation: list[Real] | None = None
    """x(0) as deviations from the rest positions: 4 values (x, vx, y, vy) per
    agent; default ``start``, else the thesis's for two agents, else rest."""
    start: list[tuple[Real, Real]] | None = None
    """The agents' initial positions as deviations (x, y) from their rest
    positions (mm), at rest; one per agent. Instead of ``x0_deviation``."""
    random_start: RandomStartModel | None = None
    """Each run's start displaced by a random draw from its seed (around
    ``start``, or the rest positions). Instead of ``x0_deviation``."""
    sensor_network: NetworkRef | None = None
    """The network measurements travel over (a name in ``networks``); default none."""
    tag_nodes: bool = False
    """DPC agents only: cart i's measurements leave from a node of their own,
    ``tag<i>`` (the UWB tag on the cart), for agent i's node ``agent<i>``,
    instead of from that node to itself; a radio network (``zigbee``,
    ``wlan``) needs it, as it carries nothing from a node to itself."""
    measurement_bits: Integer = Field(64, ge=0)
    """Bits of a measurement's frame on the sensor network."""
    peer_network: NetworkRef | None = None
    """The network the agents' reference updates travel over (a name in
    ``networks``, with its delays and losses: the thesis's future work);
    default an ideal one (no delay, no loss). A late or lost update is
    extrapolated by the neighbour's F_jj and counted (metrics
    ``agents.<agent>.references``)."""
    measurement_noise: bool = False
    process_noise: bool = False
    control_offset_s: Real = Field(0.03, ge=0)
    known_start: bool = False
    """Tube DPC's agents know x(0) (the references' start): their observers
    begin from it and they act from the first control instant, instead of
    waiting for the first measurement (the others ignore it). Off here, so
    that chapter 6's tables stand as measured; the replica's files need it
    (``dpc_replica``, where it is on by default)."""
    controller_exec_time: ExecTimeSpec = 0.0
    """CPU time of each controller job between reading the state and sending the
    input: seconds, or ``{model: measured, scale: 10}`` (the solver's own wall
    time, scaled to a slower CPU), ``{model: gaussian, mean_s, std_s}``, ..."""
    goals: GoalsModel | None = None
    settling_band_mm: Real | None = Field(None, gt=0)
    """Settling means staying within this distance of the equilibrium (default:
    2 % of the largest initial deviation; with noise, a band above the noise)."""
    design: DesignModel = Field(default_factory=DesignModel)
    tube: TubeModel = Field(default_factory=TubeModel)
    case: PlantModel = Field(default_factory=PlantModel)

    @field_validator("controller")
    @classmethod
    def _controller(cls, name: str) -> str:
        return _registered(carts_controller, name)

    @model_validator(mode="wrap")
    @classmethod
    def _per_agent(cls, data: Any, handler: ModelWrapValidatorHandler["CartsParams"]
                   ) -> "CartsParams":
        """The fields below ``graph`` that hold one entry per agent (masses,
        goals) check their length against ``graph.agents`` (:data:`_AGENTS`)."""
        token, tau = _AGENTS.set(_agents_in(data)), _TAU.set(_tau_in(data))
        try:
            return handler(data)
        finally:
            _AGENTS.reset(token)
            _TAU.reset(tau)

    @field_validator("control_offset_s")
    @classmethod
    def _offset(cls, offset_s: float) -> float:
        return _offset_within_period(offset_s)

    @field_validator("x0_deviation")
    @classmethod
    def _one_state_per_agent(cls, x0: list[float] | None,
                             info: ValidationInfo) -> list[float] | None:
        M = _AGENTS.get()
        if x0 is not None and M is not None and len(x0) != M * _N_STATE:
            raise ValueError(f"{M * _N_STATE} values ({', '.join(CART_LAYOUT.state_labels)}"
                             f" of each of the {M} carts), got {len(x0)}")
        return x0

    @field_validator("start")
    @classmethod
    def _one_start_per_agent(cls, start: list[tuple[float, float]] | None,
                             info: ValidationInfo) -> list[tuple[float, float]] | None:
        M = _AGENTS.get()
        if start is not None and info.data.get("x0_deviation") is not None:
            raise ValueError("give start or x0_deviation, not both")
        if start is not None and M is not None and len(start) != M:
            raise ValueError(f"one (x, y) per agent ({M}), got {len(start)}")
        return start

    @field_validator("random_start")
    @classmethod
    def _random_start_alone(cls, rs: RandomStartModel | None,
                            info: ValidationInfo) -> RandomStartModel | None:
        if rs is not None and info.data.get("x0_deviation") is not None:
            raise ValueError("give random_start or x0_deviation, not both")
        return rs

    def x0(self, rng: np.random.Generator | None = None) -> list[float]:
        """x(0) as deviations: ``x0_deviation``, or ``start`` at rest, or the
        thesis's for two agents, or rest; with ``random_start``, the positions
        displaced by its draw from ``rng`` (required then: a run's
        ``setup.random_start`` stream)."""
        M = self.graph.agents
        if self.x0_deviation is not None:
            return list(self.x0_deviation)
        if self.start is None and self.random_start is None:
            return THESIS_X0_DEVIATION.tolist() if M == _N_AGENTS else [0.0] * (M * _N_STATE)
        pos = np.zeros((M, 2)) if self.start is None else np.array(self.start, float)
        if self.random_start is not None:
            if rng is None:
                raise ValueError("setup.random_start draws the start from a run's seed: "
                                 "x0() needs its generator")
            pos = pos + self.random_start.draw(rng, M)
        x = [0.0] * (M * _N_STATE)
        for i, (px, py) in enumerate(pos):
            x[_N_STATE * i + CART_LAYOUT.positions[0]] = float(px)
            x[_N_STATE * i + CART_LAYOUT.positions[1]] = float(py)
        return x

    def case_study(self) -> CaseStudy:
        """The case study on this graph."""
        return self.case.case_study(self.graph.spec(), self.graph.agents)

    @field_validator("plant")
    @classmethod
    def _plant(cls, name: str) -> str:
        return _registered(carts_plant_registry.get, name)


class ReplicaParams(Strict):
    """Chapter 7's experiments on the E-PUCK replica (firmware loop, wheel
    saturation, UWB noise and delay, Bluetooth, telemetry)."""

    controller: str = "robust_dpc"
    """A DPC agent's controller registry name: ``robust_dpc``, ``tube_dpc`` or ``dpc``."""
    p0_deviation: tuple[tuple[Real, Real], tuple[Real, Real]] = \
        tuple(map(tuple, ROBUST_START.tolist()))
    """Initial P positions of the robots, deviations from the equilibria (mm)."""
    theta0: tuple[Real, Real] = THESIS_THETA0_RAD
    """Initial headings (rad); 7.1 faces the robots at pi/2 and 0, 7.2 both at 0."""
    uwb_network: NetworkRef | None = None
    """The tags' network (a name in ``networks``); default the Gaussian 206.2 / 41.4 ms."""
    bluetooth: bool = True
    process_noise: bool = True
    control_offset_s: Real = Field(0.03, ge=0)
    known_start: bool = True
    """As in ``dpc_carts``, on by default: started away from the spring's rest
    length, the virtual spring pulls the robots from t = 0, and an agent that
    waited for its first measurement (about 0.2 s, up to 0.4 s) would meet
    robots already at 150 mm/s and more, outside its tube."""
    controller_exec_time: ExecTimeSpec = 0.0
    """As in ``dpc_carts``."""
    predictor: Literal["trapezoid", "euler"] = "trapezoid"
    record_period_s: LogPeriod = 0.1
    settling_band_mm: Real | None = Field(None, gt=0)
    design: DesignModel = Field(default_factory=lambda: DesignModel.of(ROBUST_SETTINGS))
    """Default: the robust design of docs/robust-design.md; a ``design``
    mapping in the file changes only the settings it names."""
    tube: TubeModel = Field(default_factory=TubeModel)
    case: PlantModel = Field(default_factory=PlantModel)

    @model_validator(mode="wrap")
    @classmethod
    def _with_tau(cls, data: Any, handler: ModelWrapValidatorHandler["ReplicaParams"]
                  ) -> "ReplicaParams":
        """``control_offset_s`` checks against ``case.tau_s`` (:data:`_TAU`)."""
        token = _TAU.set(_tau_in(data))
        try:
            return handler(data)
        finally:
            _TAU.reset(token)

    @field_validator("control_offset_s")
    @classmethod
    def _offset(cls, offset_s: float) -> float:
        return _offset_within_period(offset_s)

    @field_validator("design", mode="before")
    @classmethod
    def _over_the_robust_design(cls, value: Any) -> Any:
        # the settings a file names go over this setup's default, the robust design,
        # not over DesignModel's own (the thesis's nominal one): ``design:
        # {qp_backend: daqp}`` switched the replica to chapter 4's design
        if isinstance(value, dict):
            return {**DesignModel.of(ROBUST_SETTINGS).model_dump(), **value}
        return value

    @field_validator("controller")
    @classmethod
    def _controller(cls, name: str) -> str:
        return _registered(replica_controller, name)
