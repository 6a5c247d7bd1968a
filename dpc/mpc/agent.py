"""DPC agents as ``netsim`` controllers (registry names ``dpc``,
``robust_dpc`` and ``tube_dpc``).

Each agent runs on its own node: it gets its state from its
:class:`~dpc.mpc.state.StateSource` (measured, or predicted from a delayed
measurement), solves its i-DPC problem, applies (4.12) / (5.7), extends its
reference trajectory by x~_i(k+N) = xhat_i(k+N|k) and sends that to its
neighbours as a message over the kernel's network.

Why this module is long: the three agents are one control step
(:meth:`DPCAgent.compute`) with hooks that the kinds override (the state
source, the design, the initial references, the QP's start and the goal of
each step); apart they would each need the others' step to be read.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from netsim import ConfigurationError, Controller, Fifo, Inputs, Port, controller_registry
from netsim.core import cache

from .design import Design, DistributedModel, cached_design
from .model import AgentLayout
from .paths import GoalPath, Waypoints
from .qp import AgentQP, QPSolution
from .references import InitialReferences, NeighbourReferences, coupling_inputs
from .references import initial_references as algorithm_4_1_references
from .state import DelayCompensation, MeasuredState, NewestState, ObserverState, StateSource
from .tube_design import TubeDesign, TubeSettings
from .tube_design import design as tube_design
from .tube_design import goal_path as tube_goal_path
from .tube_design import initial_references as tube_references

if TYPE_CHECKING:
    from netsim import ControlTask

#: Neighbours' reference updates kept between two jobs (N per neighbour is
#: the most a late job can find; this is far above it).
_REFERENCES = 1024


@dataclass
class AgentStats:
    """Counts of one agent's (or the centralised controller's) run."""

    steps: int = 0
    qp_failures: int = 0
    fallbacks: int = 0
    no_state: int = 0
    reasons: dict[str, int] = field(default_factory=dict)
    solve_times_s: list[float] = field(default_factory=list)
    #: Per step, the age of the newest position measurement its state holds
    #: (the control instant less that measurement's sample time, s).
    ages_s: list[float] = field(default_factory=list)


@controller_registry.register("dpc")
class DPCAgent(Controller):
    """Agent ``index`` of DPC (chapter 4).

    Released by each measurement that arrives when its state source is not
    clocked (:class:`MeasuredState`, the default), every tau at
    ``k tau + periodic_offset_s`` when it is (:class:`NewestState` on the
    replica).

    Parameters
    ----------
    design : Design
        Must be feasible (raises with the design report's problems otherwise).
    init : InitialReferences
        Algorithm 4.1's output (horizon and initial reference trajectories).
    index : int
    peers : dict
        Neighbour index -> node name that receives this agent's references.
    state_source : StateSource
        Default :class:`MeasuredState`.
    ref_port : str
        Mailbox where neighbours' reference updates arrive (a FIFO).
    periodic_offset_s : float, optional
        The release offset of a periodic agent (needed with a clocked state
        source, ignored otherwise): the control instant of a job at t is
        t - offset.
    goals : Waypoints, optional
        Path tracking (6.5): the costs and the terminal set move to the goal.
    """

    def __init__(
        self,
        design: Design,
        init: InitialReferences,
        index: int,
        peers: dict[int, str] | None = None,
        state_source: StateSource | None = None,
        ref_port: str = "refs",
        periodic_offset_s: float | None = None,
        goals: Waypoints | None = None,
    ) -> None:
        design.require_feasible()
        self.design = design
        self.index = index
        self.agent = design.agents[index]
        self.N = init.horizon
        self.init = init
        self.peers = peers or {}
        self.state_source = state_source or MeasuredState()
        if self.state_source.clocked and periodic_offset_s is None:
            raise ConfigurationError(f"agent {index + 1}: a clocked state source "
                                     f"({type(self.state_source).__name__}) needs a periodic "
                                     "agent: give periodic_offset_s")
        self.ref_port = ref_port
        self.measurement_port = self.state_source.measurement_port
        #: None for an event-triggered agent.
        self.periodic_offset_s = periodic_offset_s if self.state_source.clocked else None
        self.goals = goals
        self._positions = list(design.model.layout.positions)
        self.qp = AgentQP(self.agent, self.N, backend=design.settings.qp_backend)
        self.task: ControlTask | None = None
        #: The task's ``node/name`` once attached (its trace records' source).
        self.source = ""
        self.reset()

    @classmethod
    def state_source_for(cls, layout: AgentLayout, origin: Any, *, full_state: bool,
                         velocity_period_s: float, rule: str = "trapezoid",
                         design: Design | None = None, start: Any = None) -> StateSource:
        """The state source of this kind of agent where the whole state is
        measured (``full_state``: the carts of 6.1-6.3) or positions and the
        known velocities arrive on separate ports (the replica): chapter 4
        takes the newest as the state now. ``start`` is the agent's known
        x(0) (a deviation), for the sources that begin from it
        (:class:`TubeDPCAgent`'s observer); the others ignore it."""
        return MeasuredState() if full_state else NewestState(layout, origin)

    @classmethod
    def make_design(cls, model: DistributedModel, settings: Any, tube: TubeSettings) -> Design:
        """The (cached) design this kind of agent runs: chapter 4's or 5's
        from ``settings`` (``tube`` is for :class:`TubeDPCAgent`)."""
        return cached_design(model, settings)

    @classmethod
    def references(cls, design: Design, x0: np.ndarray,
                   goals: Waypoints | None = None) -> InitialReferences:
        """The initial references from the known start ``x0`` (Algorithm 4.1;
        chapter 4's and 5's agents start towards the equilibrium whatever
        ``goals`` say, as 6.5 does)."""
        return algorithm_4_1_references(design, x0)

    def goal_window(self, k: int, t_s: float) -> tuple[np.ndarray | None, np.ndarray | None]:
        """The goal of step k's problem (control instant ``t_s``) and its
        inputs: (None, None) to regulate to the equilibrium; for chapter 5's
        6.5, the waypoints' goal state at ``t_s`` for every stage, and no
        input goal (the thesis's |uhat|^2)."""
        if self.goals is None:
            return None, None
        return self.goals.goal(t_s, self.index), None

    def qp_start(self, x: np.ndarray) -> np.ndarray:
        """The state the i-DPC problem starts from: the state itself (its
        tube constraint lets xhat(k|k) move around it)."""
        return x

    @property
    def periodic(self) -> bool:
        """Released every tau (else by each measurement)."""
        return self.periodic_offset_s is not None

    @property
    def knows_start(self) -> bool:  # type: ignore[override]
        """Computes from the first job: its state source begins from x(0)."""
        return self.state_source.knows_start

    def ports(self) -> dict[str, Port]:
        """The state source's ports and the neighbours' references (a FIFO)."""
        return {**self.state_source.ports(), self.ref_port: Port(Fifo, _REFERENCES)}

    def reset(self) -> None:
        self.k = 0
        self.x_ref = self.init.x_ref[self.index].copy()
        self.u_ref = self.init.u_ref[self.index].copy()
        self.neighbours = NeighbourReferences(self.design, self.index, self.init)
        self.prev: QPSolution | None = None
        self.stats = AgentStats()
        self._out: list[tuple[str, str, Any]] = []
        self.last_x: np.ndarray | None = None
        self.state_source.reset()

    def attach(self, task: "ControlTask") -> None:
        self.task = task
        self.source = task.source

    def outbox(self) -> list[tuple[str, str, Any]]:
        out, self._out = self._out, []
        return out

    def _record(self, kind: str, **data: Any) -> None:
        if self.task is not None:
            self.task.node.sim.record(kind, self.source, **data)

    def control_instant_s(self, t_s: float) -> float:
        """k tau of the job at ``t_s`` (a periodic agent), else ``t_s``."""
        return t_s - (self.periodic_offset_s or 0.0)

    def compute(self, t_s: float, inputs: Inputs) -> np.ndarray | None:
        for msg in inputs[self.ref_port]:
            self.neighbours.receive(msg["agent"], msg["step"], np.asarray(msg["x"]))
        t_c = self.control_instant_s(t_s)
        x = self.state_source.state(t_c, inputs)
        if x is None:
            self.stats.no_state += 1
            return None
        self.stats.ages_s.append(t_c - self.state_source.sample_s)
        a, N, k = self.agent, self.N, self.k
        window = self.neighbours.window(k, N)
        c = coupling_inputs(self.design, self.index, window)
        goal, u_goal = self.goal_window(k, t_c)
        sol = self.qp.solve(self.qp_start(x), self.x_ref, self.u_ref, c, goal,
                            None if u_goal is None else u_goal[:N])
        self.stats.solve_times_s.append(sol.solve_time_s)
        fallback = False
        status = sol.status
        if not sol.ok:
            self.stats.qp_failures += 1
            self.stats.reasons[sol.status] = self.stats.reasons.get(sol.status, 0) + 1
            sol = self._candidate(c) if self.prev is not None else \
                self._candidate_from_references(c)
            fallback = True
            self.stats.fallbacks += 1
        u = sol.u_plan[0] + a.K @ (x - sol.x_hat0)  # (4.12) / (5.7)
        self._record(
            "qp",
            step=k,
            # (a fallback: the QP's own status, then what replaced its plan)
            status=status if not fallback else f"{status}->{sol.status}",
            iterations=sol.iterations,
            solve_time_s=sol.solve_time_s,
            cost=sol.cost,
            fallback=fallback,
        )
        # the instant the state x describes: the control instant k tau (a
        # periodic agent) or the sample time of the measurement (chapter 4's DPC)
        state_time_s = t_c if self.periodic else inputs.measurement().sample_time_s
        self._record(
            "plan",
            step=k,
            state_time_s=state_time_s,
            x=x.tolist(),
            x_hat=sol.x_hat0.tolist(),
            u_hat=sol.u_plan[0].tolist(),
            x_ref=self.x_ref[0].tolist(),
            x_plan=sol.x_plan[:, self._positions].tolist(),
            x_ref_plan=self.x_ref[:, self._positions].tolist(),
        )
        # the reference trajectories move one step (4.4)
        x_new = sol.x_plan[N]
        # (concatenate, not vstack: the same rows without vstack's atleast_2d calls)
        self.x_ref = np.concatenate((self.x_ref[1:], x_new[None]))
        # the shifted plan's next input: K_aux about the goal at k + N, plus
        # the input that holds the goal there (GoalPath), 0 at the equilibrium
        goal_N = None if goal is None else (goal if goal.ndim == 1 else goal[N])
        tail = a.K @ (x_new if goal_N is None else x_new - goal_N)
        if u_goal is not None:
            tail = tail + u_goal[N]
        self.u_ref = np.concatenate((self.u_ref[1:], tail[None]))
        self._out = [
            (node_name, self.ref_port, {"agent": self.index, "step": k + N, "x": x_new.tolist()})
            for node_name in self.peers.values()
        ]
        self.prev = sol
        self.last_x = x
        self.k += 1
        self.stats.steps += 1
        return u

    def _candidate(self, c: np.ndarray) -> QPSolution:
        """The standard candidate: the previous plan shifted, with the tail
        input the previous step appended to the references (K_aux about the
        goal, 4.4)."""
        p = self.prev
        assert p is not None   # only called after a first plan
        u = np.vstack([p.u_plan[1:], self.u_ref[-1]])
        z = self.qp.plan_from(p.x_plan[1], u, c)
        return self.qp.unpack(z, False, "candidate", 0, 0.0)

    def _candidate_from_references(self, c: np.ndarray) -> QPSolution:
        z = self.qp.plan_from(self.x_ref[0], self.u_ref, c)
        return self.qp.unpack(z, False, "reference", 0, 0.0)


@controller_registry.register("robust_dpc")
class RobustDPCAgent(DPCAgent):
    """Agent ``index`` of robust networked DPC (chapter 5), with a robust
    design: released every tau at ``k tau + periodic_offset_s``, it predicts
    its state at k tau from the newest (delayed, noisy) position and the known
    velocities by :class:`DelayCompensation` (5.2) and solves (5.11)-(5.12).

    Parameters
    ----------
    design, init, index, peers, ref_port, goals :
        As :class:`DPCAgent`.
    state_source : StateSource, optional
        A clocked source; default :class:`DelayCompensation` about ``origin``
        with velocities every ``velocity_period_s``, by ``rule``.
    periodic_offset_s : float
        The release offset after each k tau (required: robust DPC is periodic).
    """

    def __init__(
        self,
        design: Design,
        init: InitialReferences,
        index: int,
        peers: dict[int, str] | None = None,
        state_source: StateSource | None = None,
        ref_port: str = "refs",
        periodic_offset_s: float | None = None,
        goals: Waypoints | None = None,
        *,
        origin: Any = None,
        velocity_period_s: float | None = None,
        rule: str = "trapezoid",
    ) -> None:
        if periodic_offset_s is None:
            raise ConfigurationError(f"robust DPC agent {index + 1} is periodic: "
                                     "give periodic_offset_s")
        self.check_design(design, goals)
        if state_source is None:
            if origin is None or velocity_period_s is None:
                raise ConfigurationError("robust DPC's default state source needs the "
                                         "agent's origin and the velocities' period")
            state_source = self.state_source_for(design.model.layout, origin, full_state=False,
                                                 velocity_period_s=velocity_period_s,
                                                 rule=rule, design=design)
        if not state_source.clocked:
            raise ConfigurationError(f"robust DPC agent {index + 1} predicts its state at the "
                                     f"control instant: {type(state_source).__name__} is not "
                                     "a clocked state source")
        super().__init__(design, init, index, peers, state_source, ref_port,
                         periodic_offset_s, goals)

    @classmethod
    def check_design(cls, design: Design, goals: Waypoints | None) -> None:
        """Refuse a design (or goals) this kind of agent cannot run (default: none)."""

    @classmethod
    def state_source_for(cls, layout: AgentLayout, origin: Any, *, full_state: bool,
                         velocity_period_s: float, rule: str = "trapezoid",
                         design: Design | None = None, start: Any = None) -> StateSource:
        """Always the predictor (5.2): chapter 5 uses positions and the known
        velocities even where the whole state could be measured."""
        return DelayCompensation(layout, origin, velocity_period_s, rule=rule)


@controller_registry.register("tube_dpc")
class TubeDPCAgent(RobustDPCAgent):
    """Agent ``index`` of output-feedback tube DPC (:mod:`dpc.mpc.tube_design`):
    robust networked DPC whose tube bounds the true state at the real noise.

    Released every tau at ``k tau + periodic_offset_s``, it estimates its
    positions by a fixed-gain observer of the delayed measurements
    (:class:`ObserverState`, gain L and age bound from the design), solves
    its i-DPC problem from its own previous prediction xhat(k|k-1) (never
    reset to the measurement) and applies u = uhat + K (xbar - xhat).

    Parameters
    ----------
    design : TubeDesign
    goals : Waypoints, optional
        Path tracking: the agents track the team's :class:`GoalPath` of
        these waypoints (checked against the tightened sets by
        :func:`~dpc.mpc.tube_design.goal_path`).
    (others) :
        As :class:`RobustDPCAgent`.
    """

    @classmethod
    def check_design(cls, design: Design, goals: Waypoints | None) -> None:
        if not isinstance(design, TubeDesign):
            raise ConfigurationError("tube DPC runs a TubeDesign (dpc.mpc.tube_design), "
                                     f"not a {type(design).__name__}")

    @classmethod
    def state_source_for(cls, layout: AgentLayout, origin: Any, *, full_state: bool,
                         velocity_period_s: float, rule: str = "trapezoid",
                         design: Design | None = None, start: Any = None) -> StateSource:
        """The observer with the design's gain and age bound."""
        if not isinstance(design, TubeDesign) or design.tube is None:
            raise ConfigurationError("tube DPC's observer takes its gain from a TubeDesign")
        return ObserverState(layout, origin, velocity_period_s, design.L, design.tube.age_s,
                             rule=rule, start=start)

    @classmethod
    def make_design(cls, model: DistributedModel, settings: Any, tube: TubeSettings) -> Design:
        return cached_design(model, tube, build=tube_design)

    @classmethod
    def references(cls, design: Design, x0: np.ndarray,
                   goals: Waypoints | None = None) -> InitialReferences:
        """The centralised plan of the shortest horizon that reaches the
        origin, or the goal path (``goals``)."""
        assert isinstance(design, TubeDesign)
        memo = design.__dict__.setdefault("_tube_references", {})
        key = (np.asarray(x0, float).tobytes(), id(goals))
        if key not in memo:
            with cache.computing():     # (kept with the design: the same bits for every caller)
                memo[key] = tube_references(design, x0, cls._path(design, goals))
        return copy.deepcopy(memo[key])

    @staticmethod
    def _path(design: Design, goals: Waypoints | None) -> GoalPath | None:
        """The team's goal path of ``goals`` (one per design and waypoints)."""
        if goals is None:
            return None
        assert isinstance(design, TubeDesign)
        # by identity: waypoints hold arrays (no hash); the entry keeps them alive
        memo = design.__dict__.setdefault("_goal_paths", {})
        if id(goals) not in memo:
            with cache.computing():
                memo[id(goals)] = (goals, tube_goal_path(design, goals))
        return memo[id(goals)][1]

    def goal_window(self, k: int, t_s: float) -> tuple[np.ndarray | None, np.ndarray | None]:
        """g_i(k..k+N) and ug_i(k..k+N) of the team's goal path."""
        path = self._path(self.design, self.goals)
        if path is None:
            return None, None
        return path.window(k, self.index, self.N)

    def qp_start(self, x: np.ndarray) -> np.ndarray:
        """xhat(k|k) = xhat(k|k-1): the previous plan's next state, or the
        references' start (the known x(0)) at k = 0."""
        if self.prev is None:
            return self.init.x_ref[self.index][0].copy()
        return self.prev.x_plan[1].copy()
