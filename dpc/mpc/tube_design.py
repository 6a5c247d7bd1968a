"""Output-feedback tube DPC: the design whose tube bounds the true state at
the real noise bounds (registry name of its agent: ``tube_dpc``).

Every agent keeps chapter 4's i-DPC problem with these sets
(:mod:`dpc.mpc.error_tube` derives the error system they come from):

- the start is fixed, xhat_i(k|k) = xhat_i(k|k-1) (``Z = {0}`` around the
  previous prediction), from xhat(0) = x(0), Algorithm 4.1's known start;
- xhat_i - xtilde_i in E_i, a box chosen by the designer;
- xhat_i in Xhat_i = X_i - S_i and uhat_i in Uhat_i = U_i - K_i Z_i^u, where
  S_i bounds s_i = x_i - xhat_i and Z_i^u bounds K_i (s_i - P e_i) over every
  set the joint error can reach from the start (the start-up margin);
- the terminal set is the origin, xhat_i(k+N) = 0: with u_i = K_i xhat_i the
  shifted plan stays there whatever the neighbours' references, which are at
  the origin too, so the candidate solution is always feasible;
- the initial references come from one centralised problem with these sets
  and the shortest horizon that reaches the origin (:func:`initial_references`).

Path tracking (6.5) replaces the origin by a goal trajectory of the team
that the nominal model follows (:class:`~dpc.mpc.paths.GoalPath`, checked
against Xhat and Uhat by :func:`goal_path`): xhat_i(k+N) = g_i(k+N), the
costs on xhat - g and uhat - ug. The error system does not depend on the
goal (the model is linear), so the tube and the tightening are the same.

The applied input is u = uhat + K (xbar - xhat) (5.7), xbar the observer's
estimate (:class:`dpc.mpc.state.ObserverState`). So x - xhat stays in S at
every step for every disturbance in the design's boxes, and the true state in
X, the input in U.

Why this module is long: the design is one computation (settings, the error
tube, the tightened sets, the initial references and the goal path checked
against them), and each step reports its own infeasibility with the reason.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from scipy.linalg import block_diag, solve_discrete_are

from . import lmi, sets
from netsim import ConfigurationError

from .design import AgentDesign, Design, DesignError, DesignSettings, start_outside_bounds
from .error_tube import ErrorSystem, NoiseBoxes
from .model import DistributedModel
from .paths import GoalPath, Waypoints
from .qp import AgentQP
from .references import InitialReferences

#: Gains L the design tries when none is given (1 is the predictor (5.2)).
L_GRID = (1.0, 0.7, 0.5, 0.3, 0.2, 0.15, 0.1, 0.07, 0.05)
#: K_aux's decay rates the design tries by default (the LMI of 4.3). The
#: slowest, 0.99, is a time constant of 20 steps for the error: the room
#: grows by a point or less per step beyond 0.97, and a slower K trades the
#: velocity tube for a larger position tube and a slower error.
KAUX_DECAY_GRID = (0.9, 0.93, 0.95, 0.97, 0.98, 0.99)
#: A box far beyond every bound (a constraint that never binds).
_BIG = 1e6


@dataclass(frozen=True, kw_only=True)
class TubeSettings:
    """The design of output-feedback tube DPC.

    Attributes
    ----------
    x_max, u_max : per state and input of an agent
        The bounds (4.3).
    w_low, w_high : per position, mm per step
        The process disturbance's box (3.6).
    v_low, v_high : per position, mm
        The measurement noise's box (3.3): the real one, not a design value.
    E_half : per state
        Half-widths of E_i, the box of xhat_i - xtilde_i.
    age_s : float
        Measurements older than this at a control instant are not used; the
        w of every step since a measurement's sample enter the error set.
    odometry_mm, first_odometry_mm : per position
        Bounds on the error of the known displacements in one estimate update
        and in the first estimate (the system's; see
        :func:`dpc.casestudy.designs.trapezoid_error_mm` for the carts').
    L : float, optional
        The observer's gain; None: the one of :data:`L_GRID` that leaves the
        nominal problem the most room.
    kaux_decay, kaux_objective :
        K_aux by the LMI of 4.3, as chapter 4's design. ``kaux_decay`` is a
        value or a tuple (default :data:`KAUX_DECAY_GRID`): K is then chosen
        with L, the pair (decay, L) that leaves the nominal problem the most
        room.
    q0, r0, kappa :
        Stage weights and (4.15)'s kappa.
    horizon_max : int
        The initial references give up beyond this horizon.
    terms : int
        Terms of the tube's series summed before its tail is bounded.
    qp_backend : str
        The QP backend of the agents and the initial references
        (:class:`~dpc.mpc.design.DesignSettings`'s).
    """

    x_max: tuple[float, ...]
    u_max: tuple[float, ...]
    w_low: tuple[float, ...]
    w_high: tuple[float, ...]
    v_low: tuple[float, ...]
    v_high: tuple[float, ...]
    E_half: tuple[float, ...]
    age_s: float = 0.5
    odometry_mm: tuple[float, ...] = (0.0, 0.0)
    first_odometry_mm: tuple[float, ...] | None = None
    L: float | None = None
    kaux_decay: float | tuple[float, ...] = KAUX_DECAY_GRID
    kaux_objective: str = "min_trace"
    q0: float = 1.0
    r0: float = 1.0
    kappa: float = 0.0
    horizon_max: int = 150
    terms: int = 3000
    qp_backend: str = "daqp"


@dataclass
class AgentTube:
    """What agent i's tube claims and leaves: S_i, Z_i^u, the estimation
    error's extent, and the tightened sets' room."""

    S_low: np.ndarray
    S_high: np.ndarray
    u_low: np.ndarray
    u_high: np.ndarray
    e_low: np.ndarray
    e_high: np.ndarray
    mrpi_S_high: np.ndarray


@dataclass
class TubeDesign(Design):
    """A :class:`Design` whose agents' sets are those of the module docstring.

    ``settings`` holds the equivalent chapter-4 bounds (for the metrics'
    limits); ``tube`` the settings of this design.
    """

    tube: TubeSettings | None = None
    L: float = math.nan
    age_steps: int = 0
    error: ErrorSystem | None = None
    tubes: list[AgentTube] = field(default_factory=list)
    #: (kaux decay, L, room) of every pair the design tried.
    candidates: list[tuple[float, float, float]] = field(default_factory=list)

    def claimed_tube(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """(A, b) with A (x - xhat) <= b: the box S_i on agent i's true-state error."""
        t = self.tubes[i]
        n = t.S_low.size
        return np.vstack([np.eye(n), -np.eye(n)]), np.concatenate([t.S_high, -t.S_low])

    def claimed_estimate_error(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """(A, b) with A e <= b: the box on agent i's position-estimation
        error e = P^T x - phat that the error system reaches (the ``e``
        rows of its tube; :mod:`dpc.mpc.error_tube`)."""
        t = self.tubes[i]
        p = t.e_low.size
        return np.vstack([np.eye(p), -np.eye(p)]), np.concatenate([t.e_high, -t.e_low])


def _agent_rows(es: ErrorSystem, model: DistributedModel, K: np.ndarray,
                P: np.ndarray) -> tuple[np.ndarray, list[tuple[slice, slice, slice]]]:
    """Rows of the directions: every agent's s_i axes, K_i (s_i - P_i e_i), e_i."""
    n = es.n
    rows, where = [], []
    pos = len(model.layout.positions)
    for i in range(model.n_agents):
        own = model.state_slice(i)
        start = sum(len(r) for r in rows)
        S = np.zeros((own.stop - own.start, es.dim))
        S[:, own] = np.eye(own.stop - own.start)
        ui = slice(sum(model.input_sizes[:i]), sum(model.input_sizes[:i + 1]))
        Ku = np.zeros((ui.stop - ui.start, es.dim))
        Ku[:, own] = K[ui, own]
        ei = slice(n + pos * i, n + pos * (i + 1))
        Ku[:, ei] = -K[ui, own] @ P[own, pos * i:pos * (i + 1)]
        E = np.zeros((pos, es.dim))
        E[:, ei] = np.eye(pos)
        rows += [S, Ku, E]
        a = start
        where.append((slice(a, a + S.shape[0]), slice(a + S.shape[0], a + S.shape[0] + Ku.shape[0]),
                      slice(a + S.shape[0] + Ku.shape[0], a + S.shape[0] + Ku.shape[0] + pos)))
    return np.vstack(rows), where


def _tubes(es: ErrorSystem, model: DistributedModel, K: np.ndarray, P: np.ndarray,
           terms: int) -> list[AgentTube]:
    R, where = _agent_rows(es, model, K, P)
    mrpi, sup = es.sup_support(es.directions(R), terms)
    k = R.shape[0]
    hi, lo = sup[:k], -sup[k:]
    out = []
    for s_, u_, e_ in where:
        out.append(AgentTube(lo[s_], hi[s_], lo[u_], hi[u_], lo[e_], hi[e_], mrpi[:k][s_]))
    return out


def _room(t: AgentTube, x_max: np.ndarray, u_max: np.ndarray) -> float:
    """The smallest share of a bound left to the nominal problem."""
    s = np.maximum(t.S_high, -t.S_low)
    u = np.maximum(t.u_high, -t.u_low)
    return float(min(np.min(1 - s / x_max), np.min(1 - u / u_max)))


def design(model: DistributedModel, settings: TubeSettings) -> TubeDesign:
    """The output-feedback tube design of ``model``; never raises for an
    empty set: the problems name it and by how much (``require_feasible``)."""
    st = settings
    A, B = model.A, model.B
    M = model.n_agents
    xs, us = list(model.state_sizes), list(model.input_sizes)
    n, m = model.layout.n_states, model.layout.n_inputs
    x_max, u_max = np.asarray(st.x_max, float), np.asarray(st.u_max, float)
    P = block_diag(*[model.layout.position_select()] * M)
    age_steps = int(math.ceil(st.age_s / model.tau_s - 1e-9))
    noise = NoiseBoxes(np.asarray(st.w_low, float), np.asarray(st.w_high, float),
                       np.asarray(st.v_low, float), np.asarray(st.v_high, float),
                       age_steps, np.asarray(st.odometry_mm, float),
                       None if st.first_odometry_mm is None
                       else np.asarray(st.first_odometry_mm, float))
    E_half = np.tile(np.asarray(st.E_half, float), M)
    decays = st.kaux_decay if isinstance(st.kaux_decay, tuple) else (st.kaux_decay,)
    candidates: list[tuple[float, float, float]] = []
    best: tuple[float, float, float, Any, ErrorSystem, list[AgentTube]] | None = None
    # K and L by the room they leave: the smallest share of any bound that
    # the tightening leaves to the nominal problem (the largest normalised
    # half-width of the tube, minimised)
    for decay in decays:
        kres = lmi.kaux_lmi(A, B, xs, us, decay=decay, objective=st.kaux_objective)
        for L in ((st.L,) if st.L is not None else L_GRID):
            es = ErrorSystem(A, B, kres.K, P, L, xs, noise, E_half)
            tubes = _tubes(es, model, kres.K, P, st.terms)
            room = min(_room(t, x_max, u_max) for t in tubes)
            candidates.append((decay, L, room))
            if best is None or room > best[0] + 1e-12:
                best = (room, decay, L, kres, es, tubes)
    assert best is not None
    _, decay, L, kres, es, tubes = best
    Q0, R0 = st.q0 * np.eye(n * M), st.r0 * np.eye(m * M)
    term = lmi.terminal_weight(kres.F, kres.K, Q0, R0, xs, st.kappa)
    Ab, Bb = model.blocks()
    zero_n = sets.HPolytope(sets.box_directions(n), np.zeros(2 * n))
    agents, problems = [], []
    for i in range(M):
        own = model.state_slice(i)
        t = tubes[i]
        X_hat = sets.Box(-x_max - t.S_low, x_max - t.S_high)
        U_hat = sets.Box(-u_max - t.u_low, u_max - t.u_high)
        for box, what in ((X_hat, "Xhat = X - S"), (U_hat, "Uhat = U - K Z^u")):
            short = box.lower - box.upper
            if np.any(short > 0):
                problems.append(f"agent {i + 1}: {what} is empty: needs "
                                f"{float(short.max()):.1f} more")
        nb = [j for j in range(M) if j != i and np.any(Ab[i][j] != 0)]
        agents.append(AgentDesign(
            index=i, A_ii=Ab[i][i], B_ii=Bb[i][i], A_ij={j: Ab[i][j] for j in nb},
            K=kres.K_blocks[i], F_ii=kres.F[own, own], P0=term.P_blocks[i],
            Q0=st.q0 * np.eye(n), R0=st.r0 * np.eye(m),
            cal_e=sets.Box.symmetric(st.E_half), W=sets.Box.symmetric(np.zeros(n)),
            Z=zero_n, E=sets.Box.symmetric(st.E_half),
            U=sets.HPolytope(sets.box_directions(m), np.full(2 * m, _BIG)),
            X=sets.Box.symmetric(x_max), U_bounds=sets.Box.symmetric(u_max),
            X_hat=X_hat if not X_hat.is_empty else None,
            U_hat=U_hat if not U_hat.is_empty else None, X_f=zero_n))
    if es.rho >= 1.0:
        problems.append(f"the error system is not stable: rho(Phi) = {es.rho:.4f}")
    base = DesignSettings(x_max=tuple(st.x_max), u_max=tuple(st.u_max),
                          cal_e_shape=tuple(st.E_half),
                          w_bound=tuple(np.maximum(np.abs(st.w_low), np.abs(st.w_high))),
                          v_bound=tuple(np.maximum(np.abs(st.v_low), np.abs(st.v_high))),
                          robust=True, kaux_decay=decay, q0=st.q0, r0=st.r0,
                          kappa=st.kappa, horizon_max=st.horizon_max,
                          qp_backend=st.qp_backend)
    return TubeDesign(settings=base, model=model, kaux=kres, terminal=term,
                      l=np.ones(M), M_P=np.zeros((M, M)), agents=agents,
                      terminal_scale=0.0, problems=problems, tube=st, L=L,
                      age_steps=age_steps, error=es, tubes=tubes, candidates=candidates)


def centralized_agent(d: TubeDesign) -> AgentDesign:
    """The whole team as one agent with the tightened sets and the origin as
    terminal set (for the initial references)."""
    n, m = sum(d.model.state_sizes), sum(d.model.input_sizes)
    Xl = np.concatenate([a.X_hat.lower for a in d.agents])
    Xh = np.concatenate([a.X_hat.upper for a in d.agents])
    Ul = np.concatenate([a.U_hat.lower for a in d.agents])
    Uh = np.concatenate([a.U_hat.upper for a in d.agents])
    zero = sets.HPolytope(sets.box_directions(n), np.zeros(2 * n))
    return AgentDesign(
        index=-1, A_ii=d.A, B_ii=d.B, A_ij={}, K=d.kaux.K, F_ii=d.kaux.F,
        P0=block_diag(*[a.P0 for a in d.agents]), Q0=block_diag(*[a.Q0 for a in d.agents]),
        R0=block_diag(*[a.R0 for a in d.agents]),
        cal_e=sets.Box.symmetric([_BIG] * n), W=sets.Box.symmetric([0.0] * n), Z=zero,
        E=sets.Box.symmetric([_BIG] * n),
        U=sets.HPolytope(sets.box_directions(m), np.full(2 * m, _BIG)),
        X=sets.Box.symmetric([_BIG] * n), U_bounds=sets.Box.symmetric([_BIG] * m),
        X_hat=sets.Box(Xl, Xh), U_hat=sets.Box(Ul, Uh), X_f=zero)


def goal_path(d: TubeDesign, waypoints: Waypoints, max_steps: int = 100_000) -> GoalPath:
    """The team's :class:`GoalPath` of ``waypoints``, checked to stay in
    every agent's Xhat and Uhat from the start until it has come to rest
    at the last waypoint (its ramp done, within 1e-6 of the equilibrium;
    after that it stays there).

    Raises
    ------
    ConfigurationError
        Naming the first step, agent and bound the path leaves: a goal
        outside the tightened sets, or one that moves faster than their
        velocities (lower ``max_rate_mm_s``) or needs more force than Uhat
        leaves (a spring stretched too far).
    """
    d.require_feasible()
    # the path is computed ahead, for the whole team: a centralised LQR gain
    # (Q = I, R = I in mm, mm/s and mN) follows the waypoints closely; the
    # tube's K_aux is chosen for the tube and may be slow (decay 0.99)
    A, B = d.model.A, d.model.B
    X = solve_discrete_are(A, B, np.eye(len(A)), np.eye(B.shape[1]))
    K = -np.linalg.solve(np.eye(B.shape[1]) + B.T @ X @ B, B.T @ X @ A)
    path = GoalPath(d.model, waypoints, K)
    tau = d.model.tau_s
    k_end = int(math.ceil(waypoints.times_s[-1] / tau))
    if k_end > max_steps:
        # (computing the path step by step to a waypoint at 1e12 s never ended)
        raise ConfigurationError(f"setup.goals.times_s: the last waypoint, at "
                                 f"{waypoints.times_s[-1]:g} s, is past the "
                                 f"{max_steps * tau:.0f} s the goal path is computed for")
    final, _ = path.equilibrium(max_steps)
    while True:
        x_eq, _ = path.equilibrium(k_end)
        g_end, _ = path.team(k_end, k_end)
        if np.allclose(x_eq, final, rtol=0, atol=1e-9) and \
                np.max(np.abs(g_end[0] - final)) < 1e-6:
            break
        if k_end >= max_steps:
            raise ConfigurationError(f"setup.goals: the goal path has not come to rest "
                                     f"within {max_steps * tau:.0f} s")
        k_end += 50
    g, ug = path.team(0, k_end)
    layout = d.model.layout
    for i, a in enumerate(d.agents):
        gi = g[:, d.model.state_slice(i)]
        ui = ug[:, sum(d.model.input_sizes[:i]):sum(d.model.input_sizes[:i + 1])]
        for vals, box, labels, what in ((gi, a.X_hat, layout.state_labels, "Xhat"),
                                        (ui, a.U_hat, layout.input_labels, "Uhat")):
            over = np.maximum(vals - box.upper, box.lower - vals)
            if np.any(over > 0):
                k, c = np.unravel_index(int(np.argmax(over)), over.shape)
                raise ConfigurationError(
                    f"setup.goals: the goal path leaves agent {i + 1}'s {what} at "
                    f"{k * tau:.1f} s: {labels[c]} = {vals[k, c]:.1f}, bounds "
                    f"[{box.lower[c]:.1f}, {box.upper[c]:.1f}] (a goal outside the tightened "
                    "sets, moving too fast for them: lower max_rate_mm_s, or a spring "
                    "stretched beyond what Uhat can hold)")
    return path


def initial_references(d: TubeDesign, x0: np.ndarray,
                       path: GoalPath | None = None) -> InitialReferences:
    """The shortest horizon N at which the team's centralised problem (the
    tightened sets, the origin, or ``path``'s g(N), as terminal set) is
    feasible from ``x0``, and its plan as every agent's references (so
    xhat - xtilde = 0 in E at k = 0).

    Feasibility grows with N for the origin (a feasible plan extended by
    zeros stays feasible), so N is found by bisection; with a goal path the
    bisection's N is feasible, if perhaps not the least. Raises
    :class:`DesignError` if no N up to ``horizon_max`` is feasible.
    """
    d.require_feasible()
    x0 = np.asarray(x0, float)
    if (why := start_outside_bounds(d, x0)) is not None:
        raise DesignError(f"tube DPC: {why}")
    c = centralized_agent(d)

    def solve(N: int):
        qp = AgentQP(c, N, backend=d.settings.qp_backend)
        n = c.n
        goal, u_goal = (None, None) if path is None else path.team(0, N)
        return qp.solve(x0, np.zeros((N, n)), np.zeros((N, c.m)), np.zeros((N, n)), goal,
                        None if u_goal is None else u_goal[:N])

    hmax = d.tube.horizon_max if d.tube is not None else 150
    top = solve(hmax)
    target = "the origin" if path is None else "the goal path"
    if not top.ok:
        raise DesignError(f"tube DPC: no plan reaches {target} from x(0) = "
                          f"{np.round(x0, 1).tolist()} within N = {hmax} steps "
                          f"({top.status}): x(0) is outside the feasible region")
    lo, hi, best = 0, hmax, top
    while hi - lo > 1:
        mid = (lo + hi) // 2
        sol = solve(mid)
        if sol.ok:
            hi, best = mid, sol
        else:
            lo = mid
    N = hi
    x_ref, u_ref = [], []
    for i in range(len(d.agents)):
        s, ui = d.model.state_slice(i), slice(sum(d.model.input_sizes[:i]),
                                              sum(d.model.input_sizes[:i + 1]))
        x_ref.append(best.x_plan[:N, s].copy())
        u_ref.append(best.u_plan[:N, ui].copy())
    return InitialReferences(N, x_ref, u_ref)

