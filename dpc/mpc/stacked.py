"""The thesis's stacked formulation of all i-DPC problems (4.8): one
centralised QP whose solution must equal the agents' own (the tests check
it), built independently of :mod:`dpc.mpc.qp`."""

from __future__ import annotations

import clarabel
import numpy as np
from scipy import sparse
from scipy.linalg import block_diag

from . import sets
from .design import Design
from .qp import QPError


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
    model = design.model
    n, m = sum(model.state_sizes), sum(model.input_sizes)
    N = horizon
    A_D = block_diag(*[a.A_ii for a in agents])
    B = block_diag(*[a.B_ii for a in agents])
    A_ND = np.zeros((n, n))
    for a in agents:
        for j, Aij in a.A_ij.items():
            A_ND[model.state_slice(a.index), model.state_slice(j)] = Aij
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
    Tz, cz = sets.block_diagonal([a.Z for a in agents])
    rows.append(-Tz @ Phi[0])
    rhs.append(cz - Tz @ x)
    TE, cE = sets.block_diagonal([a.E.as_hpolytope() for a in agents])
    TX, cX = sets.block_diagonal([a.X_hat.as_hpolytope() for a in agents])
    TU, cU = sets.block_diagonal([a.U for a in agents])
    TUh, cUh = sets.block_diagonal([a.U_hat.as_hpolytope() for a in agents])
    Tf, cf = sets.block_diagonal([a.X_f for a in agents])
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
        raise QPError(f"stacked DPC QP: {sol.status}")
    chi = np.asarray(sol.x)
    return chi[:n], chi[n:].reshape(N, m), float(chi @ H @ chi + 2 * f @ chi + const)
