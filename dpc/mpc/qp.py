"""The i-DPC quadratic program (thesis (4.5)-(4.11), (5.11)-(5.12)), built
once per agent and re-solved each step by a QP backend
(:mod:`dpc.mpc.qp_backends`: DAQP on the condensed problem by default,
Clarabel on the sparse one).

The problem is posed sparse (the ``daqp`` backend condenses it): the variables are the nominal
states and inputs z = [xhat(k..k+N), uhat(k..k+N-1)], the nominal model (4.2)
enters as equalities xhat(h+1) - A_ii xhat(h) - B_ii uhat(h) = c(h) with the
neighbours' known references c(h) = sum_j A_ij xtilde_j(k+h), and every set
constraint touches one stage. The cost (4.14)/(4.18) has no linear term, so
from step to step only the right-hand side b changes (the state, the own
references and the coupling), and a goal's linear term: the backend is
built once and updated, never rebuilt.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from scipy import sparse

from netsim import ConfigurationError, NetsimError

from .design import AgentDesign
from .qp_backends import DEFAULT_QP_BACKEND, QPBackend, SparseMatVec, qp_backend_registry


class QPError(NetsimError, RuntimeError):
    """A QP that must solve did not (a check, not a control step: an agent's
    failed step falls back on its candidate instead)."""


@dataclass
class QPSolution:
    """One solve: status, the plan, and its statistics."""

    ok: bool
    status: str
    x_hat0: np.ndarray
    u_plan: np.ndarray  # (N, m)
    x_plan: np.ndarray  # (N + 1, n)
    cost: float  # the (4.18) cost of the plan
    iterations: int
    solve_time_s: float
    z: np.ndarray


class Relaxation(NamedTuple):
    """One constraint that :meth:`AgentQP.least_relaxation` moves."""

    name: str       #: equation, stage and coordinate or facet, with its bound
    amount: float   #: how far the row (scaled to a unit normal) is let out; NaN: unknown
    row: int        #: its index among the inequality rows (b after the equalities)


class _Triplets:
    """A sparse matrix's nonzeros gathered block by block (each block's rows
    and columns offset), made into a CSC matrix by one conversion. The QP's
    blocks never overlap, so this gives the matrix that setting each block
    in a ``lil_matrix`` and stacking them gave, with the same arrays
    (``test_qp_backends``), several times faster: an agent's QP is built
    for every run, and for every agent of it."""

    def __init__(self) -> None:
        self.rows: list[np.ndarray] = []
        self.cols: list[np.ndarray] = []
        self.vals: list[np.ndarray] = []
        #: The rows the blocks so far span (where the next block below them starts).
        self.n_rows = 0

    def block(self, row: int, col: int, block: np.ndarray) -> None:
        """Put ``block``'s nonzeros at ``(row, col)``."""
        r, c = np.nonzero(block)
        self.rows.append(r + row)
        self.cols.append(c + col)
        self.vals.append(block[r, c])
        self.n_rows = max(self.n_rows, row + block.shape[0])

    def csc(self, shape: tuple[int, int]) -> sparse.csc_matrix:
        if not self.vals:
            return sparse.csc_matrix(shape)
        return sparse.csc_matrix((np.concatenate(self.vals), (np.concatenate(self.rows),
                                                             np.concatenate(self.cols))),
                                 shape=shape)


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
    tol : float
        The solver's tolerance (Clarabel's gap and feasibility, DAQP's primal).
    backend : str or QPBackend class
        The solver, by :data:`~dpc.mpc.qp_backends.qp_backend_registry` name
        (the design's ``qp_backend`` setting): ``daqp`` (default) or ``clarabel``.
    """

    def __init__(self, agent: AgentDesign, horizon: int, terminal: bool = True,
                 tol: float = 1e-8, free_first_input: bool = False,
                 backend: str | type[QPBackend] = DEFAULT_QP_BACKEND) -> None:
        if agent.Z is None or agent.E is None or agent.U is None or agent.X_f is None:
            raise ConfigurationError(
                f"agent {agent.index + 1}: its design has empty sets; see the design report")
        self.agent = agent
        self.N = N = horizon
        self.terminal, self.free_first_input = terminal, free_first_input
        n, m = agent.n, agent.m
        self.n, self.m = n, m
        nx, nu = n * (N + 1), m * N
        self.nz = nz = nx + nu
        A, B = agent.A_ii, agent.B_ii

        def xs(h: int) -> slice:
            return slice(n * h, n * (h + 1))

        def us(h: int) -> slice:
            return slice(nx + m * h, nx + m * (h + 1))

        self._xs, self._us = xs, us
        # cost: sum_{h<N} |xhat_h|_Q^2 + |uhat_h|_R^2 + |xhat_N|_P^2
        H = sparse.block_diag([agent.Q0] * N + [agent.P0] + [agent.R0] * N, format="csc")
        self.H = H
        self._H_times = SparseMatVec(H)
        # equalities (ZeroCone): xhat_{h+1} - A xhat_h - B uhat_h = c_h
        Aeq = _Triplets()
        for h in range(N):
            Aeq.block(n * h, n * (h + 1), np.eye(n))
            Aeq.block(n * h, n * h, -A)
            Aeq.block(n * h, nx + m * h, -B)
        # inequalities: rows acting on one stage, rhs = const + linear in data
        rows = _Triplets()
        self._rhs_parts: list[tuple[str, int, np.ndarray, np.ndarray]] = []

        # (equation, stage, rows) of every block of inequality rows, in order:
        # what least_relaxation names
        self._blocks: list[tuple[str, int, int]] = []

        def add(block: np.ndarray, where: slice, const: np.ndarray, kind: str = "", h: int = 0,
                gain: np.ndarray | None = None, eq: str = "") -> None:
            rows.block(rows.n_rows, where.start, block)     # (below the rows so far)
            self._rhs_parts.append((kind, h, const, gain if gain is not None else np.zeros(0)))
            self._blocks.append((eq, h, block.shape[0]))

        Tz, cz = agent.Z.A, agent.Z.b
        add(-Tz, xs(0), cz, "x", 0, -Tz, eq="(4.6) x - xhat(0) in Z")
        # (4.7) and (4.9) are both boxes on xhat_h: one box, their intersection,
        # whose bounds move with the reference (half the rows of two boxes)
        self._E_lo, self._E_hi = agent.E.lower, agent.E.upper
        self._X_lo, self._X_hi = agent.X_hat.lower, agent.X_hat.upper
        eye = np.eye(n)
        box_rows = np.vstack([eye, -eye])
        Ubox = agent.U_hat.as_hpolytope()
        Upoly = agent.U
        for h in range(N):
            add(box_rows, xs(h), np.zeros(2 * n), "xbox", h, eq="xbox")  # (4.7) and (4.9)
            if not (free_first_input and h == 0):
                add(Upoly.A, us(h), Upoly.b, "ut", h, Upoly.A,
                    eq="(4.8) uhat - u~ in U")  # (4.8)
            add(Ubox.A, us(h), Ubox.b, h=h, eq="(4.10) uhat in Uhat")  # (4.10)
        if not terminal:
            add(agent.X_hat.as_hpolytope().A, xs(N), agent.X_hat.as_hpolytope().b, h=N,
                eq="(4.9) xhat in Xhat")  # (4.9), h = N
        if terminal:
            add(agent.X_f.A, xs(N), agent.X_f.b, h=N, eq="(4.11) xhat in X_f")  # (4.11)
        # fast right-hand side for the standard problem (see rhs)
        self._fast = terminal and not free_first_input
        self._Tz, self._cz = Tz, cz
        self._U_A, self._U_b = Upoly.A, Upoly.b
        self._U_AT = np.ascontiguousarray(Upoly.A.T)
        self._Uh_b = Ubox.b
        self._stage_rows = 2 * n + len(Upoly.b) + len(Ubox.b)
        self._cf = agent.X_f.b
        G = rows.csc((rows.n_rows, nz))
        self.n_eq = n * N
        self.n_ineq = G.shape[0]
        if self._fast:
            # rhs's layout, and the parts of b that never change: U's and Uhat's
            # bounds per stage and the terminal set's (rhs adds the rest)
            ne, nu = self.n_eq, len(Upoly.b)
            s0 = ne + len(cz)
            s1 = s0 + N * self._stage_rows
            self._rhs_at = (ne, s0, s1, nu)
            template = np.zeros(self.n_eq + self.n_ineq)
            stage = template[s0:s1].reshape(N, self._stage_rows)
            stage[:, 2 * n:2 * n + nu] = Upoly.b
            stage[:, 2 * n + nu:] = Ubox.b
            template[s1:] = agent.X_f.b
            self._b_template = template
            # rhs's box rows: a buffer, and the bounds as [hi, -lo]
            self._box = np.empty((N, 2 * n))
            self._E_box = np.concatenate([self._E_hi, -self._E_lo])
            self._X_box = np.concatenate([self._X_hi, -self._X_lo])
        self.n_constraints = self.n_eq + self.n_ineq
        self._G = G
        self._Aeq = Aeq.csc((n * N, nz))
        self.A_all = sparse.vstack([self._Aeq, G], format="csc")
        cls = qp_backend_registry.resolve(backend)
        #: The backend's registry name (its class name if it has none).
        self.backend_name: str = getattr(cls, "registry_name", cls.__qualname__)
        self._backend = cls(qp=self, tol=tol)

    # -- data of one step ------------------------------------------------------
    def rhs(self, x: np.ndarray, x_ref: np.ndarray, u_ref: np.ndarray,
            coupling: np.ndarray) -> np.ndarray:
        """The right-hand side b = [c(0..N-1); inequality bounds] of the step."""
        if self._fast:
            # every stage has the same rows [box, U, Uhat]: one array operation
            # each, written in place into a copy of the constant parts (this
            # runs at every step of every agent)
            n = self.n
            ne, s0, s1, nu = self._rhs_at
            b = self._b_template.copy()
            b[:ne] = np.asarray(coupling, float).reshape(-1)
            b[ne:s0] = self._cz - self._Tz @ x
            stage = b[s0:s1].reshape(self.N, self._stage_rows)
            # the box rows [hi, -lo] of each stage in three operations on one
            # buffer: hi = min(x_ref + E_hi, X_hi) and -lo = -max(x_ref + E_lo,
            # X_lo) = min(-x_ref - E_lo, -X_lo), the same floats (negation is
            # exact, and rounding symmetric in sign)
            box = self._box
            box[:, :n] = x_ref
            np.negative(x_ref, out=box[:, n:])
            np.add(box, self._E_box, out=box)
            np.minimum(box, self._X_box, out=stage[:, :2 * n])
            # U's bounds are there: b_U + A_U u~ is the same sum as A_U u~ + b_U
            stage[:, 2 * n:2 * n + nu] += u_ref @ self._U_AT
            return b
        parts = [np.asarray(coupling, float).reshape(-1)]
        for kind, h, const, gain in self._rhs_parts:
            if kind == "xbox":
                hi = np.minimum(self._E_hi + x_ref[h], self._X_hi)
                lo = np.maximum(self._E_lo + x_ref[h], self._X_lo)
                parts.append(np.concatenate([hi, -lo]))
            elif kind == "x":
                parts.append(const + gain @ x)
            elif kind == "ut":
                parts.append(const + gain @ u_ref[h])
            else:
                parts.append(const)
        return np.concatenate(parts)

    def dense_problem(self, x: np.ndarray, x_ref: np.ndarray, u_ref: np.ndarray,
                      coupling: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray,
                                                     np.ndarray, np.ndarray]:
        """(H, f, A, upper, lower) of min 1/2 z'Hz + f'z, lower <= A z <= upper:
        the same problem for an independent solver."""
        b = self.rhs(x, x_ref, u_ref, coupling)
        lower = np.concatenate([b[:self.n_eq], np.full(self.n_ineq, -1e30)])
        return (2 * self.H.toarray(), np.zeros(self.nz), self.A_all.toarray(), b, lower)

    def solve(self, x: np.ndarray, x_ref: np.ndarray, u_ref: np.ndarray,
              coupling: np.ndarray, goal: np.ndarray | None = None,
              u_goal: np.ndarray | None = None) -> QPSolution:
        """Solve for measured (or predicted) state ``x``, own reference
        trajectories ``x_ref`` (N, n) and ``u_ref`` (N, m), and coupling inputs
        ``coupling`` (N, n) = sum_j A_ij xtilde_j(k + h).

        ``goal`` shifts the costs and the terminal constraint to xhat - goal
        (path tracking, thesis 6.5): one state (n,) for every stage, or one
        per stage (N + 1, n) (a :class:`~dpc.mpc.paths.GoalPath`'s window);
        ``u_goal`` (N, m) shifts the input costs to uhat - u_goal likewise
        (default 0, the thesis's |uhat|^2). Other constraints stay.
        """
        b = self.rhs(x, x_ref, u_ref, coupling)
        t0 = time.perf_counter()
        zg = self._goal_vector(goal, u_goal)
        q = None
        if zg is not None:
            b[-len(self._cf):] += self.agent.X_f.A @ zg[self.n * self.N:self.n * (self.N + 1)]
            q = -2.0 * (self.H @ zg)
        res = self._backend.solve(b, q)
        dt = time.perf_counter() - t0
        out = self.unpack(res.z, res.ok, res.status, res.iterations, dt)
        if zg is not None:
            # report the shifted cost: |z - z_goal|_H^2, not |z|_H^2
            out.cost += float(zg @ (self.H @ zg)) - 2 * float(zg @ (self.H @ out.z))
        return out

    def _goal_vector(self, goal: np.ndarray | None,
                     u_goal: np.ndarray | None) -> np.ndarray | None:
        """z_goal = [goal(0..N), u_goal(0..N-1)], or None without a goal."""
        if goal is None:
            return None
        g = np.asarray(goal, float)
        xg = np.tile(g, self.N + 1) if g.ndim == 1 else g[:self.N + 1].reshape(-1)
        ug = np.zeros(self.m * self.N) if u_goal is None else \
            np.asarray(u_goal, float)[:self.N].reshape(-1)
        return np.concatenate([xg, ug])

    def unpack(self, z: np.ndarray, ok: bool, status: str, iterations: int,
               solve_time_s: float) -> QPSolution:
        n, m, N = self.n, self.m, self.N
        x_plan = z[: n * (N + 1)].reshape(N + 1, n)
        u_plan = z[n * (N + 1):].reshape(N, m)
        return QPSolution(ok, status, x_plan[0].copy(), u_plan.copy(), x_plan.copy(),
                          self.cost_of(z), iterations, solve_time_s, z)

    def cost_of(self, z: np.ndarray) -> float:
        return float(z @ self._H_times(z))

    def plan_from(self, x_hat0: np.ndarray, u_plan: np.ndarray, coupling: np.ndarray) -> np.ndarray:
        """z of the nominal trajectory from ``x_hat0`` under ``u_plan`` (4.2)."""
        A, B = self.agent.A_ii, self.agent.B_ii
        xs = [np.asarray(x_hat0, float)]
        for h in range(self.N):
            xs.append(A @ xs[-1] + B @ u_plan[h] + coupling[h])
        return np.concatenate([np.concatenate(xs), np.asarray(u_plan, float).reshape(-1)])

    def least_relaxation(self, x: np.ndarray, x_ref: np.ndarray, u_ref: np.ndarray,
                         coupling: np.ndarray, state_labels: tuple[str, ...] | None = None,
                         input_labels: tuple[str, ...] | None = None,
                         tol: float = 1e-7) -> list[Relaxation]:
        """Why the step's problem is infeasible: the constraints that the
        least relaxation making it feasible moves, and by how much, largest
        first (empty if it is feasible).

        The relaxation is the elastic LP min sum(s) over s >= 0 with the
        dynamics kept and every inequality row, scaled to a unit normal, let
        out by s: a box row's amount is in its coordinate's unit, a facet's
        is the distance beyond it. Solved with HiGHS (scipy's ``linprog``).
        A row is named by its equation, stage h and coordinate or facet:
        ``(4.9) xhat(2) in Xhat: vx [mm/s] >= -66.67 by 3.1``.
        """
        from scipy.optimize import linprog   # only when a problem has failed

        b = self.rhs(x, x_ref, u_ref, coupling)
        ne, ni, nz = self.n_eq, self.n_ineq, self.nz
        G = self._G
        norms = np.sqrt(np.asarray(G.multiply(G).sum(axis=1)).ravel())
        norms[norms == 0] = 1.0
        Gs = sparse.diags(1.0 / norms) @ G
        bs = b[ne:] / norms
        A_ub = sparse.hstack([Gs, -sparse.eye(ni)], format="csc")
        A_eq = sparse.hstack([self._Aeq, sparse.csc_matrix((ne, ni))], format="csc")
        cost = np.concatenate([np.zeros(nz), np.ones(ni)])
        res = linprog(cost, A_ub=A_ub, b_ub=bs, A_eq=A_eq, b_eq=b[:ne],
                      bounds=[(None, None)] * nz + [(0, None)] * ni, method="highs")
        if res.status != 0:
            # (no amount: the name is the whole story)
            return [Relaxation(f"how far could not be computed: the elastic LP (HiGHS) did not "
                               f"solve, status {res.status}: {res.message.strip()}; the state's "
                               f"largest entry is {float(np.max(np.abs(x))):.3g}",
                               float("nan"), -1)]
        slack = res.x[nz:]
        n, m = self.n, self.m
        states = state_labels or tuple(f"x{k + 1}" for k in range(n))
        inputs = input_labels or tuple(f"u{k + 1}" for k in range(m))
        out: list[Relaxation] = []
        row = 0
        for eq, h, count in self._blocks:
            for r in range(count):
                amount = float(slack[row + r])
                if amount > tol * max(1.0, abs(bs[row + r])):
                    out.append(Relaxation(
                        self._row_name(eq, h, r, b[ne + row + r], states, inputs), amount,
                        row + r))
            row += count
        return sorted(out, key=lambda item: -item.amount)

    def _row_name(self, eq: str, h: int, r: int, bound: float, states: tuple[str, ...],
                  inputs: tuple[str, ...]) -> str:
        """Row ``r`` of block ``eq`` at stage ``h``, for least_relaxation."""
        n = self.n
        if eq == "xbox":
            k, upper = r % n, r < n
            # the box is (4.7)'s x~ + E cut by (4.9)'s Xhat: name the one that binds
            limit = bound if upper else -bound
            from_xhat = np.isclose(limit, (self._X_hi if upper else self._X_lo)[k])
            eq = "(4.9) xhat in Xhat" if from_xhat else "(4.7) xhat - x~ in E"
            return f"{eq} at h = {h}: {states[k]} {'<=' if upper else '>='} {limit:.4g}"
        if eq in ("(4.10) uhat in Uhat", "(4.9) xhat in Xhat"):     # boxes: upper rows first
            labels = inputs if eq.startswith("(4.10)") else states
            k, upper = r % len(labels), r < len(labels)
            return (f"{eq} at h = {h}: {labels[k]} {'<=' if upper else '>='} "
                    f"{bound if upper else -bound:.4g}")
        return f"{eq} at h = {h}: facet {r + 1}"

    def max_violation(self, z: np.ndarray, b: np.ndarray) -> float:
        r = self.A_all @ z - b
        return float(max(np.max(np.abs(r[:self.n_eq])), np.max(r[self.n_eq:], initial=0.0)))
