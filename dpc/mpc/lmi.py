"""LMIs through Clarabel's PSD cone: the block-diagonal K_aux of Assumption 1
(thesis 4.3), the terminal weight P^0 of (4.15) and the scaling factors l_i of
4.6 (the matrix M^P). Every result is verified after solving (eigenvalues and
the LMI's smallest eigenvalue), never trusted.

A tiny affine-matrix algebra (:class:`Affine`) writes the LMIs the way the
thesis does; :class:`SDP` turns them into Clarabel's conic form, whose PSD
triangle is the upper triangle stacked column by column with off-diagonals
scaled by sqrt(2).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

import clarabel
import numpy as np
from scipy import sparse
from scipy.linalg import block_diag

from netsim import ConfigurationError, NetsimError


class LMIError(NetsimError, RuntimeError):
    """An LMI is infeasible or its solution fails verification."""


@dataclass
class Affine:
    """A matrix affine in scalar decision variables: const + sum_k x_k C_k."""

    const: np.ndarray
    coeffs: dict[int, np.ndarray] = field(default_factory=dict)

    # numpy must defer to our __rmatmul__ / __radd__ for ndarray @ Affine
    __array_ufunc__ = None

    @property
    def shape(self) -> tuple[int, ...]:
        return self.const.shape

    def _combine(self, other: "Affine | np.ndarray", sign: float) -> "Affine":
        other = other if isinstance(other, Affine) else Affine(np.asarray(other, float))
        coeffs = dict(self.coeffs)
        for k, c in other.coeffs.items():
            coeffs[k] = coeffs[k] + sign * c if k in coeffs else sign * c
        return Affine(self.const + sign * other.const, coeffs)

    def __add__(self, other: "Affine | np.ndarray") -> "Affine":
        return self._combine(other, 1.0)

    __radd__ = __add__

    def __rsub__(self, other: np.ndarray) -> "Affine":
        return (-self)._combine(other, 1.0)

    def __sub__(self, other: "Affine | np.ndarray") -> "Affine":
        return self._combine(other, -1.0)

    def __neg__(self) -> "Affine":
        return Affine(-self.const, {k: -c for k, c in self.coeffs.items()})

    def __mul__(self, s: float) -> "Affine":
        return Affine(s * self.const, {k: s * c for k, c in self.coeffs.items()})

    __rmul__ = __mul__

    def __matmul__(self, M: np.ndarray) -> "Affine":
        return Affine(self.const @ M, {k: c @ M for k, c in self.coeffs.items()})

    def __rmatmul__(self, M: np.ndarray) -> "Affine":
        return Affine(M @ self.const, {k: M @ c for k, c in self.coeffs.items()})

    @property
    def T(self) -> "Affine":
        return Affine(self.const.T, {k: c.T for k, c in self.coeffs.items()})

    def value(self, x: np.ndarray) -> np.ndarray:
        out = self.const.copy()
        for k, c in self.coeffs.items():
            out = out + x[k] * c
        return out


def block(rows: Sequence[Sequence[Affine | np.ndarray]]) -> Affine:
    """Assemble an affine block matrix."""
    items = [
        [r if isinstance(r, Affine) else Affine(np.asarray(r, float)) for r in row] for row in rows
    ]
    const = np.block([[a.const for a in row] for row in items])
    keys = {k for row in items for a in row for k in a.coeffs}
    coeffs = {
        k: np.block([[a.coeffs.get(k, np.zeros_like(a.const)) for a in row] for row in items])
        for k in keys
    }
    return Affine(const, coeffs)


def blkdiag(parts: Sequence[Affine]) -> Affine:
    """Block-diagonal affine matrix."""
    n = len(parts)
    return block(
        [
            [
                parts[i] if i == j else np.zeros((parts[i].shape[0], parts[j].shape[1]))
                for j in range(n)
            ]
            for i in range(n)
        ]
    )


def svec(M: np.ndarray) -> np.ndarray:
    """Clarabel's PSD triangle: upper triangle by columns, off-diagonals * sqrt(2)."""
    n = M.shape[0]
    out = []
    for j in range(n):
        for i in range(j + 1):
            out.append(M[i, j] if i == j else math.sqrt(2.0) * M[i, j])
    return np.array(out)


class SDP:
    """Linear objective, linear (>= 0) and LMI (PSD) constraints, for Clarabel."""

    def __init__(self) -> None:
        self.n = 0
        self._lin: list[tuple[Affine, float]] = []
        self._psd: list[tuple[Affine, float]] = []
        self._objective: Affine | None = None

    def scalar(self) -> Affine:
        k = self.n
        self.n += 1
        return Affine(np.zeros((1, 1)), {k: np.ones((1, 1))})

    def matrix(self, rows: int, cols: int) -> Affine:
        coeffs = {}
        for i in range(rows):
            for j in range(cols):
                E = np.zeros((rows, cols))
                E[i, j] = 1.0
                coeffs[self.n] = E
                self.n += 1
        return Affine(np.zeros((rows, cols)), coeffs)

    def symmetric(self, n: int) -> Affine:
        coeffs = {}
        for j in range(n):
            for i in range(j + 1):
                E = np.zeros((n, n))
                E[i, j] = E[j, i] = 1.0
                coeffs[self.n] = E
                self.n += 1
        return Affine(np.zeros((n, n)), coeffs)

    def nonneg(self, expr: Affine, margin: float = 0.0) -> None:
        """Every entry of ``expr`` >= margin."""
        self._lin.append((expr, margin))

    def psd(self, expr: Affine, margin: float = 0.0) -> None:
        """``expr`` (symmetrised) minus margin * I positive semidefinite."""
        self._psd.append((0.5 * (expr + expr.T), margin))

    def minimize(self, expr: Affine) -> None:
        self._objective = expr

    def solve(self, tol: float = 1e-9) -> np.ndarray:
        """The optimal variables; raises :class:`LMIError` unless solved."""
        rows_A, b, cones = [], [], []
        for expr, margin in self._lin:
            C = expr.const.reshape(-1) - margin
            A = np.zeros((C.size, self.n))
            for k, c in expr.coeffs.items():
                A[:, k] = -c.reshape(-1)
            rows_A.append(A)
            b.append(C)
            cones.append(clarabel.NonnegativeConeT(C.size))
        for expr, margin in self._psd:
            m = expr.shape[0]
            C = svec(expr.const - margin * np.eye(m))
            A = np.zeros((C.size, self.n))
            for k, c in expr.coeffs.items():
                A[:, k] = -svec(c)
            rows_A.append(A)
            b.append(C)
            cones.append(clarabel.PSDTriangleConeT(m))
        q = np.zeros(self.n)
        if self._objective is not None:
            for k, c in self._objective.coeffs.items():
                q[k] = float(np.sum(c))
        settings = clarabel.DefaultSettings()
        settings.verbose = False
        settings.tol_gap_abs = settings.tol_gap_rel = tol
        settings.tol_feas = tol
        solver = clarabel.DefaultSolver(
            sparse.csc_matrix((self.n, self.n)),
            q,
            sparse.csc_matrix(np.vstack(rows_A)),
            np.concatenate(b),
            cones,
            settings,
        )
        sol = solver.solve()
        status = str(sol.status)
        if "Solved" not in status:
            raise LMIError(f"Clarabel: {status}")
        return np.asarray(sol.x)


# -- the three LMIs of the thesis -------------------------------------------------
@dataclass
class KauxResult:
    """K_aux and its verification (Assumption 1)."""

    K_blocks: list[np.ndarray]
    K: np.ndarray
    F: np.ndarray
    rho_F: float
    rho_Fii: list[float]
    lmi_min_eig: float | None


def kaux_lmi(
    A: np.ndarray,
    B: np.ndarray,
    state_sizes: Sequence[int],
    input_sizes: Sequence[int],
    decay: float = 1.0,
    margin: float = 1e-6,
    objective: str = "min_trace",
) -> KauxResult:
    """Block-diagonal K_aux = L P^-1 with F = A + B K_aux Schur (Assumption 1).

    LMI (thesis 4.3, with P and L block diagonal):
    [[decay^2 P, A P + B L], [(A P + B L)^T, P]] > 0, P >= I.
    Block-diagonal P makes every F_ii Schur as well. ``decay`` < 1 asks for a
    spectral radius of F at most ``decay``; ``objective`` is "min_trace"
    (well-conditioned P) or "feasibility".
    """
    if objective not in ("min_trace", "feasibility"):
        raise ConfigurationError(
            f"K_aux LMI objective must be 'min_trace' or 'feasibility', got {objective!r}")
    sdp = SDP()
    Ps = [sdp.symmetric(n) for n in state_sizes]
    Ls = [sdp.matrix(m, n) for m, n in zip(input_sizes, state_sizes)]
    P = blkdiag(Ps)
    L = blkdiag(Ls)
    APBL = A @ P + B @ L
    sdp.psd(block([[decay**2 * P, APBL], [APBL.T, P]]), margin)
    for Pi in Ps:
        sdp.psd(Pi - np.eye(Pi.shape[0]))
    if objective == "min_trace":
        sdp.minimize(
            Affine(
                np.zeros((1, 1)),
                {k: np.trace(c).reshape(1, 1) for Pi in Ps for k, c in Pi.coeffs.items()},
            )
        )
    x = sdp.solve()
    K_blocks = [Li.value(x) @ np.linalg.inv(Pi.value(x)) for Li, Pi in zip(Ls, Ps)]
    lmi_val = block([[decay**2 * P, APBL], [APBL.T, P]]).value(x)
    res = verify_kaux(A, B, K_blocks, state_sizes, input_sizes)
    res.lmi_min_eig = float(np.linalg.eigvalsh(0.5 * (lmi_val + lmi_val.T)).min())
    return res


def verify_kaux(
    A: np.ndarray,
    B: np.ndarray,
    K_blocks: Sequence[np.ndarray],
    state_sizes: Sequence[int],
    input_sizes: Sequence[int],
) -> KauxResult:
    """Check Assumption 1 for given blocks; raises :class:`LMIError` if it fails."""
    K = block_diag(*K_blocks)
    F = A + B @ K
    rho = float(np.max(np.abs(np.linalg.eigvals(F))))
    offs = np.cumsum([0, *state_sizes])
    rho_ii = [
        float(np.max(np.abs(np.linalg.eigvals(F[offs[i] : offs[i + 1], offs[i] : offs[i + 1]]))))
        for i in range(len(state_sizes))
    ]
    if rho >= 1 or max(rho_ii) >= 1:
        raise LMIError(
            f"Assumption 1 fails: rho(F) = {rho:.6f}, rho(F_ii) = {[round(r, 6) for r in rho_ii]}"
        )
    return KauxResult(list(K_blocks), K, F, rho, rho_ii, None)


def kaux_lqr(
    A: np.ndarray,
    B: np.ndarray,
    state_sizes: Sequence[int],
    input_sizes: Sequence[int],
    q_weights: Sequence[float],
    r_weight: float,
) -> KauxResult:
    """Decentralised K_aux: each agent's discrete LQR on (A_ii, B_ii), then
    Assumption 1 checked on the coupled F."""
    from scipy.linalg import solve_discrete_are

    xs, us = np.cumsum([0, *state_sizes]), np.cumsum([0, *input_sizes])
    blocks = []
    for i in range(len(state_sizes)):
        Aii = A[xs[i] : xs[i + 1], xs[i] : xs[i + 1]]
        Bii = B[xs[i] : xs[i + 1], us[i] : us[i + 1]]
        Qw = np.diag(q_weights)
        Rw = r_weight * np.eye(Bii.shape[1])
        try:
            X = solve_discrete_are(Aii, Bii, Qw, Rw)
        except (np.linalg.LinAlgError, ValueError) as exc:
            # (a zero weight on a mode on the unit circle, say: no stabilising solution)
            raise ConfigurationError(
                f"K_aux by LQR: agent {i + 1}'s Riccati equation (lqr_q = "
                f"{list(map(float, q_weights))}, lqr_r = {float(r_weight)}) has no "
                f"stabilising solution ({exc}); weigh every state (lqr_q > 0)") from None
        blocks.append(-np.linalg.solve(Rw + Bii.T @ X @ Bii, Bii.T @ X @ Aii))
    return verify_kaux(A, B, blocks, state_sizes, input_sizes)


@dataclass
class TerminalWeight:
    """P^0 blocks and the smallest eigenvalue of (4.15)'s left side."""

    P_blocks: list[np.ndarray]
    margin: float


def terminal_weight(
    F: np.ndarray,
    K: np.ndarray,
    Q: np.ndarray,
    R: np.ndarray,
    state_sizes: Sequence[int],
    kappa: float = 0.0,
    margin: float = 1e-6,
) -> TerminalWeight:
    """Block-diagonal P^0 with (4.15):
    P^0 - F^T P^0 F - (1 + kappa)(Q + K^T R K) > 0, minimising trace P^0."""
    sdp = SDP()
    Ps = [sdp.symmetric(n) for n in state_sizes]
    P = blkdiag(Ps)
    S = (1 + kappa) * (Q + K.T @ R @ K)
    lhs = P - F.T @ P @ F - S
    sdp.psd(lhs, margin)
    sdp.minimize(
        Affine(
            np.zeros((1, 1)),
            {k: np.trace(c).reshape(1, 1) for Pi in Ps for k, c in Pi.coeffs.items()},
        )
    )
    x = sdp.solve()
    blocks = [Pi.value(x) for Pi in Ps]
    P0 = block_diag(*blocks)
    val = P0 - F.T @ P0 @ F - S
    m = float(np.linalg.eigvalsh(0.5 * (val + val.T)).min())
    if m <= 0:
        raise LMIError(f"(4.15) fails after solving: smallest eigenvalue {m:.3e}")
    return TerminalWeight(blocks, m)


def scaling_factors(
    C: np.ndarray,
    owner: Sequence[int],
    offset: np.ndarray | None = None,
    margin: float = 0.05,
    l_min: float = 1.0,
) -> np.ndarray:
    """Strictly positive l with C l + offset <= (1 - margin) l_owner, row by row,
    minimising sum(l) (thesis 4.6).

    Each row bounds one facet of one agent's calE_i: its support in the tube
    Z_i is ``C[r] @ l + offset[r]`` (the coupling part scales with the
    neighbours' l_j, the noise part does not) and must stay below the facet's
    offset l_i. With one row per agent and C = M^P + I this is the thesis's
    M^P l < 0. Solved with Clarabel (a linear program is an LMI of 1x1
    blocks); raises :class:`LMIError` if no l exists.
    """
    R, n = C.shape
    offset = np.zeros(R) if offset is None else np.asarray(offset, float)
    S = np.zeros((R, n))
    S[np.arange(R), list(owner)] = 1.0 - margin
    G = S - C  # G l - offset >= 0
    sdp = SDP()
    ls = [sdp.scalar() for _ in range(n)]
    l_vec = block([[li] for li in ls])
    sdp.nonneg(G @ l_vec - offset.reshape(-1, 1))
    sdp.nonneg(l_vec, l_min)
    sdp.minimize(Affine(np.zeros((1, 1)), {k: np.ones((1, 1)) for li in ls for k in li.coeffs}))
    try:
        x = sdp.solve()
    except LMIError as exc:
        raise LMIError(f"no scaling factors l fit the tubes in calE (4.6): {exc}") from None
    l = np.array([li.value(x)[0, 0] for li in ls])
    if np.any(G @ l - offset < -1e-6 * np.maximum(1.0, np.abs(offset))) or np.any(l <= 0):
        raise LMIError(f"scaling factors fail verification: slack {G @ l - offset}")
    return l
