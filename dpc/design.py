"""The DPC design: every set, gain and weight of thesis chapters 4 and 5, and
the design report that says which set is empty and by how much.

Nominal DPC (chapter 4), per agent i:
  W_i   = box hull of (+)_j A_ij calE_j                                (4.6)
  Z_i   RPI for z+ = F_ii z + w, w in W_i (Rakovic's approximation, then a
        template polytope proven RPI that contains it)                 (4.4)
  E_i   = calE_i - Z_i,  U_i = K_i E_i                                 (4.6)
  Xhat_i = X_i - Z_i,  Uhat_i = U_i - K_i Z_i                          (4.9)-(4.10)
  Xf_i  = lambda Z_i, the largest common lambda <= 1 inside Xhat, K Xf in Uhat (4.6)
Robust networked DPC (chapter 5) replaces W_i by
  Wbar_i = A_ii P W (+) A_ii P (-A_ep V) (+) P A_ep V (+) box hull((+)_j A_ij calE_j)
and tightens by D = P (W (+) -A_ep V) as well: E_i = calE_i - (Z_i (+) D),
Xhat_i = X_i - (Z_i (+) D).

calE_i = {Xi_i d : |d|_inf <= l_i} (boxes of shape Xi_i), with l from M^P
(4.6), solved as an LP/LMI by :func:`dpc.lmi.scaling_factors`.
"""

from __future__ import annotations

import functools

import math
from pathlib import Path
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np
from scipy.linalg import block_diag

from netsim.experiments import SetupError

from . import lmi, sets
from .carts import SpringGraph, cart_blocks, linearize
from .discretization import me_zoh
from .params import CaseStudy

#: Selection of the positions in an agent's state [x, vx, y, vy] (5.3).
P_SELECT = np.array([[1.0, 0.0], [0.0, 0.0], [0.0, 1.0], [0.0, 0.0]])


@dataclass(frozen=True)
class DesignSettings:
    """The design parameters that matter, each a setting.

    Attributes
    ----------
    robust : bool
        Chapter 5's robust networked DPC (else chapter 4's nominal DPC).
    alpha : float
        Rakovic's alpha for every agent (thesis: 0.01).
    kaux : {"lmi", "lqr"}
        How K_aux is found: the LMI of 4.3 (with ``kaux_decay`` the bound on
        rho(F) and ``kaux_objective`` "min_trace" or "feasibility"), or each
        agent's LQR with ``lqr_q``, ``lqr_r``.
    x_max, u_max :
        State and input bounds (4.3): +-1000 mm, +-80 mm/s, +-160 mN.
    q0, r0 : float
        Stage weights Q_i^0 = q0 I, R_i^0 = r0 I (thesis: identity).
    kappa : float
        (4.15)'s kappa.
    cal_e_shape : 4 floats
        Xi_i: shape of calE_i (mm, mm/s, mm, mm/s).
    l_margin : float
        Margin of M^P l + offset <= -margin l.
    w_bound, v_bound : 2 floats
        *Design* bounds for w (mm per step) and v (mm), symmetric boxes
        (thesis: 2, and 95 / 80, the larger side of (3.3)); separate from
        the noise the simulation draws.
    template_depth_max : int
        Largest k of the template directions +-e_m F_ii^k for Z_i.
    template_tolerance : float
        Accept the first template within this relative size of Rakovic's set.
    horizon_max : int
        Algorithm 4.1 gives up beyond this horizon.
    """

    robust: bool = False
    alpha: float = 0.01
    kaux: str = "lmi"
    kaux_decay: float = 0.95
    kaux_objective: str = "min_trace"
    lqr_q: tuple[float, ...] = (1.0, 1.0, 1.0, 1.0)
    lqr_r: float = 1.0
    x_max: tuple[float, ...] = (1000.0, 80.0, 1000.0, 80.0)
    u_max: tuple[float, ...] = (160.0, 160.0)
    q0: float = 1.0
    r0: float = 1.0
    kappa: float = 0.0
    cal_e_shape: tuple[float, ...] = (100.0, 40.0, 100.0, 40.0)
    l_margin: float = 0.05
    w_bound: tuple[float, float] = (2.0, 2.0)
    v_bound: tuple[float, float] = (95.0, 80.0)
    template_depth_max: int = 63
    template_tolerance: float = 0.1
    horizon_max: int = 100


@dataclass
class AgentDesign:
    """One agent's sets and gains."""

    index: int
    A_ii: np.ndarray
    B_ii: np.ndarray
    A_ij: dict[int, np.ndarray]
    K: np.ndarray
    F_ii: np.ndarray
    P0: np.ndarray
    Q0: np.ndarray
    R0: np.ndarray
    cal_e: sets.Box
    W: sets.ConvexSet
    mrpi: sets.MinimalRPI | None = None
    Z: sets.HPolytope | None = None
    noise_tube: sets.ConvexSet | None = None
    noise_tube_shape: sets.ConvexSet | None = None
    E: sets.Box | None = None
    U: sets.HPolytope | None = None
    X: sets.Box | None = None
    U_bounds: sets.Box | None = None
    X_hat: sets.Box | None = None
    U_hat: sets.Box | None = None
    X_f: sets.HPolytope | None = None

    @property
    def n(self) -> int:
        return self.A_ii.shape[0]

    @property
    def m(self) -> int:
        return self.B_ii.shape[1]


@dataclass
class Design:
    """The whole design and what went wrong, if anything."""

    settings: DesignSettings
    case: CaseStudy
    A: np.ndarray
    B: np.ndarray
    A_cont: np.ndarray
    B_cont: np.ndarray
    kaux: lmi.KauxResult
    terminal: lmi.TerminalWeight
    l: np.ndarray
    M_P: np.ndarray
    agents: list[AgentDesign]
    terminal_scale: float = math.nan
    problems: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    @property
    def feasible(self) -> bool:
        return not self.problems

    @property
    def neighbours(self) -> list[list[int]]:
        return [sorted(a.A_ij) for a in self.agents]

    def require_feasible(self) -> None:
        """Raise :class:`DesignError` listing the problems (never run silently)."""
        if self.problems:
            raise DesignError("infeasible DPC design:\n  " + "\n  ".join(self.problems))


class DesignError(SetupError):
    """The design is infeasible; the message says which set and by how much."""


def _template_rpi(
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
            P = sets.rpi_template(Zset, F, W, T, max_iter=50)
        except RuntimeError:
            continue
        ratio = float(np.max(P.axis_extents()[1] / np.maximum(target, 1e-12)))
        if ratio < best_ratio:
            best, best_ratio = P, ratio
        if ratio <= 1 + tolerance:
            break
    if best is None:
        raise RuntimeError(f"no RPI template with depth <= {depth_max}")
    return best


def _series_terms(F_ii: np.ndarray, normals: np.ndarray, W: sets.ConvexSet,
                  tol: float = 1e-12, k_max: int = 20_000):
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


def _series_support(F_ii: np.ndarray, normals: np.ndarray, W: sets.ConvexSet) -> np.ndarray:
    """sum_k h_W((F^k)^T f_r) for each normal f_r: the support of the minimal
    RPI set (+)_k F^k W along f_r."""
    return sum(_series_terms(F_ii, normals, W))


def _mu(F_ii: np.ndarray, Xi_i: np.ndarray, coupling: sets.ConvexSet) -> float:
    """The thesis's mu_ij (4.6): sum_k || (T_i^k)^T A_ij Xi_j ||_inf, written as
    support functions: sum_k max_r h_{coupling}((F^k)^T f_r), f_r = +-e/Xi_i."""
    normals = sets.box_directions(F_ii.shape[0]) / np.concatenate([Xi_i, Xi_i])[:, None]
    return float(sum(np.max(term) for term in _series_terms(F_ii, normals, coupling)))


@functools.lru_cache(maxsize=16)
def cached_design(settings: DesignSettings, case: CaseStudy | None = None) -> Design:
    """:func:`design`, computed once for each (settings, case study) value: in
    memory for the process, and on disk (:mod:`netsim.core.cache`) for every process
    and session with the same code (the workers of a sweep, repeated
    ``netsim run``). A design is never modified after it is built."""
    from netsim.core import cache

    case = case or CaseStudy()
    key = cache.key("design", settings, case, code=(str(Path(__file__).parent),))
    d = cache.load(key)
    if not isinstance(d, Design):
        d = design(case=case, settings=settings)
        cache.store(key, d)
    d.__dict__["_cache_key"] = key
    return d


def design(case: CaseStudy | None = None, settings: DesignSettings | None = None) -> Design:
    """Compute the DPC design for the case study's spring graph.

    Never raises for an infeasible design: the problems are listed in
    ``Design.problems`` (and ``Design.require_feasible()`` raises with them).
    Raises :class:`dpc.lmi.LMIError` if Assumption 1 or (4.15) cannot be met.
    """
    case = case or CaseStudy()
    st = settings or DesignSettings()
    graph = SpringGraph.chain(case)
    Ac, Bc = linearize(graph, graph.chain_equilibrium())
    M = graph.n_carts
    xs, us = [4] * M, [2] * M
    A, B = me_zoh(Ac, Bc, xs, us, case.tau_s)
    Ab, Bb = cart_blocks(graph, A, B)
    for i in range(M):
        for j in range(M):
            if i != j and np.any(Bb[i][j] != 0):
                raise ValueError("DPC here assumes B_ij = 0 for i != j (4.4)")
    if st.kaux == "lmi":
        kres = lmi.kaux_lmi(A, B, xs, us, decay=st.kaux_decay, objective=st.kaux_objective)
    elif st.kaux == "lqr":
        kres = lmi.kaux_lqr(A, B, xs, us, st.lqr_q, st.lqr_r)
    else:
        raise ValueError(f"kaux must be 'lmi' or 'lqr', got {st.kaux!r}")
    Q0 = st.q0 * np.eye(4 * M)
    R0 = st.r0 * np.eye(2 * M)
    term = lmi.terminal_weight(kres.F, kres.K, Q0, R0, xs, st.kappa)
    Xi = np.asarray(st.cal_e_shape, float)
    agents: list[AgentDesign] = []
    for i in range(M):
        nb = [j for j in range(M) if j != i and np.any(Ab[i][j] != 0)]
        F_ii = kres.F[4 * i : 4 * i + 4, 4 * i : 4 * i + 4]
        agents.append(
            AgentDesign(
                i,
                Ab[i][i],
                Bb[i][i],
                {j: Ab[i][j] for j in nb},
                kres.K_blocks[i],
                F_ii,
                term.P_blocks[i],
                st.q0 * np.eye(4),
                st.r0 * np.eye(2),
                sets.Box.symmetric(Xi),
                sets.Box.symmetric(Xi),
            )
        )
    # noise part of the robust tube (5.8): fixed, does not scale with l
    Wd = sets.Box.symmetric(st.w_bound)
    Vd = sets.Box.symmetric(st.v_bound)
    A_ep = np.eye(2)
    noise_parts: list[sets.ConvexSet | None] = []
    for a in agents:
        a.noise_tube_shape = (
            Wd.linear_map(P_SELECT) + Vd.linear_map(-P_SELECT @ A_ep) if st.robust else None
        )
        if st.robust:
            noise_parts.append(
                Wd.linear_map(a.A_ii @ P_SELECT)
                + Vd.linear_map(-a.A_ii @ P_SELECT @ A_ep)
                + Vd.linear_map(P_SELECT @ A_ep)
            )
        else:
            noise_parts.append(None)
    # scaling factors l (4.6): the thesis's M^P, and per-facet rows that are tighter
    M_P = -np.eye(M)
    unit = sets.Box.symmetric(Xi)
    normals = sets.box_directions(4) / np.concatenate([Xi, Xi])[:, None]
    gain = 1.0 / (1.0 - st.alpha)
    rows_C, rows_o, owner = [], [], []
    for a in agents:
        per_facet = {
            j: gain * _series_support(a.F_ii, normals, sets.box_hull(unit.linear_map(Aij)))
            for j, Aij in a.A_ij.items()
        }
        for j in per_facet:
            M_P[a.index, j] = gain * _mu(a.F_ii, Xi, sets.box_hull(unit.linear_map(a.A_ij[j])))
        noise = (
            gain * _series_support(a.F_ii, normals, noise_parts[a.index])
            if noise_parts[a.index] is not None
            else np.zeros(len(normals))
        )
        if a.noise_tube_shape is not None:
            noise = noise + np.asarray(a.noise_tube_shape.support(normals))
        for r in range(len(normals)):
            c = np.zeros(M)
            for j, vals in per_facet.items():
                c[j] = vals[r]
            rows_C.append(c)
            rows_o.append(noise[r])
            owner.append(a.index)
    problems: list[str] = []
    notes: list[str] = []
    if np.max(np.real(np.linalg.eigvals(M_P))) >= 0:
        notes.append(
            f"M^P = {np.round(M_P, 4).tolist()} is not Hurwitz: the thesis's sufficient "
            "test fails; the per-facet test decides"
        )
    try:
        l = lmi.scaling_factors(np.array(rows_C), owner, np.array(rows_o), st.l_margin)
    except lmi.LMIError as exc:
        problems.append(
            f"{exc}: with K_aux and the calE shape {Xi.tolist()} the tubes grow "
            "faster than calE (coupling) or the noise alone overflows it"
        )
        l = np.ones(M)
    for a in agents:
        a.cal_e = sets.Box.symmetric(l[a.index] * Xi)
    xbox = sets.Box.symmetric(st.x_max)
    ubox = sets.Box.symmetric(st.u_max)
    for a in agents:
        coupling = sets.box_hull(
            sum(
                (agents[j].cal_e.linear_map(Aij) for j, Aij in a.A_ij.items()),
                start=sets.Zonotope(np.zeros(4), np.zeros((4, 0))),
            )
        )
        W = coupling.as_zonotope()
        if noise_parts[a.index] is not None:
            W = W + noise_parts[a.index]
            a.noise_tube = a.noise_tube_shape
        a.W = W
        a.mrpi = sets.minimal_rpi(a.F_ii, W, st.alpha)
        try:
            a.Z = _template_rpi(a.mrpi.Z, a.F_ii, W, st.template_depth_max, st.template_tolerance)
        except RuntimeError as exc:
            problems.append(f"agent {a.index + 1}: Z: {exc}")
            continue
        tube = a.Z if a.noise_tube is None else sets.SumSet((a.Z, a.noise_tube))
        a.E = a.cal_e.minus(tube)
        KZ = a.Z.linear_map(a.K)
        a.U = (
            sets.HPolytope(*_zonotope_hrep(a.E.as_zonotope().linear_map(a.K)))
            if not a.E.is_empty
            else None
        )
        a.X, a.U_bounds = xbox, ubox
        a.X_hat = xbox.minus(tube)
        a.U_hat = ubox.minus(KZ)
        name = f"agent {a.index + 1}"
        for label, box in (("E", a.E), ("Xhat", a.X_hat), ("Uhat", a.U_hat)):
            if box.is_empty:
                k = int(np.argmax(box.lower - box.upper))
                problems.append(
                    f"{name}: {label} is empty: coordinate {k} needs "
                    f"{box.lower[k] - box.upper[k]:.3g} more (lower {box.lower[k]:.3g} > "
                    f"upper {box.upper[k]:.3g})"
                )
        margin = a.Z.subset_margin(a.cal_e.as_hpolytope())
        if margin <= 0:
            problems.append(f"{name}: Z is not inside calE (margin {margin:.3g})")
    # terminal sets: the largest common lambda <= 1 with lambda Z_i in Xhat_i
    # and K_i lambda Z_i in Uhat_i
    lam = 1.0
    for a in agents:
        if a.Z is None or a.X_hat.is_empty or a.U_hat.is_empty:
            lam = 0.0
            continue
        for box, S in ((a.X_hat, a.Z), (a.U_hat, a.Z.linear_map(a.K))):
            poly = box.as_hpolytope()
            h = np.asarray(S.support(poly.A))
            with np.errstate(divide="ignore"):
                ratios = np.where(h > 0, poly.b / h, np.inf)
            lam = min(lam, float(np.min(ratios)))
    if lam <= 0:
        problems.append(
            f"terminal sets: no positive scaling of Z fits in Xhat and Uhat (lambda = {lam:.3g})"
        )
    for a in agents:
        a.X_f = a.Z.scaled(lam) if lam > 0 and a.Z is not None else None
    return Design(st, case, A, B, Ac, Bc, kres, term, l, M_P, agents, lam, problems, notes)


def _zonotope_hrep(Z: sets.Zonotope) -> tuple[np.ndarray, np.ndarray]:
    """H-representation of a small full-dimensional zonotope (2-D here: U_i = K E_i)."""
    normals = sets.zonotope_facet_normals(Z)
    return normals, np.asarray(Z.support(normals))


# -- the design report ------------------------------------------------------------
def report(d: Design) -> str:
    """The design report: sizes (support values along the axes) of every set,
    K_aux and spectral radii, s and alpha; problems first."""
    st = d.settings
    lines = [
        f"DPC design ({'robust networked, chapter 5' if st.robust else 'nominal, chapter 4'}), "
        f"{len(d.agents)} agents, tau = {d.case.tau_s} s"
    ]
    if d.problems:
        lines.append("INFEASIBLE:")
        lines += [f"  - {p}" for p in d.problems]
    else:
        lines.append("feasible: every set non-empty")
    lines += [f"note: {n}" for n in d.notes]
    lines.append(
        f"K_aux ({st.kaux}): rho(F) = {d.kaux.rho_F:.4f}, rho(F_ii) = "
        + ", ".join(f"{r:.4f}" for r in d.kaux.rho_Fii)
        + (f", LMI margin {d.kaux.lmi_min_eig:.2e}" if d.kaux.lmi_min_eig is not None else "")
    )
    lines.append(
        f"P0 (4.15) margin {d.terminal.margin:.2e}; M^P = {np.round(d.M_P, 4).tolist()}, "
        f"l = {np.round(d.l, 4).tolist()}; terminal scale lambda = {d.terminal_scale:.4f}"
    )
    if st.robust:
        lines.append(f"design bounds: |w| <= {list(st.w_bound)} mm, |v| <= {list(st.v_bound)} mm")
    header = f"  {'set':8s} {'x [mm]':>10s} {'vx [mm/s]':>10s} {'y [mm]':>10s} {'vy [mm/s]':>10s}"
    for a in d.agents:
        lines.append(f"agent {a.index + 1}: K = {np.round(a.K, 4).tolist()}")
        lines.append(
            f"  Rakovic: alpha = {a.mrpi.alpha}, s = {a.mrpi.s}, epsilon = {a.mrpi.epsilon:.3g}; "
            f"Z template: {a.Z.A.shape[0]} facets"
        )
        lines.append(header)
        rows = [
            ("W", a.W),
            ("Z", a.Z),
            ("calE", a.cal_e),
            ("E", a.E),
            ("Xhat", a.X_hat),
            ("Xf", a.X_f),
        ]
        if a.noise_tube is not None:
            rows.insert(2, ("D", a.noise_tube))
        for label, S in rows:
            if S is None:
                lines.append(f"  {label:8s} {'(empty)':>10s}")
                continue
            hi = S.axis_extents()[1]
            empty = isinstance(S, sets.Box) and S.is_empty
            lines.append(
                f"  {label:8s} " + " ".join(f"{v:10.3f}" for v in hi) + ("  EMPTY" if empty else "")
            )
        ub = lambda S: S.axis_extents()[1] if S is not None else [float("nan")] * 2  # noqa: E731
        kz = ub(a.Z.linear_map(a.K))
        lines.append(f"  {'KZ':8s} Fx {kz[0]:9.3f}  Fy {kz[1]:9.3f} mN")
        lines.append(
            f"  {'Uhat':8s} Fx {a.U_hat.upper[0]:9.3f}  Fy {a.U_hat.upper[1]:9.3f} mN"
            + ("  EMPTY" if a.U_hat.is_empty else "")
        )
        if a.U is not None:
            lines.append(f"  {'U=KE':8s} Fx {ub(a.U)[0]:9.3f}  Fy {ub(a.U)[1]:9.3f} mN")
    return "\n".join(lines)


def stack(blocks: Sequence[np.ndarray]) -> np.ndarray:
    return block_diag(*blocks)
