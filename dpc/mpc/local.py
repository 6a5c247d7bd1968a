"""The design's global problems solved agent by agent, for M agents on any
graph (``DesignSettings.scope = "agents"``, the default).

Chapter 4 writes three problems over the whole system: the LMI of K_aux
(4.3), the LMI of P^0 (4.15) and the scaling factors l of calE (4.6,
M^P l < 0). Each is solved here on agent i's *neighbourhood* (i and the
agents it is coupled to, in index order), so that a problem's size depends
on the number of neighbours, not on M, and the results are checked on the
whole system afterwards:

- K_aux: agent i keeps its own block K_i of the LMI of 4.3 posed on its
  neighbourhood; Assumption 1 (F Schur, every F_ii Schur) is then checked
  on the whole F (:func:`kaux_agents`);
- P^0: agent i keeps its own block P_i of (4.15) posed on its
  neighbourhood; (4.15) is then checked on the whole system, and if the
  blocks only make P^0 - F^T P^0 F positive definite, they are scaled by the
  smallest common factor that meets (4.15) (a larger terminal weight is
  allowed: any block-diagonal P^0 satisfying (4.15) is) (:func:`terminal_agents`);
- l: every row of 4.6 (one per facet r of calE_i: sum_j c_rj l_j + o_r <=
  (1 - margin) l_i, with c >= 0) involves only agent i and its neighbours,
  and the feasible set is closed under the component-wise minimum; so the
  least feasible l (which also minimises sum l, the centralised LP's
  objective) is the limit of each agent solving its own one-variable LP
  given its neighbours' l_j, l_i <- max(l_min, max_r (c_r l + o_r) / (1 -
  margin)), from l = l_min (:func:`scaling_agents`). When no l exists the
  iteration grows geometrically; its growth factor and the agents and
  facets that bind are reported.

When agent i's neighbourhood is the whole system (two agents) each local
problem *is* the global one, so the design is the thesis's to the last bit.
The local problems that are equal (the interior agents of a chain, of a
grid) are solved once.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
from scipy import sparse
from scipy.linalg import block_diag, eigh

from . import lmi


def neighbourhoods(blocks: Sequence[Sequence[np.ndarray]]) -> list[list[int]]:
    """Agent i and every agent j with A_ij != 0 or A_ji != 0, in index order."""
    M = len(blocks)
    return [sorted({i} | {j for j in range(M) if j != i
                          and (np.any(blocks[i][j] != 0) or np.any(blocks[j][i] != 0))})
            for i in range(M)]


def _index(sizes: Sequence[int], agents: Sequence[int]) -> np.ndarray:
    """The entries of the whole vector that belong to ``agents``, in order."""
    offs = np.cumsum([0, *sizes])
    return np.concatenate([np.arange(offs[j], offs[j + 1]) for j in agents])


#: Significant digits a local problem's data are compared by: the blocks of
#: agents in the same place of the graph differ in their last bits (the rest
#: positions are sums of floats), and a result reused for such a twin is
#: checked on the whole system anyway.
KEY_DIGITS = 12


def _key(*parts: object) -> bytes:
    """The data of a local problem, arrays to :data:`KEY_DIGITS` significant digits."""
    out = []
    for p in parts:
        if isinstance(p, np.ndarray):
            a = np.ascontiguousarray(p, float)
            out.append(repr(a.shape).encode() + np.char.mod(f"%.{KEY_DIGITS - 1}e",
                                                         a.ravel() + 0.0).tobytes())
        else:
            out.append(repr(p).encode())
    return b"|".join(out)


def kaux_agents(A: np.ndarray, B: np.ndarray, state_sizes: Sequence[int],
                input_sizes: Sequence[int], hoods: Sequence[Sequence[int]], *,
                decay: float, objective: str) -> lmi.KauxResult:
    """Each agent's K_i from the LMI of 4.3 on its neighbourhood (its block of
    the neighbourhood's block-diagonal L P^-1), then Assumption 1 checked on
    the whole system (:func:`dpc.mpc.lmi.verify_kaux`, which raises
    :class:`~dpc.mpc.lmi.LMIError` if it fails). ``lmi_min_eig`` is the
    smallest of the local LMIs' margins."""
    memo: dict[bytes, lmi.KauxResult] = {}
    blocks, margins = [], []
    for i, hood in enumerate(hoods):
        xi, ui = _index(state_sizes, hood), _index(input_sizes, hood)
        sub_x = [state_sizes[j] for j in hood]
        sub_u = [input_sizes[j] for j in hood]
        A_sub, B_sub = A[np.ix_(xi, xi)], B[np.ix_(xi, ui)]
        key = _key(A_sub, B_sub, sub_x, sub_u, decay, objective)
        if key not in memo:
            memo[key] = lmi.kaux_lmi(A_sub, B_sub, sub_x, sub_u, decay=decay,
                                     objective=objective)
        res = memo[key]
        blocks.append(res.K_blocks[hood.index(i)])
        margins.append(res.lmi_min_eig)
    out = lmi.verify_kaux(A, B, blocks, state_sizes, input_sizes)
    out.lmi_min_eig = min(m for m in margins if m is not None)
    return out


@dataclass
class TerminalCheck:
    """How the per-agent P^0 blocks met (4.15) on the whole system.

    Attributes
    ----------
    scale : float
        The common factor the local blocks were multiplied by (1: none).
    lyapunov_margin : float
        Smallest eigenvalue of P^0 - F^T P^0 F with the unscaled blocks.
    """

    scale: float
    lyapunov_margin: float


def terminal_agents(F: np.ndarray, K_blocks: Sequence[np.ndarray], q0: float, r0: float,
                    state_sizes: Sequence[int], input_sizes: Sequence[int],
                    hoods: Sequence[Sequence[int]], kappa: float = 0.0,
                    margin: float = 1e-6) -> tuple[lmi.TerminalWeight, TerminalCheck]:
    """Each agent's P_i from (4.15) on its neighbourhood, then (4.15) on the
    whole system: P^0 - F^T P^0 F - (1 + kappa)(Q + K^T R K) > 0.

    If the local blocks leave (4.15) unmet but L = P^0 - F^T P^0 F positive
    definite, every block is multiplied by the smallest common gamma with
    gamma L - S > 0 (gamma = the largest generalised eigenvalue of (S, L),
    times 1 + 1e-6). Raises :class:`~dpc.mpc.lmi.LMIError` if L is not
    positive definite (no scaling helps).
    """
    memo: dict[bytes, lmi.TerminalWeight] = {}
    blocks = []
    for i, hood in enumerate(hoods):
        xi = _index(state_sizes, hood)
        sub_x = [state_sizes[j] for j in hood]
        F_sub = F[np.ix_(xi, xi)]
        K_sub = block_diag(*[K_blocks[j] for j in hood])
        n_x, n_u = len(xi), K_sub.shape[0]
        key = _key(F_sub, K_sub, sub_x, q0, r0, kappa)
        if key not in memo:
            memo[key] = lmi.terminal_weight(F_sub, K_sub, q0 * np.eye(n_x), r0 * np.eye(n_u),
                                            sub_x, kappa, margin)
        blocks.append(memo[key].P_blocks[hood.index(i)])
    P0 = block_diag(*blocks)
    K = block_diag(*K_blocks)
    S = (1 + kappa) * (q0 * np.eye(len(F)) + r0 * K.T @ K)
    L = P0 - F.T @ P0 @ F
    L = 0.5 * (L + L.T)
    lyap = float(np.linalg.eigvalsh(L).min())
    val = L - S
    m = float(np.linalg.eigvalsh(0.5 * (val + val.T)).min())
    scale = 1.0
    if m <= 0:
        if lyap <= 0:
            raise lmi.LMIError(
                f"(4.15) on the whole system: the agents' P_i (each from its neighbourhood) "
                f"do not make P0 - F^T P0 F positive definite (smallest eigenvalue {lyap:.3e})")
        scale = float(eigh(0.5 * (S + S.T), L, eigvals_only=True).max()) * (1 + 1e-6)
        blocks = [scale * b for b in blocks]
        val = scale * L - S
        m = float(np.linalg.eigvalsh(0.5 * (val + val.T)).min())
        if m <= 0:
            raise lmi.LMIError(f"(4.15) fails after scaling the P_i by {scale:.4g}: smallest "
                               f"eigenvalue {m:.3e}")
    return lmi.TerminalWeight(blocks, m), TerminalCheck(scale, lyap)


@dataclass
class Scaling:
    """The per-agent scaling factors l of 4.6.

    Attributes
    ----------
    l : array (M,)
        The least l (if ``feasible``; else the last iterate, normalised to
        max 1, whose large entries mark the agents that grow together).
    feasible : bool
    iterations : int
    growth : float
        max_i l_i(k+1) / l_i(k) at the last iteration: 1 at convergence, the
        tubes' gain around the agents' loop when no l exists.
    """

    l: np.ndarray
    feasible: bool
    iterations: int
    growth: float


def scaling_agents(C: sparse.spmatrix | np.ndarray, owner: Sequence[int],
                   offset: np.ndarray, margin: float, l_min: float = 1.0,
                   max_iter: int = 200_000, blow_up: float = 1e9) -> Scaling:
    """The least l >= l_min with C l + offset <= (1 - margin) l_owner row by
    row (C >= 0: the coupling of neighbours' calE_j into facet r of calE_i),
    by every agent solving its own LP in turn (module docstring). Stops when
    no entry changes by more than 1e-15 of itself; reports no l when the
    iterate grows ``blow_up`` times over or ``max_iter`` runs out."""
    C = sparse.csr_matrix(C)
    owner = np.asarray(owner, int)
    offset = np.asarray(offset, float)
    M = C.shape[1]
    if np.any(C.data < 0):
        raise lmi.LMIError("scaling factors: the coupling rows must be non-negative")
    S = sparse.csr_matrix((np.ones(len(owner)), (np.arange(len(owner)), owner)),
                          shape=(len(owner), M))
    l = np.full(M, float(l_min))
    growth = 1.0
    for it in range(1, max_iter + 1):
        need = (C @ l + offset) / (1.0 - margin)
        new = np.full(M, float(l_min))
        np.maximum.at(new, owner, need)
        growth = float(np.max(new / l))
        if np.all(np.abs(new - l) <= 1e-15 * np.abs(l)):
            slack = (1.0 - margin) * (S @ new) - C @ new - offset
            if np.any(slack < -1e-9 * np.maximum(1.0, np.abs(offset))):
                raise lmi.LMIError(f"scaling factors fail verification: slack {slack.min():.3e}")
            return Scaling(new, True, it, 1.0)
        l = new
        if np.max(l) > blow_up * max(l_min, 1.0 + float(np.max(offset, initial=0.0))):
            break
    return Scaling(l / np.max(l), False, it, growth)
