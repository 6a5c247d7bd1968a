"""The solvers behind :class:`~dpc.mpc.qp.AgentQP`, by name
(``qp_backend_registry``; ``setup.design.qp_backend`` in experiment files).

- ``daqp`` (the default): the problem condensed to its free variables
  v = [xhat(k), uhat(k..k+N-1)] (the model's equalities eliminated) and
  solved by DAQP, a dual active-set solver, whose model is built once and
  updated each step; each solve starts from the previous step's working
  set (a hot start). On the 6.4 problems it is about 5x faster than
  Clarabel (docs/dpc.md, ``benchmarks/dpc.py``).
- ``clarabel``: the sparse problem as it is, Clarabel's interior point with
  its data updated in place; the reference the tests compare ``daqp`` with.

Both solve the same problem, min z'Hz + q'z subject to Aeq z = b_eq and
G z <= b_in: the plans agree to 1e-6 on every step of the thesis runs
(``tests/test_qp_backends.py``).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import clarabel
import daqp
import numpy as np
from scipy import sparse
from scipy.sparse import _sparsetools

from netsim.core.registry import Registry


class SparseMatVec:
    """``M @ v`` for a CSR or CSC matrix ``M`` and a float64 vector ``v``:
    scipy's own kernel (``csr_matvec``/``csc_matvec``, what ``M @ v`` calls,
    so the same sums in the same order), without the few microseconds of
    scipy's operator dispatch around it."""

    __slots__ = ("_fn", "_args", "_rows")

    def __init__(self, M: sparse.spmatrix) -> None:
        if M.format not in ("csr", "csc"):
            raise ValueError(f"SparseMatVec takes CSR or CSC, got {M.format}")
        M = M.astype(np.float64)
        self._fn = getattr(_sparsetools, M.format + "_matvec")
        self._args = (M.shape[0], M.shape[1], M.indptr, M.indices, M.data)
        self._rows = M.shape[0]

    def __call__(self, v: np.ndarray) -> np.ndarray:
        out = np.zeros(self._rows)
        self._fn(*self._args, np.ascontiguousarray(v, np.float64), out)
        return out

if TYPE_CHECKING:
    from .qp import AgentQP

#: The backend a design uses unless its settings name another.
DEFAULT_QP_BACKEND = "daqp"


@dataclass
class BackendResult:
    """What a backend returns: the whole sparse vector z and the verdict."""

    z: np.ndarray
    ok: bool
    status: str
    iterations: int


class QPBackend:
    """One solver of one :class:`~dpc.mpc.qp.AgentQP`'s problem, step after step.

    Contract:

    1. it is built once from the problem's data (``qp.H``, ``qp._Aeq``,
       ``qp._G``, ``qp.n_eq``, ``qp.nz``), before the first solve, and keeps
       whatever it can between solves (factorisations, working sets);
    2. :meth:`solve` ``(b, q)`` minimises z'Hz + q'z subject to
       ``Aeq z = b[:n_eq]`` and ``G z <= b[n_eq:]``, and returns z in the
       sparse problem's variables [xhat(k..k+N), uhat(k..k+N-1)];
    3. a problem it cannot solve is ``ok = False`` with the reason in
       ``status``, in Clarabel's status names where the meaning is the same
       (``PrimalInfeasible``, ``MaxIterations``, ...): never a silent
       fallback, never another solver's answer;
    4. a solve may start from the previous one, but its optimum does not
       depend on it beyond the solver's tolerance ``tol``.
    """

    def __init__(self, qp: "AgentQP", tol: float) -> None:
        self.qp = qp
        self.tol = tol

    def solve(self, b: np.ndarray, q: np.ndarray | None) -> BackendResult:
        """Solve with right-hand side ``b`` and linear cost ``q`` (None: 0)."""
        raise NotImplementedError


qp_backend_registry: Registry[QPBackend] = Registry("QP backend", QPBackend)


@qp_backend_registry.register("clarabel")
class ClarabelQP(QPBackend):
    """The sparse problem on Clarabel, built once (presolve off) and updated
    in place: only ``b`` (and ``q`` with a goal) changes from step to step."""

    def __init__(self, qp: "AgentQP", tol: float) -> None:
        super().__init__(qp, tol)
        settings = clarabel.DefaultSettings()
        settings.verbose = False
        settings.presolve_enable = False  # required for data updates
        settings.tol_gap_abs = settings.tol_gap_rel = tol
        settings.tol_feas = tol
        # the data are well scaled (mm, mm/s, mN): equilibration and iterative
        # refinement only cost time (every QP is cross-checked with DAQP in the tests)
        settings.equilibrate_enable = False
        settings.iterative_refinement_enable = False
        cones = [clarabel.ZeroConeT(qp.n_eq), clarabel.NonnegativeConeT(qp.n_ineq)]
        self._solver = clarabel.DefaultSolver(sparse.triu(2 * qp.H, format="csc"),
                                              np.zeros(qp.nz), qp.A_all,
                                              np.zeros(qp.n_constraints), cones, settings)
        self._has_q = False

    def solve(self, b: np.ndarray, q: np.ndarray | None) -> BackendResult:
        if q is None and not self._has_q:
            self._solver.update(b=b)
        else:
            self._solver.update(q=np.zeros(self.qp.nz) if q is None else q, b=b)
            self._has_q = q is not None
        sol = self._solver.solve()
        status = str(sol.status).split(".")[-1]
        return BackendResult(np.asarray(sol.x), status in ("Solved", "AlmostSolved"), status,
                             int(sol.iterations))


#: DAQP's exit flags, as Clarabel's status names where they mean the same.
_DAQP_STATUS = {1: "Solved", 2: "Solved", -1: "PrimalInfeasible", -2: "Cycling",
                -3: "DualInfeasible", -4: "MaxIterations", -5: "NonConvex",
                -6: "OverdeterminedWorkingSet"}


@qp_backend_registry.register("daqp")
class DaqpQP(QPBackend):
    """The condensed problem on DAQP.

    With v = [xhat(k), uhat(k..k+N-1)] and the coupling c, the model (4.2)
    gives z = S v + T c; the cost becomes 1/2 v' Hc v + f'v with
    Hc = 2 S'HS and f = S'(2 H T c + q), the inequalities G S v <= b_in - G T c.
    Hc and G S do not change from step to step (DAQP factorises them once);
    f and the bounds do, at the cost of two matrix-vector products.
    """

    def __init__(self, qp: "AgentQP", tol: float) -> None:
        super().__init__(qp, tol)
        n, m, N = qp.n, qp.m, qp.N
        A, B = qp.agent.A_ii, qp.agent.B_ii
        nx, nv = n * (N + 1), n + m * N
        S = np.zeros((qp.nz, nv))
        T = np.zeros((qp.nz, n * N))
        S[:n, :n] = np.eye(n)
        for h in range(N):
            rows, prev = slice(n * (h + 1), n * (h + 2)), slice(n * h, n * (h + 1))
            S[rows] = A @ S[prev]
            S[rows, n + m * h:n + m * (h + 1)] += B
            T[rows] = A @ T[prev]
            T[rows, n * h:n * (h + 1)] += np.eye(n)
        S[nx:, n:] = np.eye(m * N)
        H = qp.H.toarray()
        self._S, self._T = S, T
        # per step: d = T c (the coupling's part of z), then f = 2 S'H d + S'q
        # and the bounds b_in - G d (G is sparse: one stage per row)
        self._SH2 = 2.0 * S.T @ H
        self._St = np.ascontiguousarray(S.T)
        self._G = qp._G.tocsr()
        # d is zero past the states (T's input rows are zero): the products
        # with d take its first nx entries and the state columns (the same
        # floats: the terms dropped are products with zero), and z's input
        # part is v's (S's input rows are [0 I])
        self._nx, self._n = nx, n
        self._T_x = np.ascontiguousarray(T[:nx])
        self._SH2_x = np.ascontiguousarray(self._SH2[:, :nx])
        self._S_x = np.ascontiguousarray(S[:nx])
        self._G_x_times = SparseMatVec(self._G[:, :nx].tocsr())
        Hc = 2.0 * S.T @ H @ S
        Ac = np.asarray(self._G @ S)
        self._lower = np.full(qp.n_ineq, -1e30)
        self._model = daqp.Model()
        self._model.settings = {"primal_tol": tol}
        flag, _ = self._model.setup(Hc, np.zeros(nv), Ac, np.zeros(qp.n_ineq), self._lower,
                                    np.zeros(qp.n_ineq, dtype=np.int32))
        if flag < 0:
            # Hc is positive definite whenever Q0, R0 and P0 are: a failure here is a bug
            raise ValueError(f"DAQP setup failed ({flag}): the condensed cost is not "
                             "positive definite")

    def solve(self, b: np.ndarray, q: np.ndarray | None) -> BackendResult:
        ne, nx = self.qp.n_eq, self._nx
        d_x = self._T_x @ b[:ne]
        f = self._SH2_x @ d_x
        if q is not None:
            f += self._St @ q
        self._model.update(f=f, bupper=b[ne:] - self._G_x_times(d_x))
        v, _, flag, info = self._model.solve()
        status = _DAQP_STATUS.get(flag) or f"DAQP exit flag {int(flag)}"
        v = np.asarray(v)
        z = np.empty(self.qp.nz)
        np.add(self._S_x @ v, d_x, out=z[:nx])
        z[nx:] = v[self._n:]
        return BackendResult(z, flag > 0, status, int(info["iterations"]))
