"""The i-DPC quadratic program (thesis (4.5)-(4.11), (5.11)-(5.12)), built
once per agent and re-solved each step with Clarabel's data update.

Decision variables chi = [xhat(k|k), uhat(k..k+N-1|k)]. The nominal model
(4.2) is condensed: xhat(k+h) = Phi_h chi + psi_h, where psi_h collects the
neighbours' known reference states, c(l) = sum_j A_ij xtilde_j(k+l). Then the
cost (4.14)/(4.18) is chi' H chi + 2 q' chi + const with q linear in c, and
every constraint is G chi <= g0 + Gx x + Gxt xtilde + Gut utilde + Gc c:
only q and b change from step to step, so the solver is built once.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import clarabel
import numpy as np
from scipy import sparse

from .design import AgentDesign


@dataclass
class QPSolution:
    """One solve: status, the plan, and its statistics."""

    ok: bool
    status: str
    x_hat0: np.ndarray
    u_plan: np.ndarray  # (N, m)
    x_plan: np.ndarray  # (N + 1, n)
    cost: float  # full (4.18) cost, constant included
    iterations: int
    solve_time_s: float
    chi: np.ndarray


class AgentQP:
    """The i-DPC problem of one agent with horizon N.

    Parameters
    ----------
    agent : AgentDesign
        Gives A_ii, B_ii, Q0, R0, P0, K and the sets Z, E, U, Xhat, Uhat, X_f.
    horizon : int
    terminal : bool
        Impose (4.11)/(5.12) (Algorithm 4.1 drops it and bounds h = N instead).
    free_first_input : bool
        Drop (4.8) at h = 0 (Algorithm 4.1's first step picks u~(0) itself).
    """

    def __init__(
        self,
        agent: AgentDesign,
        horizon: int,
        terminal: bool = True,
        tol: float = 1e-9,
        free_first_input: bool = False,
    ) -> None:
        if agent.Z is None or agent.E is None or agent.U is None or agent.X_f is None:
            raise ValueError(
                f"agent {agent.index + 1}: its design has empty sets; see the design report"
            )
        self.agent = agent
        self.N = N = horizon
        n, m = agent.n, agent.m
        self.n, self.m = n, m
        nv = n + m * N
        self.nv = nv
        A, B = agent.A_ii, agent.B_ii
        # Phi_h (n x nv) and Gamma_h (n x nN): xhat_h = Phi_h chi + Gamma_h c
        Phi = np.zeros((N + 1, n, nv))
        Gam = np.zeros((N + 1, n, n * N))
        Phi[0, :, :n] = np.eye(n)
        for h in range(1, N + 1):
            Phi[h] = A @ Phi[h - 1]
            Phi[h, :, n + m * (h - 1) : n + m * h] += B
            Gam[h] = A @ Gam[h - 1]
            Gam[h, :, n * (h - 1) : n * h] += np.eye(n)
        self._Phi, self._Gam = Phi, Gam
        Sel_u = np.zeros((N, m, nv))
        for h in range(N):
            Sel_u[h, :, n + m * h : n + m * (h + 1)] = np.eye(m)
        # cost: sum_{h<N} |xhat_h|_Q^2 + |uhat_h|_R^2 + |xhat_N|_P^2
        H = np.zeros((nv, nv))
        Mq = np.zeros((nv, n * N))
        Mc = np.zeros((n * N, n * N))
        for h in range(N + 1):
            W = agent.P0 if h == N else agent.Q0
            H += Phi[h].T @ W @ Phi[h]
            Mq += Phi[h].T @ W @ Gam[h]
            Mc += Gam[h].T @ W @ Gam[h]
        for h in range(N):
            H += Sel_u[h].T @ agent.R0 @ Sel_u[h]
        self.H, self._Mq, self._Mc = H, Mq, Mc
        # constraints G chi <= g0 + Gx x + Gxt xt + Gut ut + Gc c
        rows_G, g0, Gx, Gxt, Gut, Gc = [], [], [], [], [], []
        nxt, nut, nc = n * N, m * N, n * N

        def add(G_rows, const, gx=None, gxt=None, gut=None, gc=None):
            r = G_rows.shape[0]
            rows_G.append(G_rows)
            g0.append(const)
            Gx.append(np.zeros((r, n)) if gx is None else gx)
            Gxt.append(np.zeros((r, nxt)) if gxt is None else gxt)
            Gut.append(np.zeros((r, nut)) if gut is None else gut)
            Gc.append(np.zeros((r, nc)) if gc is None else gc)

        Tz, cz = agent.Z.A, agent.Z.b
        # (4.6)/(5.11): x - xhat0 in Z  ->  -Tz xhat0 <= cz - Tz x
        add(-Tz @ Phi[0], cz, gx=-Tz)
        Ebox = agent.E.as_hpolytope()
        Xbox = agent.X_hat.as_hpolytope()
        Ubox = agent.U_hat.as_hpolytope()
        Upoly = agent.U
        last = N + (0 if terminal else 1)
        for h in range(N):
            sel_xt = np.zeros((n, nxt))
            sel_xt[:, n * h : n * (h + 1)] = np.eye(n)
            sel_ut = np.zeros((m, nut))
            sel_ut[:, m * h : m * (h + 1)] = np.eye(m)
            # (4.7): xhat_h - xt_h in E
            add(Ebox.A @ Phi[h], Ebox.b, gxt=Ebox.A @ sel_xt, gc=-Ebox.A @ Gam[h])
            # (4.8): uhat_h - ut_h in U
            if not (free_first_input and h == 0):
                add(Upoly.A @ Sel_u[h], Upoly.b, gut=Upoly.A @ sel_ut)
            # (4.10): uhat_h in Uhat
            add(Ubox.A @ Sel_u[h], Ubox.b)
        for h in range(last):
            # (4.9): xhat_h in Xhat (h = 0..N-1, and h = N without terminal set)
            add(Xbox.A @ Phi[h], Xbox.b, gc=-Xbox.A @ Gam[h])
        if terminal:
            Tf, cf = agent.X_f.A, agent.X_f.b
            add(Tf @ Phi[N], cf, gc=-Tf @ Gam[N])  # (4.11)
        self.G = np.vstack(rows_G)
        self._g0 = np.concatenate(g0)
        self._Gx, self._Gxt = np.vstack(Gx), np.vstack(Gxt)
        self._Gut, self._Gc = np.vstack(Gut), np.vstack(Gc)
        self.n_constraints = self.G.shape[0]
        settings = clarabel.DefaultSettings()
        settings.verbose = False
        settings.presolve_enable = False  # required for data updates
        settings.tol_gap_abs = settings.tol_gap_rel = tol
        settings.tol_feas = tol
        self._P_csc = sparse.triu(sparse.csc_matrix(2 * H), format="csc")
        self._A_csc = sparse.csc_matrix(self.G)
        self._solver = clarabel.DefaultSolver(
            self._P_csc,
            np.zeros(nv),
            self._A_csc,
            self._g0.copy(),
            [clarabel.NonnegativeConeT(self.n_constraints)],
            settings,
        )

    # -- data of one step ------------------------------------------------------
    def data(
        self, x: np.ndarray, x_ref: np.ndarray, u_ref: np.ndarray, coupling: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, float]:
        """(q, b, const) of the step: linear cost (chi' H chi + 2 q' chi), the
        constraint right-hand side, and the cost's constant."""
        c = np.asarray(coupling, float).reshape(-1)
        q = self._Mq @ c
        b = (
            self._g0
            + self._Gx @ x
            + self._Gxt @ np.asarray(x_ref).reshape(-1)
            + self._Gut @ np.asarray(u_ref).reshape(-1)
            + self._Gc @ c
        )
        return q, b, float(c @ self._Mc @ c)

    def solve(
        self, x: np.ndarray, x_ref: np.ndarray, u_ref: np.ndarray, coupling: np.ndarray
    ) -> QPSolution:
        """Solve for measured (or predicted) state ``x``, own reference
        trajectories ``x_ref`` (N, n) and ``u_ref`` (N, m), and coupling inputs
        ``coupling`` (N, n) = sum_j A_ij xtilde_j(k + h)."""
        q, b, const = self.data(x, x_ref, u_ref, coupling)
        t0 = time.perf_counter()
        self._solver.update(q=2 * q, b=b)
        sol = self._solver.solve()
        dt = time.perf_counter() - t0
        status = str(sol.status).split(".")[-1]
        ok = status in ("Solved", "AlmostSolved")
        chi = np.asarray(sol.x)
        return self.unpack(chi, ok, status, const, int(sol.iterations), dt, coupling)

    def unpack(
        self,
        chi: np.ndarray,
        ok: bool,
        status: str,
        const: float,
        iterations: int,
        solve_time_s: float,
        coupling: np.ndarray,
    ) -> QPSolution:
        n, m, N = self.n, self.m, self.N
        c = np.asarray(coupling, float).reshape(-1)
        x_plan = np.array([self._Phi[h] @ chi + self._Gam[h] @ c for h in range(N + 1)])
        cost = float(chi @ self.H @ chi + 2 * (self._Mq @ c) @ chi + const)
        return QPSolution(
            ok,
            status,
            chi[:n].copy(),
            chi[n:].reshape(N, m),
            x_plan,
            cost,
            iterations,
            solve_time_s,
            chi,
        )

    def cost_of(self, chi: np.ndarray, coupling: np.ndarray) -> float:
        c = np.asarray(coupling, float).reshape(-1)
        q = self._Mq @ c
        return float(chi @ self.H @ chi + 2 * q @ chi + c @ self._Mc @ c)

    def max_violation(self, chi: np.ndarray, b: np.ndarray) -> float:
        return float(np.max(self.G @ chi - b))
