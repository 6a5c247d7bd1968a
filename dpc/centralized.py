"""The centralised views: the thesis's stacked formulation of all i-DPC
problems (4.8), to check that it equals the per-agent problems, and a
centralised MPC baseline on the full model with the same costs and
constraints (registry name ``centralized_mpc``)."""

from __future__ import annotations

from typing import Any

import clarabel
import numpy as np
from scipy import sparse
from scipy.linalg import block_diag

from netsim import Controller, Measurement, controller_registry

from . import sets
from .design import AgentDesign, Design
from .qp import AgentQP


def _blockdiag_poly(polys: list[sets.HPolytope]) -> tuple[np.ndarray, np.ndarray]:
    return block_diag(*[p.A for p in polys]), np.concatenate([p.b for p in polys])


def stacked_dpc_solve(
    design: Design, horizon: int, x: np.ndarray, x_ref: np.ndarray, u_ref: np.ndarray
) -> tuple[np.ndarray, np.ndarray, float]:
    """Solve all i-DPC problems as the one centralised QP of thesis 4.8.

    With A_D = blkdiag(A_ii), A_ND the off-diagonal blocks and chi =
    [xhat(0); uhat(0..N-1)] (full vectors), xhat = A_chi chi + A_ND_bar xtilde
    (4.17), the cost is the sum of (4.18) and the constraints are the
    products of the agents' sets. Returns (xhat(0), uhat (N, m_total), cost).

    ``x`` (n_total,), ``x_ref`` (N, n_total), ``u_ref`` (N, m_total).
    """
    agents = design.agents
    M = len(agents)
    n, m = 4 * M, 2 * M
    N = horizon
    A_D = block_diag(*[a.A_ii for a in agents])
    B = block_diag(*[a.B_ii for a in agents])
    A_ND = np.zeros((n, n))
    for a in agents:
        for j, Aij in a.A_ij.items():
            A_ND[4 * a.index : 4 * a.index + 4, 4 * j : 4 * j + 4] = Aij
    nv = n + m * N
    # xhat(h) = Phi_h chi + Psi_h xt_flat   (the matrices A_chi and A_ND of 4.8)
    Phi = [np.zeros((n, nv)) for _ in range(N + 1)]
    Psi = [np.zeros((n, n * N)) for _ in range(N + 1)]
    Phi[0][:, :n] = np.eye(n)
    for h in range(1, N + 1):
        Phi[h] = A_D @ Phi[h - 1]
        Phi[h][:, n + m * (h - 1) : n + m * h] += B
        Psi[h] = A_D @ Psi[h - 1]
        Psi[h][:, n * (h - 1) : n * h] += A_ND
    Q = block_diag(*[a.Q0 for a in agents])
    R = block_diag(*[a.R0 for a in agents])
    P = block_diag(*[a.P0 for a in agents])
    xt = np.asarray(x_ref, float).reshape(-1)
    H = np.zeros((nv, nv))
    f = np.zeros(nv)
    const = 0.0
    for h in range(N + 1):
        Wt = P if h == N else Q
        H += Phi[h].T @ Wt @ Phi[h]
        off = Psi[h] @ xt
        f += Phi[h].T @ Wt @ off
        const += off @ Wt @ off
    for h in range(N):
        S = np.zeros((m, nv))
        S[:, n + m * h : n + m * (h + 1)] = np.eye(m)
        H += S.T @ R @ S
    rows, rhs = [], []
    Tz, cz = _blockdiag_poly([a.Z for a in agents])
    rows.append(-Tz @ Phi[0])
    rhs.append(cz - Tz @ x)
    TE, cE = _blockdiag_poly([a.E.as_hpolytope() for a in agents])
    TX, cX = _blockdiag_poly([a.X_hat.as_hpolytope() for a in agents])
    TU, cU = _blockdiag_poly([a.U for a in agents])
    TUh, cUh = _blockdiag_poly([a.U_hat.as_hpolytope() for a in agents])
    Tf, cf = _blockdiag_poly([a.X_f for a in agents])
    for h in range(N):
        S = np.zeros((m, nv))
        S[:, n + m * h : n + m * (h + 1)] = np.eye(m)
        off = Psi[h] @ xt
        rows += [TE @ Phi[h], TU @ S, TUh @ S, TX @ Phi[h]]
        rhs += [cE + TE @ (xt[n * h : n * (h + 1)] - off), cU + TU @ u_ref[h], cUh, cX - TX @ off]
    rows.append(Tf @ Phi[N])
    rhs.append(cf - Tf @ (Psi[N] @ xt))
    G = np.vstack(rows)
    g = np.concatenate(rhs)
    settings = clarabel.DefaultSettings()
    settings.verbose = False
    settings.tol_gap_abs = settings.tol_gap_rel = settings.tol_feas = 1e-10
    solver = clarabel.DefaultSolver(
        sparse.triu(sparse.csc_matrix(2 * H), format="csc"),
        2 * f,
        sparse.csc_matrix(G),
        g,
        [clarabel.NonnegativeConeT(len(g))],
        settings,
    )
    sol = solver.solve()
    if "Solved" not in str(sol.status):
        raise RuntimeError(f"stacked DPC QP: {sol.status}")
    chi = np.asarray(sol.x)
    return chi[:n], chi[n:].reshape(N, m), float(chi @ H @ chi + 2 * f @ chi + const)


def centralized_agent(design: Design) -> AgentDesign:
    """The whole system as one 'agent': full model, no tube (xhat(0) = x),
    the original bounds X and U, and the product of the terminal sets."""
    agents = design.agents
    M = len(agents)
    n, m = 4 * M, 2 * M
    big = 1e6
    Xf_A, Xf_b = _blockdiag_poly([a.X_f for a in agents])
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

    def __init__(self, design: Design, horizon: int) -> None:
        from .controllers import AgentStats

        self.design = design
        self.N = horizon
        self.agent = centralized_agent(design)
        self.qp = AgentQP(self.agent, horizon)
        self.stats = AgentStats()
        self.task: Any = None
        self.source = "central"

    @property
    def failures(self) -> int:
        return self.stats.qp_failures

    @property
    def solve_times_s(self) -> list[float]:
        return self.stats.solve_times_s

    def attach(self, task: Any) -> None:
        self.task = task
        self.source = task.task.source

    def compute(self, t_s: float, measurement: Measurement) -> np.ndarray:
        x = np.asarray(measurement.value, float)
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
