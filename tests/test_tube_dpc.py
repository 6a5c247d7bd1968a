"""Output-feedback tube DPC (controller ``tube_dpc``): the design at the real
noise boxes, its tube checked independently of how it is computed, and the
closed loop from the thesis's start with Gaussian and box-corner noise."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from scipy.linalg import block_diag

import netsim as ns
from dpc.casestudy.designs import trapezoid_error_mm, tube_settings
from dpc.casestudy.model import carts_model
from dpc.casestudy.params import THESIS_X0_DEVIATION, CaseStudy
from dpc.mpc import tube_design as td
from dpc.mpc.agent import TubeDPCAgent
from dpc.mpc.state import ObserverState
from netsim.experiments.runner import run_experiment

CASE = CaseStudy()
TAU = CASE.tau_s


@pytest.fixture(scope="module")
def design() -> td.TubeDesign:
    return td.design(carts_model(CASE), tube_settings(CASE, TAU, 0.1))



def test_the_comparison_table_measures_coverage_against_the_real_noise(design):
    """"covers the real noise" compares a design's boxes with the thesis's
    measured V (3.3) and W (3.6), not with the file's noise, which a variant
    may shrink (it then compared the design's box with itself: "yes, 100 %"
    for a +-60 mm box). Shares: +-60 mm holds (120 / 185) (120 / 155) = 50.2 %
    of V = [-95, 90] x [-75, 80] mm; +-0.5 mm holds 1 / (185 * 155) = 0.0035 %;
    a w bound of 1 mm holds (2 / 4)^2 = 25 % of W = [-2, 2]^2."""
    from types import SimpleNamespace

    from dpc.plugin.comparison import _design_cell

    assert _design_cell(design)[1] == "yes, 100 %"

    def robust(v: float, w: float) -> SimpleNamespace:
        return SimpleNamespace(settings=SimpleNamespace(robust=True, v_bound=(v, v),
                                                        w_bound=(w, w)))

    assert _design_cell(robust(60.0, 2.0)) == ("[-60, -60]..[60, 60] mm",
                                               "no: v 50 % of its box")
    assert _design_cell(robust(0.5, 1.0))[1] == "no: v 0.0035 % of its box, w 25 % of its box"
    assert _design_cell(robust(95.0, 2.0))[1] == "yes, 100 %"
    assert _design_cell(SimpleNamespace(settings=SimpleNamespace(robust=False))) == (
        "none (nominal)", "no")

def test_the_design_covers_the_real_noise_boxes_and_is_feasible(design):
    st = design.tube
    nz = CASE.noise
    # the guarantee's boxes are the noise model's own truncation boxes: it covers 100 %
    assert (st.v_low, st.v_high, st.w_low, st.w_high) == (
        tuple(nz.v_low), tuple(nz.v_high), tuple(nz.w_low), tuple(nz.w_high))
    assert design.problems == []
    assert design.error.rho < 1
    for a, t in zip(design.agents, design.tubes):
        # nonempty tightened sets with room for the nominal problem
        assert np.all(a.X_hat.upper - a.X_hat.lower > 0)
        assert np.all(a.U_hat.upper - a.U_hat.lower > 0)
        # the estimation error is at least the measurement noise (a constant v
        # at a corner is a legal sequence, and the observer converges to it)
        assert np.all(t.e_high >= -np.asarray(nz.v_low) - 1e-9)
        assert np.all(t.e_low <= -np.asarray(nz.v_high) + 1e-9)


def _error_matrices(design: td.TubeDesign):
    """Phi, G and the box, rebuilt from the equations (not from ErrorSystem)."""
    model = design.model
    A, B, K = model.A, model.B, design.kaux.K
    L = design.L
    P = block_diag(*[model.layout.position_select()] * model.n_agents)
    n, p = A.shape[0], P.shape[1]
    A_off = A - block_diag(*[A[model.state_slice(i), model.state_slice(i)]
                             for i in range(model.n_agents)])
    Phi = np.block([[A + B @ K, -B @ K @ P], [np.zeros((p, n)), (1 - L) * np.eye(p)]])
    st = design.tube
    nd = design.age_steps
    # d = (w, v, delta, r, o): s gets P w + A_off delta, e gets (1-L) w - L v + L r + o
    G = np.block([[P, np.zeros((n, p)), A_off, np.zeros((n, p)), np.zeros((n, p))],
                  [(1 - L) * np.eye(p), -L * np.eye(p), np.zeros((p, n)), L * np.eye(p),
                   np.eye(p)]])
    M = model.n_agents
    lo = np.concatenate([np.tile(st.w_low, M), np.tile(st.v_low, M), -np.tile(st.E_half, M),
                         nd * np.tile(st.w_low, M), -np.tile(st.odometry_mm, M)])
    hi = np.concatenate([np.tile(st.w_high, M), np.tile(st.v_high, M), np.tile(st.E_half, M),
                         nd * np.tile(st.w_high, M), np.tile(st.odometry_mm, M)])
    return Phi, G, lo, hi, P


def test_the_tube_holds_for_vertex_sequences_simulated_independently(design):
    """Containment, checked by simulation: random vertex disturbances, from
    the start set's vertices, for 400 steps; every state inside S, every
    feedback K (s - P e) inside Z^u and every estimation error e inside the
    box the design claims for it."""
    Phi, G, lo, hi, P = _error_matrices(design)
    model = design.model
    n = model.A.shape[0]
    K = design.kaux.K
    rng = np.random.default_rng(7)
    runs, steps = 300, 400
    st = design.tube
    e_lo = -np.tile(st.v_high, 2) + design.age_steps * np.tile(st.w_low, 2) \
        - np.tile(st.first_odometry_mm, 2)
    e_hi = -np.tile(st.v_low, 2) + design.age_steps * np.tile(st.w_high, 2) \
        + np.tile(st.first_odometry_mm, 2)
    S_lo = np.concatenate([t.S_low for t in design.tubes])
    S_hi = np.concatenate([t.S_high for t in design.tubes])
    u_lo = np.concatenate([t.u_low for t in design.tubes])
    u_hi = np.concatenate([t.u_high for t in design.tubes])
    # the estimation error's box, as the metrics read it (claimed_estimate_error)
    claims = [design.claimed_estimate_error(i) for i in range(len(design.tubes))]
    for (A, b), t in zip(claims, design.tubes):
        assert np.array_equal(A, [[1, 0], [0, 1], [-1, 0], [0, -1]])
        assert np.array_equal(b, np.concatenate([t.e_high, -t.e_low]))
    E_hi = np.concatenate([b[:2] for _, b in claims])
    E_lo = np.concatenate([-b[2:] for _, b in claims])
    xi = np.zeros((runs, Phi.shape[0]))
    xi[:, n:] = np.where(rng.random((runs, e_lo.size)) < 0.5, e_lo, e_hi)
    checked, worst, worst_e = 0, 0.0, 0.0
    for _ in range(steps):
        s, e = xi[:, :n], xi[:, n:]
        u = (s - e @ P.T) @ K.T
        assert np.all(s <= S_hi + 1e-6) and np.all(s >= S_lo - 1e-6)
        assert np.all(u <= u_hi + 1e-6) and np.all(u >= u_lo - 1e-6)
        assert np.all(e <= E_hi + 1e-6) and np.all(e >= E_lo - 1e-6)
        worst_e = max(worst_e, float(np.max(np.maximum(e / E_hi, e / E_lo))))
        worst = max(worst, float(np.max(np.abs(s[:, 1]) / S_hi[1])))
        checked += runs
        d = np.where(rng.random((runs, lo.size)) < 0.5, lo, hi)
        xi = xi @ Phi.T + d @ G.T
    assert checked == runs * steps == 120_000
    assert 0.3 < worst <= 1.0      # random vertices use a good part of the tube, never more
    assert 0.3 < worst_e <= 1.0 + 1e-6     # and of the estimation error's box


def test_the_tube_is_tight_in_its_own_directions(design):
    """The worst case is reached by simulation: from the worst start vertex
    e(0), then the maximising vertex of every term, applied oldest first, for
    t steps. The largest value over t (0 to 60, and 1500 from a zero start for
    the limit) is the tube's bound: it is not a loose bound, and not too small.
    Checked for agent 1's velocity and its Fx feedback, whose worst case comes
    at the first step (the first estimate's error) and in the limit."""
    Phi, G, lo, hi, P = _error_matrices(design)
    n = design.model.A.shape[0]
    K = design.kaux.K
    st = design.tube
    e_lo = -np.tile(st.v_high, 2) + design.age_steps * np.tile(st.w_low, 2) \
        - np.tile(st.first_odometry_mm, 2)
    e_hi = -np.tile(st.v_low, 2) + design.age_steps * np.tile(st.w_high, 2) \
        + np.tile(st.first_odometry_mm, 2)
    dirs = [np.eye(Phi.shape[0])[1], np.concatenate([K[0], -(K @ P)[0]])]
    targets = [design.tubes[0].S_high[1], design.tubes[0].u_high[0]]

    def worst(c, t, start):
        xi = np.zeros(Phi.shape[0])
        if start:
            g0 = (np.linalg.matrix_power(Phi.T, t) @ c)[n:]
            xi[n:] = np.where(g0 > 0, e_hi, e_lo)
        for k in reversed(range(t)):
            g = G.T @ np.linalg.matrix_power(Phi.T, k) @ c
            xi = Phi @ xi + G @ np.where(g > 0, hi, lo)
        return float(c @ xi)

    for c, target in zip(dirs, targets):
        reached = max([worst(c, t, True) for t in range(0, 61, 5)] + [worst(c, 1500, False)])
        assert reached <= target + 1e-6
        assert reached >= 0.999 * target, (reached, target)


def test_the_trapezoid_bound_is_derived_from_the_bounds():
    update, first = trapezoid_error_mm(CASE, 0.2, 0.1, 0.5)
    m, k, hd = 0.2, 0.1, 0.1
    jump = 0.1 ** 2 / 8 * 2 * 160 / m                                  # 2 mm per kink
    smooth = 0.1 ** 3 / 12 * (k * 2 * 80 + hd * 2 * (160 + k * 2000 + hd * 160) / m) / m
    assert update == pytest.approx(jump + 2 * smooth)
    assert first == pytest.approx(4 * jump + 5 * smooth)


def test_the_observer_drops_measurements_older_than_its_age_bound():
    layout = carts_model(CASE).layout
    obs = ObserverState(layout, [0.0, 0.0], 0.1, gain=0.5, max_age_s=0.3)

    def inputs(pos, vel):
        return ns.Inputs({"meas": tuple(pos), "vel": tuple(vel)}, "meas")

    v = [ns.Measurement(np.array([10.0, 0.0]), 0.1 * k, "t", k) for k in range(9)]
    first = ns.Measurement(np.array([100.0, 50.0]), 0.2, "s", 0)
    x = obs.state(0.4, inputs([first], v[:5]))
    # the first estimate: 100 + 10 mm/s over 0.2 s = 102 mm
    assert x[[0, 2]] == pytest.approx([102.0, 50.0])
    # 0.4 s later, the same (now 0.6 s old) measurement is not used: the
    # estimate moves with the velocity alone and the step is counted stale
    x = obs.state(0.8, inputs([], v[5:]))
    assert x[[0, 2]] == pytest.approx([106.0, 50.0]) and obs.stale_steps == 1
    # a fresh one is: phat = pred + L (y - pred) = 106 + 0.5 (110 - 106)
    fresh = ns.Measurement(np.array([110.0, 50.0]), 0.8, "s", 1)
    x = obs.state(0.8, inputs([fresh], []))
    assert x[0] == pytest.approx(108.0)


def test_a_known_start_is_a_measurement_at_0_for_the_stale_count():
    """With x(0) known, the estimate starts there, as from a measurement
    sampled at 0.0 without noise: the steps before the first measurement
    arrives are within the age bound while they are at most max_age_s after
    0 (the replica's stale steps were these, 500 in 200 runs of each row of
    replica_tube.yaml), and stale after it."""
    layout = carts_model(CASE).layout
    obs = ObserverState(layout, [0.0, 0.0], 0.1, gain=0.5, max_age_s=0.5,
                        start=np.zeros(layout.n_states))

    def inputs(vel):
        return ns.Inputs({"meas": (), "vel": tuple(vel)}, "meas")

    v = [ns.Measurement(np.array([0.0, 0.0]), 0.1 * k, "t", k) for k in range(8)]
    for at_s, seen in ((0.03, 1), (0.23, 3), (0.43, 5)):     # 0.03 .. 0.43 s after x(0)
        assert obs.state(at_s, inputs(v[:seen])) is not None
    assert obs.stale_steps == 0
    assert obs.state(0.63, inputs(v[:7])) is not None    # 0.63 s after x(0): too old
    assert obs.stale_steps == 1


def test_initial_references_take_the_shortest_horizon(design):
    x0 = np.asarray(THESIS_X0_DEVIATION, float)
    init = TubeDPCAgent.references(design, x0)
    N = init.horizon
    assert 20 <= N <= 60
    c = td.centralized_agent(design)
    from dpc.mpc.qp import AgentQP

    def ok(h):
        return AgentQP(c, h).solve(x0, np.zeros((h, 8)), np.zeros((h, 4)), np.zeros((h, 8))).ok
    assert ok(N) and not ok(N - 1)
    assert np.allclose(init.x_ref[1][0], x0[4:])


@pytest.mark.parametrize("seed,corners,hold,plant", [
    (0, False, 1, "continuous"), (1, False, 1, "continuous"), (2, True, 1, "continuous"),
    (3, True, 100_000, "continuous"), (4, False, 1, "nonlinear")])
def test_closed_loop_from_240_mm_stays_in_its_tube(seed, corners, hold, plant, tmp_path):
    """6.4's conditions (the UWB delay, v and w) from the thesis's start on
    the linearised carts, where the guarantee is proven: Gaussian draws,
    random box corners, and a constant corner (the worst case for an
    integrating error); and once on the nonlinear carts, the file's default
    (measured there, not proven)."""
    m = run_experiment("experiments/thesis/6_4_tube_dpc.yaml", tmp_path / "run", seed=seed,
                       overrides={("outputs", "figures"): False, ("outputs", "mcap"): False,
                                  ("setup", "case", "noise", "corners"): corners,
                                  # (a hold is the corners' only: refused with Gaussian draws)
                                  **({("setup", "case", "noise", "corner_hold"): hold}
                                     if corners else {}),
                                  ("setup", "plant"): plant},
                       progress=False)
    assert m["qp"]["infeasible"] == 0 and m["qp"]["fallbacks"] == 0
    # 300 jobs per agent at 0.03 + 0.2 k < 60 s; the first ones, before the
    # first measurement arrives (about 0.2 s after its sample), have no state
    # (start-up); once the observer has an estimate it always has one (the
    # velocities arrive without delay), so no later step is skipped
    for name, a in m["agents"].items():
        assert a["jobs"] == 300 and a["steps"] + a["no_state"] == 300
        assert 1 <= a["no_state"] <= 3
        assert a["tube"]["checked"] == a["steps"] and a["tube"]["unchecked"] == 0
        assert a["tube"]["exits"] == 0, name
        # the observer's estimate at every step, within the error set the design claims
        est = a["estimate_error"]
        assert est["claimed"] and est["checked"] == a["steps"] and est["unchecked"] == 0
        assert est["exits"] == 0 and 0 < est["used"] <= 1, (name, est)
        assert a["stale_steps"] == 0        # every step had a measurement under 0.5 s old
        for k in ("position", "velocity", "force"):
            assert a["violations"][k]["count"] == 0


def _waypoints(positions, rate=None, times=None):
    from dpc.casestudy.carts import CART_LAYOUT
    from dpc.mpc.paths import Waypoints
    times = times or [0.0, 10.0][:len(positions)]
    return Waypoints.of(times, positions, rate, layout=CART_LAYOUT)


def test_the_goal_path_is_a_trajectory_of_the_model_that_holds_a_stretched_spring(design):
    """g(k+1) = A g(k) + B ug(k) to rounding, and at rest at a goal that
    stretches the spring, ug is the spring's force: k_el times the stretch,
    along the spring (45 degrees), derived from (3.7) here, not from the model."""
    model = design.model
    a = 60.0      # each cart moves a along the spring's axis, outwards: stretch 2 a sqrt 2
    wp = _waypoints([[[0, 0], [0, 0]], [[-a, -a], [a, a]]], rate=20.0)
    path = td.goal_path(design, wp)
    g, ug = path.team(0, 2000)
    assert np.max(np.abs(g[1:] - g[:-1] @ model.A.T - ug[:-1] @ model.B.T)) < 1e-9
    stretch = 2 * a * np.sqrt(2)
    f = CASE.spring.k_el * stretch / np.sqrt(2)      # per axis, mN
    # cart 1 is pulled towards cart 2 (+x, +y): holding it needs -f; cart 2 the opposite
    assert ug[-1] == pytest.approx([-f, -f, f, f], abs=1e-6)
    assert g[-1] == pytest.approx([-a, 0, -a, 0, a, 0, a, 0], abs=1e-6)
    # the path starts at the first waypoint and moves no faster than the ramp allows
    assert g[0] == pytest.approx(np.zeros(8))
    for i in range(2):
        w = path.window(37, i, 5)
        assert w[0].shape == (6, 4) and w[1].shape == (6, 2)
        assert w[0] == pytest.approx(g[37:43, 4 * i:4 * i + 4])


def test_goal_paths_the_tightened_sets_cannot_hold_are_refused(design):
    import dataclasses

    from netsim import ConfigurationError
    vmax = float(design.agents[0].X_hat.upper[1])        # Xhat's velocity bound, about 32 mm/s
    # a goal moving at 1.5 vmax along each axis (the ramp's speed is the vector's)
    # for 550 mm: the path, which follows it through K_aux, gets above vmax
    with pytest.raises(ConfigurationError, match=r"leaves agent \d's Xhat .* vx"):
        td.goal_path(design, _waypoints([[[0, 0], [0, 0]], [[-550, -550], [550, 550]]],
                                        1.5 * vmax * np.sqrt(2)))
    # a goal outside Xhat's positions (about +-605 mm)
    with pytest.raises(ConfigurationError, match=r"Xhat .* x \[mm\]"):
        td.goal_path(design, _waypoints([[[0, 0], [0, 0]], [[-700, -700], [700, 700]]], 5.0))
    # with K_aux's decay 0.95, Xhat reaches 739 mm but Uhat only about 124-130 mN:
    # a spring stretched by 2 x 700 sqrt 2 mm needs 140 mN per axis once the goals
    # have got there (198 s at 5 mm/s)
    faster = td.design(carts_model(CASE), dataclasses.replace(
        tube_settings(CASE, TAU, 0.1, L=0.05), kaux_decay=0.95))
    with pytest.raises(ConfigurationError, match="Uhat"):
        td.goal_path(faster, _waypoints([[[0, 0], [0, 0]], [[-700, -700], [700, 700]]], 5.0))


def test_path_tracking_with_a_stretched_spring_keeps_every_problem_feasible(tmp_path):
    """6.5 on the linearised carts, where the guarantee is proven: every
    waypoint reached, no infeasible QP, no step outside the tube."""
    m = run_experiment("experiments/thesis/6_5_robust_path_tracking.yaml", tmp_path / "run",
                       seed=11, overrides={("outputs", "figures"): False,
                                           ("outputs", "mcap"): False,
                                           ("setup", "plant"): "continuous"},
                       progress=False)
    assert m["qp"]["infeasible"] == 0 and m["qp"]["fallbacks"] == 0
    assert len(m["waypoints"]) == 5
    assert max(w["max_distance_mm"] for w in m["waypoints"]) < 25.0
    for a in m["agents"].values():
        assert a["tube"]["checked"] == a["steps"] >= 625 - 3
        assert a["tube"]["exits"] == 0
        assert all(a["violations"][k]["count"] == 0 for k in ("position", "velocity", "force"))


def test_steady_error_is_the_distance_after_the_transient():
    from dpc.plugin.metrics import steady_error

    t = np.arange(0.0, 30.0, 0.2)
    pos = np.zeros((t.size, 2))
    pos[t >= 20.0 - 1e-9] = [3.0, 4.0]          # 5 mm away from t = 20 s on
    pos[t < 20.0 - 1e-9] = [300.0, 0.0]         # the transient is not counted
    out = steady_error(t, pos)
    assert out["rms_mm"] == pytest.approx(5.0) and out["max_mm"] == pytest.approx(5.0)
    assert np.isnan(steady_error(t[:10], pos[:10])["rms_mm"])


def test_the_overlay_figure_plots_both_runs(tmp_path):
    from dpc.plugin.overlay import overlay, robot_states

    logs = []
    for name, path in (("a", "experiments/thesis/6_3_dpc_delay_noise.yaml"),
                       ("b", "experiments/thesis/6_4_tube_dpc.yaml")):
        run_experiment(path, tmp_path / name, overrides={("duration_s",): 5.0,
                                                          ("outputs", "figures"): False},
                       progress=False)
        logs.append(tmp_path / name / "run.mcap")
    states = robot_states(logs[1])
    assert sorted(states) == [1, 2] and len(states[1][0]) == 25      # 5 s every 0.2 s
    assert states[2][1][0].tolist() == [240.0, 0.0, -240.0, 0.0]     # robot 2's start
    n = overlay(logs, ["6.3", "6.4 tube"], tmp_path / "fig.png")
    assert n == 2 * 2 * 2 * 25 and (tmp_path / "fig.png").stat().st_size > 10_000


def test_an_age_bound_no_measurement_can_meet_is_refused(tmp_path):
    """Every delay at or above the observer's age bound would skip every
    control step (each job without a state): refused at validation, at the
    file's sensor_network, naming the bound and the network's least delay;
    and by the observer itself where no file is checked (the Python API)."""
    from netsim import ConfigurationError
    from netsim.experiments import ExperimentError
    from netsim.networks.delay import ConstantDelay, EmpiricalDelay, GaussianDelay

    from dpc.casestudy.carts import CART_LAYOUT
    from dpc.mpc.state import ObserverState

    assert ConstantDelay(0.6).least_s == 0.6
    assert GaussianDelay(0.2, 0.04, min_s=0.05).least_s == 0.05
    assert EmpiricalDelay((0.3, 0.7, 0.5)).least_s == 0.3
    quiet = {("outputs", "figures"): False, ("outputs", "mcap"): False}
    with pytest.raises(ConfigurationError,
                       match=r"setup.tube.age_s: 0.5 s is not above the least delay of "
                             r"network 'uwb' \(0.6 s\)"):
        ObserverState(CART_LAYOUT, np.zeros(2), 0.1, 0.5, 0.5).check_delay(0.6, "uwb")
    with pytest.raises(ExperimentError,
                       match=r"setup.sensor_network: tube.age_s: 0.5 s is not above the least "
                             r"delay of network 'uwb' \(0.6 s\)"):
        run_experiment("experiments/thesis/6_4_tube_dpc.yaml", tmp_path / "a", seed=0,
                       overrides={**quiet, ("networks", "uwb"): {"model": "constant",
                                                                 "delay_s": 0.6}},
                       progress=False)
    # a longer age bound makes the same network usable
    m = run_experiment("experiments/thesis/6_4_tube_dpc.yaml", tmp_path / "b", seed=0,
                       overrides={**quiet, ("networks", "uwb"): {"model": "constant",
                                                                 "delay_s": 0.6},
                                  ("setup", "tube", "age_s"): 0.8, ("duration_s",): 4.0},
                       progress=False)
    assert m["qp"]["steps"] > 0


def test_a_waypoint_past_the_goal_paths_horizon_is_refused_at_once(tmp_path):
    """The goal path was extended step by step to the last waypoint before
    its horizon (20000 s) was checked: a waypoint at 1e9 s (seconds for
    milliseconds, say) never finished setting up, and one at 1e5 s failed
    after 84 s saying the path had "not come to rest"."""
    import re
    import time

    from netsim import ConfigurationError

    base = Path(__file__).resolve().parents[1] / "experiments/thesis/6_5_robust_path_tracking.yaml"
    for last_s in (1.0e9, 1.0e5):
        t0 = time.perf_counter()
        with pytest.raises(ConfigurationError, match=re.escape(
                f"setup.goals.times_s: the last waypoint, at {last_s:g} s, is past the 20000 s")):
            run_experiment(base, tmp_path / f"{last_s:g}", overrides={
                ("duration_s",): 5.0, ("outputs", "figures"): False,
                ("setup", "goals", "times_s"): [0, 25, 50, 75, last_s]}, progress=False)
        assert time.perf_counter() - t0 < 60
