"""The metrics of a carts or replica run (``metrics.json`` and the sweep
summary's columns), made to see failure: settling, overshoot (on every axis,
one that starts at its goal included) and IAE per agent and axis; the true
state checked against the tube its controller's design claims, at every
plan, and the state each plan started from against the error bound the
design claims for it; violations of the state and input bounds; steps
without a state, infeasible QPs and fallbacks, per agent and in total;
packets; the waypoints of path tracking. docs/cli.md defines every field."""
from __future__ import annotations

from typing import Any, Callable, Iterable, Iterator, Mapping, Sequence

import numpy as np

from netsim import Simulation
from netsim.experiments import metrics as m

from ..mpc import sets
from ..mpc.agent import AgentStats, DPCAgent
from ..mpc.centralized import CentralizedMPC
from ..mpc.claims import ClaimsTube
from ..mpc.design import Design
from ..mpc.model import AgentLayout
from ..mpc.paths import Waypoints
from .collect import Plan, trace_fallbacks, trace_plans

#: (t, x, u) of the whole plant: times (T,), states (T, 4M), inputs (T, 2M).
Series = tuple[np.ndarray, np.ndarray, np.ndarray]
#: The true state of every agent at an instant (s), or None where it is not known.
TruthAt = Callable[[float], Sequence[np.ndarray] | None]
#: How far (mm, or mm/s on a velocity facet) beyond a facet counts as an exit:
#: the QP's tolerance, since 6.1's solutions touch facets.
EXIT_TOLERANCE = 1e-6


def run_metrics(sim: Simulation, series: Series,
                agents: Sequence[DPCAgent] | Sequence[CentralizedMPC], design: Design,
                settling_band_mm: float | None = None, *, claims: ClaimsTube | None = None,
                truth: TruthAt | None = None,
                applied: Sequence[np.ndarray] | None = None,
                plans: Mapping[str, Iterable[Plan]] | None = None,
                fallbacks: Mapping[str, Sequence[bool]] | None = None) -> dict[str, Any]:
    """Every metric of a run (docs/cli.md, "metrics.json").

    Parameters
    ----------
    sim : Simulation
        Its trace holds the ``plan``, ``qp`` and packet records.
    series : Series
        The true state and held input on the run's state grid.
    agents : list
        The controllers: one DPC agent per agent, or the one centralised MPC.
    design : Design
        Its settings give the bounds (``x_max``, ``u_max``), its model the
        agents' layout.
    settling_band_mm : float, optional
        Settling band (default 2 % of the largest initial deviation); also
        the band of :func:`netsim.experiments.metrics.overshoot_beyond`.
    claims : ClaimsTube, optional
        The tube the controllers' design claims (default ``design``).
    truth : callable, optional
        The true state per agent at an instant; default: the series at its
        own instants (plans off its grid are then counted as unchecked).
    applied : list of arrays, optional
        Every input applied to each agent, (K_i, m); default the series'
        held inputs.
    plans, fallbacks : mappings, optional
        Per controller source, its plans (state_time_s, x_hat) and its QPs'
        fallback flags, in order (:class:`~dpc.plugin.collect.RunRecords`);
        default: from the ``plan`` and ``qp`` records the trace kept.
    """
    plans = plans if plans is not None else trace_plans(sim.trace.of_kind("plan"))
    fallbacks = fallbacks if fallbacks is not None else trace_fallbacks(sim.trace.of_kind("qp"))
    t, x, u = series
    st = design.settings
    model = design.model
    layout = model.layout
    n_agents = len(design.agents)
    ref = float(np.max(np.abs(x[0]))) or 1.0
    band = 0.02 if settling_band_mm is None else settling_band_mm / ref   # of ref
    band_mm = band * ref
    truth = truth if truth is not None else series_truth(series, model)
    if applied is None:
        applied = [u[:, model.input_slice(i)] for i in range(n_agents)]
    claims = design if claims is None else claims
    tubes = tube_checks(plans, truth, claims, agents, n_agents, layout)
    estimates = estimate_checks(plans, truth, claims, agents, n_agents, layout)
    out: dict[str, Any] = {"settling_band_mm": band_mm, "agents": {}}
    for i in range(n_agents):
        s = model.state_slice(i).start
        axes = {}
        for name, k in zip(_labels(layout, layout.positions), layout.positions):
            y = x[:, s + k]
            axes[name] = {
                "initial_mm": float(y[0]),
                "starts_in_band": bool(abs(y[0]) <= band_mm),
                "settling_time_s": m.settling_time(t, y, band=band, reference=ref),
                "overshoot_mm": m.overshoot_beyond(y, 0.0, band_mm),
                "max_excursion_mm": float(np.max(np.abs(y))),
                "iae_mm_s": m.iae(t, y),
            }
        entry: dict[str, Any] = {"axes": axes}
        agent = agents[i] if i < len(agents) else None
        if isinstance(agent, DPCAgent):   # an agent of the team: its own controller's counts
            entry.update(_step_counts(agent.stats, sim, agent.source, fallbacks))
            entry["missing_references"] = agent.neighbours.missing
            entry["references"] = agent.neighbours.counts()
            source = agent.state_source
            # what each step planned from, whatever the source (item 5 of
            # StateSource): a source without an age bound has no stale steps
            # to count, and says so (None), rather than 0 by construction
            entry["measurement_age"] = m.timing_stats(agent.stats.ages_s)
            entry["stale_steps"] = None if source.max_age_s is None else source.stale_steps
        entry["tube"] = tubes[i]
        entry["estimate_error"] = estimates[i]
        entry["violations"] = _violations(x[:, model.state_slice(i)], applied[i], layout,
                                          st.x_max, st.u_max)
        entry["steady"] = steady_error(t, x[:, [s + k for k in layout.positions]])
        out["agents"][f"agent{i + 1}"] = entry
    # every controller's steps together (the centralised baseline is one controller)
    per = [_step_counts(a.stats, sim, a.source, fallbacks) for a in agents]
    out["qp"] = {"solves": sum(len(a.stats.solve_times_s) for a in agents),
                 "jobs": sum(p["jobs"] for p in per),
                 "steps": sum(p["steps"] for p in per),
                 "no_state": sum(p["no_state"] for p in per),
                 "infeasible": sum(p["qp_infeasible"] for p in per),
                 "fallbacks": sum(p["fallbacks"] for p in per),
                 "fallback_streak_max": max((p["fallback_streak_max"] for p in per), default=0),
                 "time": m.timing_stats([s for a in agents for s in a.stats.solve_times_s])}
    viol = [a["violations"] for a in out["agents"].values()]
    out["max_violation"] = {
        "position_mm": max(v["position"]["excess_mm"] for v in viol),
        "velocity_mm_s": max(v["velocity"]["excess_mm_s"] for v in viol),
        "force_mN": max(v["force"]["excess_mN"] for v in viol)}
    out["settling_time_s"] = m.settled_all(a["axes"][k]["settling_time_s"]
                                           for a in out["agents"].values() for k in a["axes"])
    nets = [s[4:] for s in sim.trace.sources("sent")]
    out["packets"] = {name: m.network_packet_stats(sim.trace, sim.components[f"net/{name}"])
                      for name in nets}
    return out


#: Where the transient is taken to end, for :func:`steady_error`.
STEADY_FROM_S = 20.0


def steady_error(t_s: np.ndarray, positions: np.ndarray,
                 from_s: float = STEADY_FROM_S) -> dict[str, float]:
    """The regulation error after the transient: the distance of the agent's
    position from its equilibrium at every sample from ``from_s`` on, as its
    RMS and maximum (mm); NaN for a run shorter than that."""
    keep = np.asarray(t_s) >= from_s - 1e-9
    if not keep.any():
        return {"from_s": from_s, "rms_mm": float("nan"), "max_mm": float("nan")}
    d = np.linalg.norm(np.asarray(positions)[keep], axis=1)
    return {"from_s": from_s, "rms_mm": float(np.sqrt(np.mean(d * d))),
            "max_mm": float(np.max(d))}


def _labels(layout: AgentLayout, idx: Sequence[int]) -> list[str]:
    """Short names of states ("x [mm]" -> "x")."""
    return [layout.state_labels[k].split(" [")[0] for k in idx]


def _step_counts(stats: AgentStats, sim: Simulation, source: str,
                 fallbacks: Mapping[str, Sequence[bool]]) -> dict[str, Any]:
    """A controller's jobs and steps.

    ``jobs``: its task's jobs that ran (``start`` records); ``steps``: those
    that computed an input; ``no_state``: the others, jobs - steps, skipped
    for lack of a state: before any measurement arrived (the control task
    does not even call the controller then, so the agent's own
    ``stats.no_state`` misses them) or while the state source could not
    tell. Then the steps with an infeasible QP, with the fallback plan, the
    longest run of consecutive fallback steps, and the QP times.
    """
    jobs = sim.trace.count("start", source)
    return {"jobs": jobs, "steps": stats.steps, "no_state": jobs - stats.steps,
            "qp_infeasible": stats.qp_failures, "fallbacks": stats.fallbacks,
            "fallback_streak_max": _longest_run(fallbacks.get(source, [])),
            "qp_time": m.timing_stats(stats.solve_times_s)}


def _longest_run(flags: Sequence[bool]) -> int:
    best = run = 0
    for f in flags:
        run = run + 1 if f else 0
        best = max(best, run)
    return best


def _violations(x: np.ndarray, u: np.ndarray, layout: AgentLayout,
                x_max: Sequence[float], u_max: Sequence[float]) -> dict[str, dict[str, Any]]:
    """One agent's true state (T, n) and applied inputs (K, m) against the
    design's bounds: per kind, the limit, the samples looked at, how many
    were beyond the limit (``count``), the largest |value| (``worst``) and
    the largest excess over the limit (``excess``, 0 if none)."""
    out = {}
    for kind, unit, values, bound in (
            ("position", "mm", x[:, list(layout.positions)],
             np.asarray(x_max, float)[list(layout.positions)]),
            ("velocity", "mm_s", x[:, list(layout.velocities)],
             np.asarray(x_max, float)[list(layout.velocities)]),
            ("force", "mN", u, np.asarray(u_max, float))):
        e = m.bound_exceedance(values, bound)
        out[kind] = {f"limit_{unit}": float(np.max(bound)), "samples": e["samples"],
                     "count": e["count"], f"worst_{unit}": e["worst"],
                     f"excess_{unit}": m.max_violation(values, bound) if len(values) else 0.0}
    return out


def series_truth(series: Series, model: Any) -> TruthAt:
    """The true state per agent at the series' own instants (to the ns)."""
    t, x, _ = series
    at = {round(float(ti) * 1e9): k for k, ti in enumerate(t)}

    def truth(time_s: float) -> list[np.ndarray] | None:
        k = at.get(round(time_s * 1e9))
        if k is None:
            return None
        return [x[k, model.state_slice(i)] for i in range(model.n_agents)]

    return truth


def tube_checks(plans: Mapping[str, Iterable[Plan]], truth: TruthAt, claims: ClaimsTube,
                agents: Sequence[Any], n_agents: int, layout: AgentLayout
                ) -> list[dict[str, Any]]:
    """The true state against the tube its controller's design claims, at
    every plan of every agent.

    For each plan of agent i's controller (``plans[source]``: nominal state x̂ =
    ``x_hat`` for the state at t = ``state_time_s``), e = x_true(t) - x̂ is
    tested against ``claims.claimed_tube(i)`` = {e : A e <= b}, the set
    the design claims for the *true* state (Z for chapter 4's DPC, Z ⊕ D for
    chapter 5's robust DPC: :meth:`dpc.mpc.design.Design.claimed_tube`).

    Per agent: ``claimed`` (the design claims a tube), ``checked`` (plans
    tested), ``unchecked`` (plans that could not be: no true state at t, or
    a record without ``x_hat``/``state_time_s``; 0 unless something is
    wrong, and never skipped silently), ``exits`` (plans with e outside the
    tube by more than :data:`EXIT_TOLERANCE` on some facet), ``worst_mm``
    (the largest distance beyond a facet's hyperplane, max_r (a_r e - b_r) /
    |a_r|, 0 if never outside; a lower bound of the distance to the tube),
    ``used`` (the largest gauge max_r a_r e / b_r: 1 on the tube's boundary,
    above 1 outside) and ``used_by_axis`` (per state axis k, the largest
    |e_k| over the tube's half-extent on e_k's side, h(±e_k)).
    """
    return [_claim_check(claims.claimed_tube(i), _errors(plans, truth, agents, i, 1, None),
                         _labels(layout, range(layout.n_states)))
            for i in range(n_agents)]


def estimate_checks(plans: Mapping[str, Iterable[Plan]], truth: TruthAt, claims: ClaimsTube,
                    agents: Sequence[Any], n_agents: int, layout: AgentLayout
                    ) -> list[dict[str, Any]]:
    """The error of the position estimate each plan started from, against
    the bound its design claims for it, at every plan of every agent.

    For each plan (``plans[source]``: the state ``x`` the controller planned
    from, at t = ``state_time_s``), e = P^T (x_true(t) - x) is tested
    against ``claims.claimed_estimate_error(i)``: D = P(W ⊕ -A_ep V) for
    chapter 5's robust DPC (5.6), the observer's error set for the
    output-feedback tube design, none for chapter 4's DPC (it takes its
    measurement as the state). The fields are those of :func:`tube_checks`,
    on the position axes (``worst_mm`` in mm).
    """
    pos = list(layout.positions)
    return [_claim_check(claims.claimed_estimate_error(i),
                         _errors(plans, truth, agents, i, 2, pos), _labels(layout, pos))
            for i in range(n_agents)]


def _errors(plans: Mapping[str, Iterable[Plan]], truth: TruthAt, agents: Sequence[Any], i: int,
            field: int, axes: list[int] | None) -> Iterator[np.ndarray | None]:
    """x_true(t) - (the plan's ``field``: 1 x̂, 2 x) on ``axes`` (None: all)
    at every plan of agent i's controller; None for a plan without that
    state or without a true state at its instant."""
    source = getattr(agents[i], "source", None) if i < len(agents) else None
    for plan in plans.get(source, []) if source else []:
        t_s, x = plan[0], plan[field]
        states = truth(t_s) if t_s is not None else None
        if states is None or x is None:
            yield None
            continue
        e = np.asarray(states[i], float) - np.asarray(x, float)
        yield e if axes is None else e[axes]


def _claim_check(claim: tuple[np.ndarray, np.ndarray] | None,
                 errors: Iterable[np.ndarray | None], names: list[str]) -> dict[str, Any]:
    """``errors`` (None: could not be checked) against the claimed set
    {e : A e <= b}: the fields of :func:`tube_checks`."""
    entry: dict[str, Any] = {"claimed": claim is not None, "checked": 0, "unchecked": 0,
                             "exits": 0, "worst_mm": 0.0, "used": 0.0,
                             "used_by_axis": {k: 0.0 for k in names}}
    if claim is None:
        return entry
    n = len(names)
    A, b = np.asarray(claim[0], float), np.asarray(claim[1], float)
    norms = np.linalg.norm(A, axis=1)
    extent = np.asarray(sets.HPolytope(A, b).support(sets.box_directions(n)), float)
    for e in errors:
        if e is None:
            entry["unchecked"] += 1
            continue
        entry["checked"] += 1
        gap = float(np.max((A @ e - b) / norms))
        if gap > EXIT_TOLERANCE:
            entry["exits"] += 1
            entry["worst_mm"] = max(entry["worst_mm"], gap)
        entry["used"] = max(entry["used"], float(np.max(A @ e / b)))
        side = np.where(e >= 0, extent[:n], extent[n:])
        for k, name in enumerate(names):
            entry["used_by_axis"][name] = max(entry["used_by_axis"][name],
                                              float(abs(e[k]) / side[k]))
    return entry


def waypoint_metrics(series: Series, goals: Waypoints, n_agents: int) -> list[dict[str, Any]]:
    """For each waypoint: the largest distance of any agent from its goal at the
    end of the waypoint's interval (just before the next one starts)."""
    t, x, _ = series
    out = []
    ends = list(goals.times_s[1:]) + [float(t[-1]) + 1e-9]
    for k, (t0, t_end) in enumerate(zip(goals.times_s, ends)):
        idx = int(np.searchsorted(t, t_end, side="left")) - 1
        dist = max(float(np.hypot(x[idx, 4 * i] - goals.positions[k][i][0],
                                  x[idx, 4 * i + 2] - goals.positions[k][i][1]))
                   for i in range(n_agents))
        out.append({"time_s": t0, "checked_at_s": float(t[idx]), "max_distance_mm": dist})
    return out
