"""The tubes of DPC (thesis 4.4, 4.6): robust positively invariant (RPI)
sets for z+ = F z + w, w in W. The outer approximation of the minimal RPI set
(Rakovic, Kerrigan, Kouramas and Mayne 2005, the thesis's [14]), RPI checks,
template polytopes proven RPI (the QP's Z_i), the support of the minimal RPI
series and the thesis's mu_ij."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Iterator

import numpy as np

from netsim import ConfigurationError

from . import sets


@dataclass(frozen=True)
class MinimalRPI:
    """Rakovic et al. (2005): Z = (1 - alpha)^-1 (+)_{k<s} F^k W, an RPI outer
    epsilon-approximation of the minimal RPI set of z+ = F z + w, w in W.

    Attributes
    ----------
    Z : Zonotope
    s : int
        Smallest s with F^s W contained in alpha W (the paper's test).
    alpha : float
    epsilon : float
        Bound of the approximation error in the infinity norm:
        Z is inside F_inf (+) B_eps, eps = alpha / (1 - alpha) max |x|_inf over F_s.
    """

    Z: sets.Zonotope
    s: int
    alpha: float
    epsilon: float


def minimal_rpi(
    F: np.ndarray, W: sets.Zonotope | sets.Box, alpha: float = 0.01, max_s: int = 10_000
) -> MinimalRPI:
    """Outer approximation of the minimal RPI set (thesis 4.4, [14]).

    ``W`` must contain the origin in its interior (a full-dimensional box or
    zonotope), since the test F^s W in alpha W uses its facets: for a
    zonotope W symmetric about the origin, F^s W in alpha W iff for every
    facet normal f of W, h_W((F^s)^T f) <= alpha h_W(f). Facet normals of
    the (small) W are enumerated; W itself is never large.
    """
    if not 0 < alpha < 1:
        raise ConfigurationError(f"alpha must be in (0, 1), got {alpha}")
    Wz = W.as_zonotope() if isinstance(W, sets.Box) else W
    if np.linalg.norm(Wz.center) > 1e-12:
        raise ConfigurationError("minimal_rpi needs W centred at the origin")
    rho = np.max(np.abs(np.linalg.eigvals(F)))
    if rho >= 1:
        raise ConfigurationError(f"F is not Schur (spectral radius {rho:.6f})")
    try:
        normals = sets.zonotope_facet_normals(Wz)
    except ConfigurationError as exc:
        raise ConfigurationError(f"W has an empty interior ({exc})") from None
    h_w = Wz.support(normals)
    if np.any(h_w <= 1e-12):
        raise ConfigurationError("W does not contain the origin in its interior")
    Fs = np.eye(F.shape[0])
    gens = []
    for s in range(1, max_s + 1):
        gens.append(Fs @ Wz.generators)
        Fs = F @ Fs
        if np.all(Wz.support(normals @ Fs) <= alpha * h_w):
            break
    else:
        raise sets.SetError(f"no s <= {max_s} with F^s W in alpha W (alpha = {alpha})")
    Fs_set = sets.Zonotope(np.zeros(F.shape[0]), np.hstack(gens))
    eps = alpha / (1 - alpha) * float(np.max(Fs_set.support(np.vstack([np.eye(F.shape[0])]))))
    return MinimalRPI(Fs_set.scaled(1.0 / (1.0 - alpha)), s, alpha, eps)


def rpi_violation(Z: sets.ConvexSet, F: np.ndarray, W: sets.ConvexSet,
                  directions: np.ndarray) -> float:
    """max over directions d of h_Z(F^T d) + h_W(d) - h_Z(d) (<= 0: no
    violation of F Z (+) W in Z in these directions)."""
    d = np.atleast_2d(directions)
    lhs = np.asarray(Z.support(d @ F)) + np.asarray(W.support(d))
    return float(np.max(lhs - np.asarray(Z.support(d))))


def rpi_template(
    Z: sets.ConvexSet, F: np.ndarray, W: sets.ConvexSet, T: np.ndarray, max_iter: int = 200,
    tol: float = 1e-9
) -> sets.HPolytope:
    """A template polytope {z : T z <= c} that contains ``Z`` and is proven RPI
    for z+ = F z + w, w in W.

    Starts from the tightest template hull of Z, P0 = {T z <= c0}, c0 = h_Z(T).
    Scaling it by s keeps the template, and s P0 is RPI iff
    s h_{F P0}(t_r) + h_W(t_r) <= s c0_r for every row, i.e.
    s >= h_W(t_r) / (c0_r - h_{F P0}(t_r)) where F P0 lies strictly inside
    that facet: one LP per row gives the smallest such s. If F P0 touches a
    facet, the monotone one-step iteration c <- max(c, h_W(T) + h_{F P_c}(T))
    (in the spirit of Trodden 2016) is used instead. The result is checked
    exactly (one LP per row) and redundant rows are dropped.
    """
    c0 = np.asarray(Z.support(T), float)
    hW = np.asarray(W.support(T), float)
    a = np.asarray(sets.HPolytope(T, c0).linear_map(F).support(T), float)
    slack = c0 - a
    if np.all(slack > tol * np.maximum(1.0, np.abs(c0))):
        s = max(1.0, float(np.max(hW / slack)))
        c = s * c0 * (1 + 1e-9)
    else:
        c = c0
        for _ in range(max_iter):
            needed = hW + np.asarray(sets.HPolytope(T, c).linear_map(F).support(T))
            if np.all(needed <= c + tol * np.maximum(1.0, np.abs(c))):
                break
            c = np.maximum(c, needed)
        else:
            raise sets.SetError(
                "template RPI iteration did not converge; use more template directions"
            )
    P = sets.HPolytope(T, c)
    if rpi_violation_exact(P, F, W) > tol * max(1.0, float(np.max(np.abs(c)))):
        raise sets.SetError("template polytope failed its RPI check")
    return P.without_redundant_rows()


def rpi_violation_exact(P: sets.HPolytope, F: np.ndarray, W: sets.ConvexSet) -> float:
    """max_r h_{F P}(a_r) + h_W(a_r) - b_r over the facets of P: <= 0 iff P is
    RPI for (F, W) (exact for an H-polytope)."""
    lhs = np.asarray(P.linear_map(F).support(P.A)) + np.asarray(W.support(P.A))
    return float(np.max(lhs - P.b))


def template_rpi(
    Zset: sets.ConvexSet, F: np.ndarray, W: sets.ConvexSet, depth_max: int, tolerance: float
) -> sets.HPolytope:
    """Template polytope {z : T z <= c}, rows +-e_m F^k for k <= K, proven RPI
    for (F, W): the smallest K whose set is within ``tolerance`` (relative,
    along the axes) of the Rakovic approximation ``Zset``, else the tightest."""
    base = sets.box_directions(F.shape[0])
    target = Zset.axis_extents()[1]
    best: sets.HPolytope | None = None
    best_ratio = np.inf
    for K in (1, 2, 3, 5, 7, 11, 15, 23, 31, 47, 63):
        if K > depth_max:
            break
        T = np.vstack([base @ np.linalg.matrix_power(F, k) for k in range(K + 1)])
        T = T / np.linalg.norm(T, axis=1, keepdims=True)
        try:
            P = rpi_template(Zset, F, W, T, max_iter=50)
        except sets.SetError:   # this depth has no RPI template: try a deeper one
            continue
        ratio = float(np.max(P.axis_extents()[1] / np.maximum(target, 1e-12)))
        if ratio < best_ratio:
            best, best_ratio = P, ratio
        if ratio <= 1 + tolerance:
            break
    if best is None:
        raise sets.SetError(f"no RPI template with depth <= {depth_max}")
    return best


def series_terms(F_ii: np.ndarray, normals: np.ndarray, W: sets.ConvexSet,
                 tol: float = 1e-12, k_max: int = 20_000) -> Iterator[np.ndarray]:
    """h_W((F^k)^T f_r) for k = 0, 1, ... (one array per k) until the terms
    are negligible: the terms of the minimal RPI set's support along f_r."""
    total, Fk = 0.0, np.eye(F_ii.shape[0])
    for _ in range(k_max):
        term = np.asarray(W.support(normals @ Fk))
        yield term
        total += float(np.max(term))
        if np.max(term) < tol * max(total, 1e-300):
            return
        Fk = F_ii @ Fk


def series_support(F_ii: np.ndarray, normals: np.ndarray, W: sets.ConvexSet) -> np.ndarray:
    """sum_k h_W((F^k)^T f_r) for each normal f_r: the support of the minimal
    RPI set (+)_k F^k W along f_r."""
    return sum(series_terms(F_ii, normals, W))


def mu(F_ii: np.ndarray, Xi_i: np.ndarray, coupling: sets.ConvexSet) -> float:
    """The thesis's mu_ij (4.6): sum_k || (T_i^k)^T A_ij Xi_j ||_inf, written as
    support functions: sum_k max_r h_{coupling}((F^k)^T f_r), f_r = +-e/Xi_i."""
    normals = sets.box_directions(F_ii.shape[0]) / np.concatenate([Xi_i, Xi_i])[:, None]
    return float(sum(np.max(term) for term in series_terms(F_ii, normals, coupling)))
