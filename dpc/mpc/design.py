"""The DPC design: every set, gain and weight of thesis chapters 4 and 5, and
what went wrong (the report is :mod:`dpc.mpc.report`).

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
(4.6), solved as an LP/LMI by :func:`dpc.mpc.lmi.scaling_factors`.

The design knows the system only as a :class:`~dpc.mpc.model.DistributedModel`
and the problem's bounds only as :class:`DesignSettings`: the case study gives
both (:mod:`dpc.casestudy.model`, :mod:`dpc.casestudy.designs`).

Why this module is long: :func:`design` is one computation of about 200
lines whose steps share every intermediate set (cutting it up would only pass
them around), and the settings and result types it reads and fills sit beside
it; the tube computations it calls are :mod:`dpc.mpc.tubes`, the report
:mod:`dpc.mpc.report`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Literal
import numpy as np

from netsim import ConfigurationError
from netsim.core import cache
from netsim.experiments import SetupError

from . import lmi, local, sets, tubes
from .model import DistributedModel


@dataclass(frozen=True, kw_only=True)
class DesignSettings:
    """The design parameters that matter, each a setting.

    The problem's bounds (``x_max``, ``u_max``, ``cal_e_shape``, ``w_bound``,
    ``v_bound``) have no default: they belong to the system (the thesis's are
    :data:`dpc.casestudy.designs.THESIS_SETTINGS`). The algorithm's
    parameters default to the thesis's choices.

    Attributes
    ----------
    x_max, u_max :
        State and input bounds (4.3), one per state and input of an agent.
    cal_e_shape :
        Xi_i: shape of calE_i, one per state of an agent.
    w_bound, v_bound :
        *Design* bounds for w (per step) and v, symmetric boxes, one per
        position (chapter 5); separate from the noise a simulation draws.
    robust : bool
        Chapter 5's robust networked DPC (else chapter 4's nominal DPC).
    alpha : float
        Rakovic's alpha for every agent (thesis: 0.01).
    kaux : {"lmi", "lqr"}
        How K_aux is found: the LMI of 4.3 (with ``kaux_decay`` the bound on
        rho(F) and ``kaux_objective`` "min_trace" or "feasibility"), or each
        agent's LQR with ``lqr_q`` (one per state; default I), ``lqr_r``.
    q0, r0 : float
        Stage weights Q_i^0 = q0 I, R_i^0 = r0 I (thesis: identity).
    kappa : float
        (4.15)'s kappa.
    l_margin : float
        Margin of M^P l + offset <= -margin l.
    template_depth_max : int
        Largest k of the template directions +-e_m F_ii^k for Z_i.
    template_tolerance : float
        Accept the first template within this relative size of Rakovic's set.
    horizon_max : int
        Algorithm 4.1 gives up beyond this horizon.
    qp_backend : str
        The solver of the agents' QPs and of Algorithm 4.1's, by
        :data:`~dpc.mpc.qp_backends.qp_backend_registry` name: ``daqp``
        (default: the condensed problem on DAQP) or ``clarabel`` (the sparse
        problem on Clarabel, the reference). LMIs and LPs always use Clarabel.
    scope : {"agents", "global"}
        How the three system-wide problems of chapter 4 (K_aux's LMI, (4.15),
        the scaling factors l) are solved: ``agents`` (default) poses each on
        every agent's neighbourhood and checks the result on the whole
        system (:mod:`dpc.mpc.local`; for two agents each neighbourhood is
        the whole system, so it is the thesis's design); ``global`` poses
        each once on the whole system, as the thesis does.
    """

    x_max: tuple[float, ...]
    u_max: tuple[float, ...]
    cal_e_shape: tuple[float, ...]
    w_bound: tuple[float, ...]
    v_bound: tuple[float, ...]
    robust: bool = False
    alpha: float = 0.01
    kaux: Literal["lmi", "lqr"] = "lmi"
    kaux_decay: float = 0.95
    kaux_objective: Literal["min_trace", "feasibility"] = "min_trace"
    lqr_q: tuple[float, ...] | None = None
    lqr_r: float = 1.0
    q0: float = 1.0
    r0: float = 1.0
    kappa: float = 0.0
    l_margin: float = 0.05
    template_depth_max: int = 63
    template_tolerance: float = 0.1
    horizon_max: int = 100
    qp_backend: str = "daqp"
    scope: Literal["agents", "global"] = "agents"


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
    mrpi: tubes.MinimalRPI | None = None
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


class DesignError(SetupError):
    """The design is infeasible; the message says which set and by how much."""


@dataclass
class Design:
    """The whole design and what went wrong, if anything."""

    settings: DesignSettings
    model: DistributedModel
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

    # the model's matrices, by the names chapters 3 and 4 give them
    @property
    def A(self) -> np.ndarray:
        return self.model.A

    @property
    def B(self) -> np.ndarray:
        return self.model.B

    @property
    def A_cont(self) -> np.ndarray | None:
        return self.model.A_cont

    @property
    def B_cont(self) -> np.ndarray | None:
        return self.model.B_cont

    def claimed_tube(self, i: int) -> tuple[np.ndarray, np.ndarray] | None:
        """Where this design claims agent i's TRUE state lies around a plan's
        nominal state: (A, b) with x_i(t) - x̂_i in {e : A e <= b}
        (:class:`dpc.mpc.claims.ClaimsTube`; t and x̂_i are a ``plan``
        record's ``state_time_s`` and ``x_hat``).

        - Chapter 4's DPC takes its measurement as the state and keeps
          x - x̂ in Z_i (4.4): the claim is Z_i, the RPI template.
        - Chapter 5's robust DPC (``settings.robust``) keeps x̄ - x̂ in Z_i
          for its prediction x̄ (5.8), and bounds the prediction error by
          x - x̄ in D = P(W (+) -A_ep V) (5.6); so the claim on the true state
          is x - x̂ in Z_i (+) D, the set the thesis tightens X by
          (x in x̂ (+) Z_i (+) D, end of 5.2). It is given with Z_i's facet
          normals, each moved out by D's support: the tightest polyhedron
          with those normals that contains Z_i (+) D (a state outside it is
          outside Z_i (+) D).

        None if agent i has no tube (its design failed).
        """
        a = self.agents[i]
        if a.Z is None:
            return None
        A, b = a.Z.A, a.Z.b
        if self.settings.robust and a.noise_tube is not None:
            b = b + np.asarray(a.noise_tube.support(A))
        return A, b

    def claimed_estimate_error(self, i: int) -> tuple[np.ndarray, np.ndarray] | None:
        """Where chapter 5's robust DPC claims the error of its prediction
        x̄ lies: P^T (x - x̄) in D = W (+) -A_ep V (5.6), with the design's
        boxes |w| <= w_bound, |v| <= v_bound, as (A, b) on the positions
        (:meth:`dpc.mpc.claims.ClaimsTube.claimed_estimate_error`). None for
        chapter 4's DPC (it plans from the measurement itself) and for an
        agent without a tube."""
        a = self.agents[i]
        if not self.settings.robust or a.noise_tube is None:
            return None
        P = self.model.layout.position_select()
        A = sets.box_directions(P.shape[1])
        return A, np.asarray(a.noise_tube.support(A @ P.T), float)

    def require_feasible(self) -> None:
        """Raise :class:`DesignError` listing the problems (never run silently)."""
        if self.problems:
            raise DesignError("infeasible DPC design:\n  " + "\n  ".join(self.problems))


#: In-process memo of :func:`cached_design`, by cache key, newest last.
_DESIGNS: dict[str, Design] = {}
#: Designs kept in memory (a sweep over design settings builds many).
_DESIGNS_KEPT = 16


def cached_design(model: DistributedModel, settings: Any,
                  build: Callable[[DistributedModel, Any], Design] | None = None) -> Design:
    """``build(model, settings)`` (default :func:`design`), computed once for
    each (builder, model, settings) value: in memory for the process, and on
    disk (:mod:`netsim.core.cache`) for every process and session with the
    same code (the workers of a sweep, repeated ``netsim run``). A design is
    never modified after it is built."""
    build = build or design
    kind = "design" if build is design else f"design/{build.__module__}.{build.__qualname__}"
    key = cache.key(kind, settings, *model.cache_parts(), code=(str(Path(__file__).parent),))
    d = _DESIGNS.get(key)
    if d is None:
        d = cache.load(key)
        if not isinstance(d, Design):
            with cache.computing():     # (the same bits whatever the caller's BLAS threads)
                d = build(model, settings)
            cache.store(key, d)
        d.__dict__["_cache_key"] = key   # Algorithm 4.1's results are cached under it
        if len(_DESIGNS) >= _DESIGNS_KEPT:
            del _DESIGNS[next(iter(_DESIGNS))]
        _DESIGNS[key] = d
    return d


def _check_sizes(model: DistributedModel, st: DesignSettings) -> None:
    """The settings' bounds must have one entry per state, input, position."""
    lay = model.layout
    for name, size in (("x_max", lay.n_states), ("cal_e_shape", lay.n_states),
                       ("u_max", lay.n_inputs), ("w_bound", len(lay.positions)),
                       ("v_bound", len(lay.positions))):
        if len(getattr(st, name)) != size:
            raise ConfigurationError(f"design setting {name} needs {size} entries, "
                                     f"got {list(getattr(st, name))}")
    if st.lqr_q is not None and len(st.lqr_q) != lay.n_states:
        raise ConfigurationError(f"design setting lqr_q needs {lay.n_states} entries")


def _scaling_note(A: np.ndarray, B: np.ndarray) -> str:
    """What the model's numbers say when its LMIs fail: the span of A's and B's
    entries (extreme case values, a control period of 1e-12 s or a spring of
    1e9, make a span no solver works with)."""
    entries = np.abs(np.concatenate([A.ravel(), B.ravel()]))
    entries = entries[entries > 0]
    lo, hi = float(entries.min()), float(entries.max())
    note = f" (the model's A and B have entries from {lo:.3g} to {hi:.3g}"
    if hi / lo > 1e8:
        return note + ": a span no solver resolves; look at the case's tau_s, masses and " \
                      "spring)"
    return note + ")"


def design(model: DistributedModel, settings: DesignSettings) -> Design:
    """Compute the DPC design of ``model`` with ``settings``.

    Never raises for an infeasible design: the problems are listed in
    ``Design.problems`` (and ``Design.require_feasible()`` raises with them).
    Raises :class:`dpc.mpc.lmi.LMIError` if Assumption 1 or (4.15) cannot be
    met, :class:`~netsim.errors.ConfigurationError` for settings that do not
    fit the model.
    """
    st = settings
    _check_sizes(model, st)
    A, B = model.A, model.B
    M = model.n_agents
    xs, us = list(model.state_sizes), list(model.input_sizes)
    n, m = model.layout.n_states, model.layout.n_inputs
    Ab, Bb = model.blocks()
    for i in range(M):
        for j in range(M):
            if i != j and np.any(Bb[i][j] != 0):
                raise ConfigurationError("DPC here assumes B_ij = 0 for i != j (4.4)")
    if st.scope not in ("agents", "global"):
        raise ConfigurationError(f"scope must be 'agents' or 'global', got {st.scope!r}")
    per_agent = st.scope == "agents"
    hoods = local.neighbourhoods(Ab)
    problems: list[str] = []
    notes: list[str] = []
    if st.kaux not in ("lmi", "lqr"):
        raise ConfigurationError(f"kaux must be 'lmi' or 'lqr', got {st.kaux!r}")
    step = (f"K_aux by the LMI of 4.3 with rho(F) <= kaux_decay = {st.kaux_decay}"
            if st.kaux == "lmi" else "K_aux by LQR")
    try:
        if st.kaux == "lmi" and per_agent:
            kres = local.kaux_agents(A, B, xs, us, hoods, decay=st.kaux_decay,
                                     objective=st.kaux_objective)
        elif st.kaux == "lmi":
            kres = lmi.kaux_lmi(A, B, xs, us, decay=st.kaux_decay,
                                objective=st.kaux_objective)
        else:
            kres = lmi.kaux_lqr(A, B, xs, us, st.lqr_q or (1.0,) * n, st.lqr_r)
        step = f"P0 by (4.15) with q0 = {st.q0}, r0 = {st.r0}"
        if per_agent:
            term, check = local.terminal_agents(kres.F, kres.K_blocks, st.q0, st.r0, xs, us,
                                                hoods, st.kappa)
            if check.scale != 1.0:
                notes.append(f"P0 (4.15): the agents' P_i (each from its neighbourhood) are "
                             f"scaled by {check.scale:.4g} to meet (4.15) on the whole system")
        else:
            term = lmi.terminal_weight(kres.F, kres.K, st.q0 * np.eye(n * M),
                                       st.r0 * np.eye(m * M), xs, st.kappa)
    except lmi.LMIError as exc:
        # "Clarabel: NumericalError" alone names neither the step nor the cause
        raise lmi.LMIError(f"{step}: {exc}{_scaling_note(A, B)}") from None
    Xi = np.asarray(st.cal_e_shape, float)
    agents: list[AgentDesign] = []
    for i in range(M):
        nb = [j for j in range(M) if j != i and np.any(Ab[i][j] != 0)]
        own = model.state_slice(i)
        F_ii = kres.F[own, own]
        agents.append(
            AgentDesign(
                i,
                Ab[i][i],
                Bb[i][i],
                {j: Ab[i][j] for j in nb},
                kres.K_blocks[i],
                F_ii,
                term.P_blocks[i],
                st.q0 * np.eye(n),
                st.r0 * np.eye(m),
                sets.Box.symmetric(Xi),
                sets.Box.symmetric(Xi),
            )
        )
    # noise part of the robust tube (5.8): fixed, does not scale with l
    P_select = model.layout.position_select()
    Wd = sets.Box.symmetric(st.w_bound)
    Vd = sets.Box.symmetric(st.v_bound)
    A_ep = np.eye(P_select.shape[1])
    noise_parts: list[sets.ConvexSet | None] = []
    for a in agents:
        a.noise_tube_shape = (
            Wd.linear_map(P_select) + Vd.linear_map(-P_select @ A_ep) if st.robust else None
        )
        if st.robust:
            noise_parts.append(
                Wd.linear_map(a.A_ii @ P_select)
                + Vd.linear_map(-a.A_ii @ P_select @ A_ep)
                + Vd.linear_map(P_select @ A_ep)
            )
        else:
            noise_parts.append(None)
    # scaling factors l (4.6): the thesis's M^P, and per-facet rows that are tighter
    M_P = -np.eye(M)
    unit = sets.Box.symmetric(Xi)
    normals = sets.box_directions(n) / np.concatenate([Xi, Xi])[:, None]
    gain = 1.0 / (1.0 - st.alpha)
    rows_C, rows_o, rows_first, owner = [], [], [], []
    memo: dict[bytes, Any] = {}
    for a in agents:
        per_facet, first = {}, np.zeros(len(normals))
        for j, Aij in a.A_ij.items():
            coupling = sets.box_hull(unit.linear_map(Aij))
            per_facet[j], M_P[a.index, j] = _memo(
                memo, ("series", a.F_ii, Aij),
                lambda F=a.F_ii, c=coupling: (gain * tubes.series_support(F, normals, c),
                                              gain * tubes.mu(F, Xi, c)))
            first += gain * np.asarray(coupling.support(normals))
        noise = (
            gain * tubes.series_support(a.F_ii, normals, noise_parts[a.index])
            if noise_parts[a.index] is not None
            else np.zeros(len(normals))
        )
        if a.noise_tube_shape is not None:
            noise = noise + np.asarray(a.noise_tube_shape.support(normals))
        for r in range(len(normals)):
            rows_C.append({j: vals[r] for j, vals in per_facet.items()})
            rows_o.append(noise[r])
            rows_first.append(first[r])
            owner.append(a.index)
    C = np.zeros((len(rows_C), M))
    for r, row in enumerate(rows_C):
        for j, v in row.items():
            C[r, j] = v
    if np.max(np.real(np.linalg.eigvals(M_P))) >= 0:
        shown = np.round(M_P, 4).tolist() if M <= 4 else f"({M} x {M})"
        notes.append(
            f"M^P = {shown} is not Hurwitz: the thesis's sufficient "
            "test fails; the per-facet test decides"
        )
    rows_o_arr = np.array(rows_o)
    if per_agent:
        sc = local.scaling_agents(C, owner, rows_o_arr, st.l_margin)
        l = sc.l
        if not sc.feasible:
            problems += _scaling_problems(sc, C, owner, rows_o_arr, np.array(rows_first),
                                          model.layout.state_labels, Xi, st.l_margin)
            l = np.ones(M)
    else:
        try:
            l = lmi.scaling_factors(C, owner, rows_o_arr, st.l_margin)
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
    flat: dict[str, list[int]] = {}     # why W is flat -> the agents it is so for
    for a in agents:
        coupling = sets.box_hull(
            sum(
                (agents[j].cal_e.linear_map(Aij) for j, Aij in a.A_ij.items()),
                start=sets.Zonotope(np.zeros(n), np.zeros((n, 0))),
            )
        )
        W = coupling.as_zonotope()
        if noise_parts[a.index] is not None:
            W = W + noise_parts[a.index]
            a.noise_tube = a.noise_tube_shape
        a.W = W
        why = _flat_disturbance(W, Xi)
        if why is not None:
            # (the mRPI's outer bound is built on W's facets: a flat W has none)
            flat.setdefault(why, []).append(a.index + 1)
            continue
        # a twin agent's tube (same F_ii and W to 12 digits) is reused once it
        # is proven RPI for this agent's own F_ii and W
        key = ("tube", a.F_ii, W.center, W.generators)
        found = memo.get(local._key(*key))
        if found is not None and tubes.rpi_violation_exact(found[1], a.F_ii, W) <= \
                1e-9 * max(1.0, float(np.max(np.abs(found[1].b)))):
            a.mrpi, a.Z = found
        else:
            a.mrpi = tubes.minimal_rpi(a.F_ii, W, st.alpha)
            try:
                a.Z = tubes.template_rpi(a.mrpi.Z, a.F_ii, W, st.template_depth_max,
                                         st.template_tolerance)
            except sets.SetError as exc:
                problems.append(f"agent {a.index + 1}: Z: {exc}")
                continue
            memo[local._key(*key)] = (a.mrpi, a.Z)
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
    problems += [f"agent{'s' if len(who) > 1 else ''} {', '.join(map(str, who))}: {why}"
                 for why, who in flat.items()]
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
    if lam <= 0 and not flat:     # (agents without a tube are reported above)
        problems.append(
            f"terminal sets: no positive scaling of Z fits in Xhat and Uhat (lambda = {lam:.3g})"
        )
    for a in agents:
        a.X_f = a.Z.scaled(lam) if lam > 0 and a.Z is not None else None
    return Design(st, model, kres, term, l, M_P, agents, lam, problems, notes)


def _flat_disturbance(W: sets.Zonotope, Xi: np.ndarray) -> str | None:
    """Why an agent's disturbance set W has an empty interior, or None if
    it has none: the tube design (the mRPI set's outer bound, 4.4) is built
    on W's facets. Either W is flat (springs that all lie along one axis
    couple nothing across it), or it is too small for the set computations
    to resolve (generators below :data:`sets.GENERATOR_TOL`)."""
    n = W.generators.shape[0]
    shape = f"{n} state directions"
    rank = int(np.linalg.matrix_rank(W.generators)) if W.generators.size else 0
    if rank < n:
        return (f"the disturbance set W (the neighbours' coupling through the "
                f"springs, plus the design's noise) spans {rank} of its {shape}, and the "
                "tube design needs all: a linearised spring pulls along its rest direction "
                "only, so springs that all lie along one axis couple nothing across it. Rest "
                "the agents so that each agent's springs are not all parallel (a chain along "
                "a diagonal, a grid of 2 rows or more), or give design.w_bound noise in every "
                "direction")
    G = sets.resolved_generators(W)
    rank = int(np.linalg.matrix_rank(G)) if G.size else 0
    if rank < n:
        biggest = float(np.max(np.linalg.norm(W.generators, axis=0)))
        return (f"the disturbance set W is too small for the set "
                f"computations: its generators longer than {sets.GENERATOR_TOL:g} span "
                f"{rank} of its {shape} (the longest is {biggest:.3g}). W scales with "
                f"design.cal_e_shape ({Xi.tolist()}) and the design's noise "
                "(design.w_bound, design.v_bound): make them larger")
    return None


def start_outside_bounds(d: Design, x0: np.ndarray) -> str | None:
    """Why x(0) cannot start a run of design ``d``, or None: a coordinate of
    some agent outside the state bounds X (``x_max``), where no plan can
    start (a QP given such a start may even "solve" it numerically, with
    numbers too large to mean anything). The worst coordinate is named."""
    x0 = np.asarray(x0, float)
    bound = np.asarray(d.settings.x_max, float)
    labels = d.model.layout.state_labels
    worst: tuple[float, int, int] | None = None
    for i in range(d.model.n_agents):
        x = x0[d.model.state_slice(i)]
        excess = np.where(np.isfinite(x), np.abs(x) - bound, np.inf)
        k = int(np.argmax(excess))
        if excess[k] > 0 and (worst is None or excess[k] > worst[0]):
            worst = (float(excess[k]), i, k)
    if worst is None:
        return None
    excess, i, k = worst
    return (f"x(0) is outside the state bounds X (design.x_max): agent {i + 1}'s "
            f"{labels[k]} is {x0[d.model.state_slice(i)][k]:.4g}, beyond its bound "
            f"{bound[k]:g} by {excess:.4g}")


def _memo(memo: dict[bytes, Any], key: tuple, compute: Callable[[], Any]) -> Any:
    """``compute()`` once per design for bit-equal inputs."""
    k = b"|".join(np.ascontiguousarray(p, float).tobytes() if isinstance(p, np.ndarray)
                  else repr(p).encode() for p in key)
    if k not in memo:
        memo[k] = compute()
    return memo[k]


def _scaling_problems(sc: local.Scaling, C: np.ndarray, owner: list[int], offset: np.ndarray,
                      first: np.ndarray, labels: tuple[str, ...], Xi: np.ndarray,
                      margin: float) -> list[str]:
    """Why no scaling factors l exist (4.6), agent by agent: the tubes' gain
    around the agents' loop, then each agent whose facet cannot hold its
    neighbours' tubes even with equal l (the coupling share sum_j c_rj, of
    which the first step's, F^0 = I, is the same for every K_aux), by how
    much, worst first."""
    n = len(labels)
    allowed = 1.0 - margin
    out = [f"scaling factors l (4.6): no l fits the tubes in calE (shape {Xi.tolist()}): "
           f"each agent's LP in its own l_i, given its neighbours', grows {sc.growth:.4f}x "
           f"per round after {sc.iterations} rounds (the tubes' gain around the agents' loop)"]
    worst: dict[int, tuple[float, int]] = {}
    for r, i in enumerate(owner):
        g = float(C[r].sum())
        if g >= allowed and g > worst.get(i, (0.0, 0))[0]:
            worst[i] = (g, r)
    for i, (g, r) in sorted(worst.items(), key=lambda kv: -kv[1][0])[:5]:
        facet = f"{labels[(r % (2 * n)) % n]}{'+' if (r % (2 * n)) < n else '-'}"
        out.append(f"agent {i + 1}: facet {facet}: its neighbours' tubes take {g:.3f} of calE "
                   f"with equal l (at most {allowed:.3f}: over by {g - allowed:.3f}); "
                   f"{first[r]:.3f} of it in the first step, whatever K_aux")
    if not worst:
        out.append("every agent fits its neighbours' tubes with equal l: the noise part "
                   f"(largest {float(np.max(offset)):.3g}) overflows calE")
    if len(worst) > 5:
        out.append(f"... and {len(worst) - 5} more agents over the limit")
    return out


def _zonotope_hrep(Z: sets.Zonotope) -> tuple[np.ndarray, np.ndarray]:
    """H-representation of a small full-dimensional zonotope (2-D here: U_i = K E_i)."""
    normals = sets.zonotope_facet_normals(Z)
    return normals, np.asarray(Z.support(normals))
