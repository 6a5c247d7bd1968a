"""The centralised MPC baseline (registry name ``centralized_mpc``): the
whole system as one agent, with DPC's costs (4.14), bounds (4.3) and the
product of its terminal sets, but no tubes; it measures the whole state."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np
from scipy.linalg import block_diag

from netsim import Controller, Inputs, controller_registry

from . import sets
from .agent import AgentStats
from .design import AgentDesign, Design, cached_design
from .model import DistributedModel
from .qp import AgentQP

if TYPE_CHECKING:
    from netsim import ControlTask


def centralized_agent(design: Design) -> AgentDesign:
    """The whole system as one 'agent': full model, no tube (xhat(0) = x),
    the original bounds X and U, and the product of the terminal sets."""
    agents = design.agents
    M = len(agents)
    n, m = sum(design.model.state_sizes), sum(design.model.input_sizes)
    big = 1e6   # no tube and no calE: a box far beyond every bound
    Xf_A, Xf_b = sets.block_diagonal([a.X_f for a in agents])
    st = design.settings
    return AgentDesign(
        index=-1,
        A_ii=design.A,
        B_ii=design.B,
        A_ij={},
        K=design.kaux.K,
        F_ii=design.kaux.F,
        P0=block_diag(*[a.P0 for a in agents]),
        Q0=block_diag(*[a.Q0 for a in agents]),
        R0=block_diag(*[a.R0 for a in agents]),
        cal_e=sets.Box.symmetric([big] * n),
        W=sets.Box.symmetric([0.0] * n),
        Z=sets.HPolytope(sets.box_directions(n), np.zeros(2 * n)),
        E=sets.Box.symmetric([big] * n),
        U=sets.HPolytope(sets.box_directions(m), np.full(2 * m, big)),
        X=sets.Box.symmetric(np.tile(st.x_max, M)),
        U_bounds=sets.Box.symmetric(np.tile(st.u_max, M)),
        X_hat=sets.Box.symmetric(np.tile(st.x_max, M)),
        U_hat=sets.Box.symmetric(np.tile(st.u_max, M)),
        X_f=sets.HPolytope(Xf_A, Xf_b),
    )


@controller_registry.register("centralized_mpc")
class CentralizedMPC(Controller):
    """Centralised MPC on the full model (3.12) with DPC's costs (4.14),
    bounds (4.3) and the product of its terminal sets; the measurement is
    the whole state."""

    @classmethod
    def make_design(cls, model: DistributedModel, settings: Any, tube: Any) -> Design:
        """The (cached) chapter-4 design whose costs and terminal sets it borrows."""
        return cached_design(model, settings)

    def __init__(self, design: Design, horizon: int) -> None:
        design.require_feasible()
        self.design = design
        self.N = horizon
        self.agent = centralized_agent(design)
        self.qp = AgentQP(self.agent, horizon, backend=design.settings.qp_backend)
        self.stats = AgentStats()
        self.task: ControlTask | None = None
        #: The task's ``node/name`` once attached (its trace records' source).
        self.source = ""

    @property
    def failures(self) -> int:
        return self.stats.qp_failures

    @property
    def solve_times_s(self) -> list[float]:
        return self.stats.solve_times_s

    def attach(self, task: "ControlTask") -> None:
        self.task = task
        self.source = task.source

    def compute(self, t_s: float, inputs: Inputs) -> np.ndarray:
        x = np.asarray(inputs.measurement().value, float)
        n, m, N = self.agent.n, self.agent.m, self.N
        sol = self.qp.solve(x, np.zeros((N, n)), np.zeros((N, m)), np.zeros((N, n)))
        self.stats.steps += 1
        self.stats.solve_times_s.append(sol.solve_time_s)
        if self.task is not None:
            self.task.node.sim.record(
                "qp",
                self.source,
                status=sol.status,
                iterations=sol.iterations,
                solve_time_s=sol.solve_time_s,
                cost=sol.cost,
                fallback=not sol.ok,
            )
        if not sol.ok:
            # no candidate sequence to fall back on: K_aux, as a centralised MPC would
            self.stats.qp_failures += 1
            self.stats.fallbacks += 1
            self.stats.reasons[sol.status] = self.stats.reasons.get(sol.status, 0) + 1
            return self.design.kaux.K @ x
        if self.task is not None:
            self.task.node.sim.record("plan", self.source, x=x.tolist(),
                                      x_plan=sol.x_plan[:, :].tolist())
        return sol.u_plan[0]
