"""DPC agents as ``netsim`` controllers (registry names ``dpc``,
``robust_dpc``, ``centralized_mpc``).

Each agent runs on its own node: it reads its state (measured, or predicted
from a delayed measurement), solves its i-DPC problem, applies (4.12) /
(5.7), extends its reference trajectory by x~_i(k+N) = xhat_i(k+N|k) and
sends that to its neighbours as a message over the kernel's network.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from netsim import Controller, Measurement, controller_registry
from netsim.core.messages import unwrap

from .design import Design
from .qp import AgentQP, QPSolution
from .references import InitialReferences, NeighbourReferences, coupling_inputs


@dataclass
class AgentStats:
    """Counts of one agent's run."""

    steps: int = 0
    qp_failures: int = 0
    fallbacks: int = 0
    no_state: int = 0
    reasons: dict[str, int] = field(default_factory=dict)
    solve_times_s: list[float] = field(default_factory=list)


class MeasuredState:
    """The agent's state is the measurement as received (chapter 4's DPC,
    which ignores any delay)."""

    def state(
        self, agent: "DPCAgent", t_s: float, measurement: Measurement | None
    ) -> np.ndarray | None:
        return None if measurement is None else np.asarray(measurement.value, float)


class DelayCompensation:
    """The one-step predictor (5.2), generalised to any measurement age.

    Positions come from the newest position measurement (sampled at t_s, with
    noise v); velocities are known (5.1: they are the software's own virtual
    state), read from the mailbox ``velocity_port`` where a telemetry task
    posts them on a grid of ``velocity_period_s``. The predicted position at
    the control instant t_c is p(t_s) plus the integral of the known
    velocity from t_s to t_c: Euler as (5.2) (``rule="euler"``) or the
    trapezoid rule (``"trapezoid"``, default), which is exact for the
    replica's piecewise-linear velocities to second order.

    Parameters
    ----------
    origin : (2,) array
        Equilibrium position of the agent (measurements are absolute).
    step_s : float
        Control period tau; the control instant is k tau (offset excluded).
    """

    def __init__(
        self,
        origin: Any,
        step_s: float,
        velocity_port: str = "vel",
        position_port: str = "meas",
        rule: str = "trapezoid",
        velocity_period_s: float = 0.1,
    ) -> None:
        if rule not in ("euler", "trapezoid"):
            raise ValueError("rule must be 'euler' or 'trapezoid'")
        self.origin = np.asarray(origin, float)
        self.step_s = step_s
        self.velocity_port = velocity_port
        self.position_port = position_port
        self.rule = rule
        self._vel: dict[int, np.ndarray] = {}
        self._vel_period = velocity_period_s
        self._last_pos: Measurement | None = None

    def state(
        self, agent: "DPCAgent", t_s: float, measurement: Measurement | None
    ) -> np.ndarray | None:
        node = agent.task.node
        box = node.mailbox(self.velocity_port)
        while len(box):
            m = unwrap(box.fetch())
            self._store_velocity(m)
        pos_box = node.mailbox(self.position_port)
        newest = None
        while len(pos_box):
            newest = unwrap(pos_box.fetch())
        if newest is not None:
            self._last_pos = newest
        meas = self._last_pos
        if meas is None:
            return None
        h = self._vel_period
        t_c = (
            round(t_s / self.step_s) * self.step_s
            if agent.periodic_offset_s is None
            else t_s - agent.periodic_offset_s
        )
        i0 = int(round(meas.sample_time_s / h))
        i1 = int(round(t_c / h))
        v_now = self._velocity(i1)
        if v_now is None:
            return None
        p = np.asarray(meas.value, float)[:2].copy()
        for i in range(i0, i1):
            va, vb = self._velocity(i), self._velocity(i + 1)
            if va is None or vb is None:
                return None
            p += h * (va if self.rule == "euler" else 0.5 * (va + vb))
        d = p - self.origin
        return np.array([d[0], v_now[0], d[1], v_now[1]])

    def _store_velocity(self, m: Measurement) -> None:
        idx = int(round(m.sample_time_s / self._vel_period))
        self._vel[idx] = np.asarray(m.value, float)
        for old in [k for k in self._vel if k < idx - 200]:
            del self._vel[old]

    def _velocity(self, idx: int) -> np.ndarray | None:
        return self._vel.get(idx)


@controller_registry.register("dpc")
class DPCAgent(Controller):
    """Agent ``index`` of DPC (chapter 4) or, with :class:`DelayCompensation`
    and a robust design, of robust networked DPC (chapter 5).

    Parameters
    ----------
    design : Design
        Must be feasible (raises with the design report's problems otherwise).
    init : InitialReferences
        Algorithm 4.1's output (horizon and initial reference trajectories).
    index : int
    peers : dict
        Neighbour index -> node name that receives this agent's references.
    state_source : MeasuredState or DelayCompensation
    ref_port : str
        Mailbox where neighbours' reference updates arrive.
    """

    def __init__(
        self,
        design: Design,
        init: InitialReferences,
        index: int,
        peers: dict[int, str] | None = None,
        state_source: Any = None,
        ref_port: str = "refs",
        periodic_offset_s: float | None = None,
        goals: Any = None,
    ) -> None:
        design.require_feasible()
        self.design = design
        self.index = index
        self.agent = design.agents[index]
        self.N = init.horizon
        self.init = init
        self.peers = peers or {}
        self.state_source = state_source or MeasuredState()
        self.ref_port = ref_port
        self.periodic_offset_s = periodic_offset_s
        self.goals = goals
        self.qp = AgentQP(self.agent, self.N)
        self.task: Any = None
        self.reset()

    def reset(self) -> None:
        self.k = 0
        self.x_ref = self.init.x_ref[self.index].copy()
        self.u_ref = self.init.u_ref[self.index].copy()
        self.neighbours = NeighbourReferences(self.design, self.index, self.init)
        self.prev: QPSolution | None = None
        self.stats = AgentStats()
        self._out: list[tuple[str, str, Any]] = []
        self.last_x: np.ndarray | None = None

    def attach(self, task: Any) -> None:
        self.task = task
        self.source = task.task.source
        task.node.mailbox(self.ref_port, capacity=1024)

    def outbox(self) -> list[tuple[str, str, Any]]:
        out, self._out = self._out, []
        return out

    def _record(self, kind: str, **data: Any) -> None:
        if self.task is not None:
            self.task.node.sim.record(kind, self.source, **data)

    def compute(self, t_s: float, measurement: Measurement) -> np.ndarray | None:
        node = self.task.node if self.task is not None else None
        if node is not None:
            box = node.mailbox(self.ref_port)
            while len(box):
                msg = unwrap(box.fetch())
                self.neighbours.receive(msg["agent"], msg["step"], np.asarray(msg["x"]))
        x = self.state_source.state(self, t_s, measurement)
        if x is None:
            self.stats.no_state += 1
            return None
        a, N, k = self.agent, self.N, self.k
        window = self.neighbours.window(k, N)
        c = coupling_inputs(self.design, self.index, window)
        goal = None
        if self.goals is not None:
            t_c = t_s - (self.periodic_offset_s or 0.0)
            goal = self.goals.goal(t_c, self.index)
        sol = self.qp.solve(x, self.x_ref, self.u_ref, c, goal)
        self.stats.solve_times_s.append(sol.solve_time_s)
        fallback = False
        if not sol.ok:
            self.stats.qp_failures += 1
            self.stats.reasons[sol.status] = self.stats.reasons.get(sol.status, 0) + 1
            if self.prev is not None:
                sol = self._candidate(c)
                fallback = True
                self.stats.fallbacks += 1
            else:
                sol = self._candidate_from_references(c)
                fallback = True
                self.stats.fallbacks += 1
        u = sol.u_plan[0] + a.K @ (x - sol.x_hat0)  # (4.12) / (5.7)
        self._record(
            "qp",
            step=k,
            status=sol.status if not fallback else f"{sol.status}->candidate",
            iterations=sol.iterations,
            solve_time_s=sol.solve_time_s,
            cost=sol.cost,
            fallback=fallback,
        )
        # the instant the state x describes: the control instant k tau (robust,
        # periodic) or the sample time of the measurement (chapter 4's DPC)
        if self.periodic_offset_s is not None:
            state_time_s = t_s - self.periodic_offset_s
        else:
            state_time_s = getattr(unwrap(measurement), "sample_time_s", t_s)
        self._record(
            "plan",
            step=k,
            state_time_s=state_time_s,
            x=x.tolist(),
            x_hat=sol.x_hat0.tolist(),
            u_hat=sol.u_plan[0].tolist(),
            x_ref=self.x_ref[0].tolist(),
            x_plan=sol.x_plan[:, [0, 2]].tolist(),
            x_ref_plan=self.x_ref[:, [0, 2]].tolist(),
        )
        # the reference trajectories move one step (4.4)
        x_new = sol.x_plan[N]
        self.x_ref = np.vstack([self.x_ref[1:], x_new])
        tail = x_new if goal is None else x_new - goal
        self.u_ref = np.vstack([self.u_ref[1:], a.K @ tail])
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
        """The standard candidate: the previous plan shifted, with the K_aux tail."""
        p = self.prev
        a = self.agent
        u = np.vstack([p.u_plan[1:], a.K @ p.x_plan[self.N]])
        z = self.qp.plan_from(p.x_plan[1], u, c)
        return self.qp.unpack(z, False, "candidate", 0, 0.0)

    def _candidate_from_references(self, c: np.ndarray) -> QPSolution:
        z = self.qp.plan_from(self.x_ref[0], self.u_ref, c)
        return self.qp.unpack(z, False, "reference", 0, 0.0)


controller_registry.register("robust_dpc")(
    type(
        "RobustDPCAgent",
        (DPCAgent,),
        {
            "__doc__": "Robust networked DPC (chapter 5): a DPCAgent with a robust design and "
            ":class:`DelayCompensation` as its state source."
        },
    )
)
