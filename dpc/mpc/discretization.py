"""Discretisation of the partitioned model: mixed Euler-ZOH (3.11), which
keeps the agents' graph, and the exact ZOH of the whole system, for
comparison."""

from __future__ import annotations

from typing import Sequence

import numpy as np
from scipy.linalg import expm

from netsim import SetupError

from .model import AgentLayout, DistributedModel, partition


def exp_and_integral(A: np.ndarray, tau_s: float) -> tuple[np.ndarray, np.ndarray]:
    """(e^{A tau}, integral_0^tau e^{A s} ds) from one block exponential of
    [[A, I], [0, 0]] tau, which is valid for singular A (the carts' A_ii are
    singular, so A^{-1}(e^{A tau} - I) is not an option)."""
    n = A.shape[0]
    M = np.zeros((2 * n, 2 * n))
    M[:n, :n] = A
    M[:n, n:] = np.eye(n)
    E = expm(M * tau_s)
    return E[:n, :n], E[:n, n:]


def exact_zoh(A: np.ndarray, B: np.ndarray, tau_s: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretisation of the whole system."""
    Phi, S = exp_and_integral(A, tau_s)
    return Phi, S @ B


def me_zoh(
    A: np.ndarray,
    B: np.ndarray,
    state_sizes: Sequence[int],
    input_sizes: Sequence[int],
    tau_s: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Mixed Euler-ZOH (3.11), Farina et al.: for each agent i,

    A_ii^d = e^{A_ii tau},  A_ij^d = S_i A_ij (j != i),  B_ij^d = S_i B_ij,
    with S_i = integral_0^tau e^{A_ii s} ds.

    Zero blocks stay zero, so the discrete model keeps the graph's sparsity.
    """
    Ab = partition(A, state_sizes, state_sizes)
    Bb = partition(B, state_sizes, input_sizes)
    rows_A, rows_B = [], []
    for i in range(len(state_sizes)):
        Phi_i, S_i = exp_and_integral(Ab[i][i], tau_s)
        rows_A.append([Phi_i if j == i else S_i @ Ab[i][j] for j in range(len(state_sizes))])
        rows_B.append([S_i @ Bb[i][j] for j in range(len(input_sizes))])
    return np.block(rows_A), np.block(rows_B)


def me_zoh_model(A_cont: np.ndarray, B_cont: np.ndarray, layout: AgentLayout, n_agents: int,
                 tau_s: float) -> DistributedModel:
    """The :class:`DistributedModel` of ``n_agents`` agents of ``layout`` whose
    continuous-time model (3.9) is (A_cont, B_cont), discretised by
    :func:`me_zoh` with period ``tau_s``."""
    xs, us = (layout.n_states,) * n_agents, (layout.n_inputs,) * n_agents
    with np.errstate(all="ignore"):     # (an overflow is reported below, with its cause)
        A, B = me_zoh(A_cont, B_cont, xs, us, tau_s)
    bad = [f"{name} {int(np.sum(~np.isfinite(X)))} of {X.size}" for name, X in
           (("A_cont", A_cont), ("B_cont", B_cont), ("A", A), ("B", B))
           if not np.all(np.isfinite(X))]
    if bad:
        finite = np.abs(np.concatenate([A_cont[np.isfinite(A_cont)], B_cont[np.isfinite(B_cont)]]))
        raise SetupError(
            f"the discrete model (mixed Euler-ZOH, 3.11) with tau_s = {tau_s:g} s has entries "
            f"that are not finite numbers ({', '.join(bad)}; the continuous model's finite "
            f"entries reach {float(np.max(finite, initial=0.0)):.3g}): the case's tau_s, "
            "masses and spring overflow floating point")
    return DistributedModel(A, B, xs, us, tau_s, layout, A_cont, B_cont)
