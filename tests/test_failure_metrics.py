"""Metrics that can see failure (dpc/plugin/metrics.py): overshoot of an axis
that starts at its goal, the true state against the tube each controller's
own design claims at every plan (none skipped), state and input bound
violations, jobs without a state. Every expected value is derived here
(analytically or from the trace), not copied from a run."""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from netsim import Simulation, make_network
from netsim.cli import main
from netsim.experiments import validate
from netsim.experiments.runner import run_experiment

ROOT = Path(__file__).resolve().parents[1]
THESIS = ROOT / "experiments" / "thesis"
QUIET = {("outputs", "mcap"): False, ("outputs", "figures"): False}
TAU_S = 0.2


def build(name, overrides=None, seed=0):
    """The built run of an experiment file, run to its duration: (sim, run)."""
    path = THESIS / name if (THESIS / name).exists() else ROOT / "experiments" / name
    exp, plugin, params = validate(path, {("seed",): seed, **(overrides or {})})
    sim = Simulation(seed=exp.seed)
    networks = {n: make_network(sim, n, **spec) for n, spec in exp.networks.items()}
    run = plugin.build(sim, params, networks)
    sim.run(exp.duration_s)
    return sim, run


def plans(sim, source):
    return [r for r in sim.trace.of_kind("plan") if r.source == source]


def on_grid(t_s, period_s):
    return abs(t_s / period_s - round(t_s / period_s)) < 1e-9


# -- overshoot ---------------------------------------------------------------------------
def test_an_axis_that_starts_at_its_goal_reports_its_swing():
    """Agent 1 starts at its goal and is pushed out to 40 mm and -10 mm; agent 2
    starts 240 mm away and passes its goal by 12 mm. With a 25 mm band: agent 1's
    x overshoots by 40 - 25 = 15 mm, its y stays in the band (0), agent 2's x by
    12 mm, its y (monotone) by 0. The old definition gave agent 1 0 by definition."""
    from dpc.casestudy.designs import THESIS_SETTINGS
    from dpc.casestudy.model import carts_model
    from dpc.mpc.design import cached_design
    from dpc.plugin.metrics import run_metrics

    t = np.linspace(0.0, 20.0, 201)
    bump = np.sin(np.pi * np.clip(t / 10.0, 0, 1))          # 0 -> 1 -> 0 over 10 s
    x = np.zeros((t.size, 8))
    x[:, 0] = 40.0 * bump                                    # agent 1, x
    x[:, 2] = -10.0 * bump                                   # agent 1, y
    x[:, 4] = 240.0 * np.cos(np.pi / 2 * np.clip(t / 5, 0, 1)) - 12.0 * bump  # agent 2, x
    x[:, 6] = -240.0 * np.exp(-t)                            # agent 2, y
    series = (t, x, np.zeros((t.size, 4)))
    d = cached_design(carts_model(), THESIS_SETTINGS)
    out = run_metrics(Simulation(seed=0), series, [], d, 25.0)
    a1, a2 = out["agents"]["agent1"]["axes"], out["agents"]["agent2"]["axes"]
    assert a1["x"]["overshoot_mm"] == pytest.approx(15.0, abs=1e-9)
    assert a1["y"]["overshoot_mm"] == 0.0
    assert a2["x"]["overshoot_mm"] == pytest.approx(12.0, abs=1e-9)   # at t = 5 s
    assert a2["y"]["overshoot_mm"] == 0.0


def test_in_6_3_agent_1_leaves_the_goal_it_starts_at_and_that_is_its_overshoot():
    """6.3 (seed 0): agent 1 starts at its goal and the noise and the coupling
    push it out. Its overshoot on each axis, derived from the trace's state
    records, is how far it went beyond the 25 mm band; on x it left the band."""
    sim, run = build("6_3_dpc_delay_noise.yaml")
    m = run.metrics()
    band = 25.0
    xs = np.array([r.data["x"] for r in sim.trace.of_kind("state") if r.source == "robot1"])
    axes = m["agents"]["agent1"]["axes"]
    for name, col in (("x", 0), ("y", 2)):
        assert xs[0, col] == 0.0
        assert axes[name]["overshoot_mm"] == pytest.approx(max(0.0, np.abs(xs[:, col]).max()
                                                               - band), abs=1e-12)
        assert axes[name]["starts_in_band"]
    assert axes["x"]["overshoot_mm"] > 1.0 and m["settling_band_mm"] == band
    # the same run's velocities beyond 80 mm/s, on both carts
    for a in m["agents"].values():
        assert a["violations"]["velocity"]["count"] > 0
        assert a["violations"]["velocity"]["worst_mm_s"] > 80.0


# -- the claimed tubes -------------------------------------------------------------------
def test_each_design_claims_its_own_tube_on_the_true_state():
    """Chapter 4's DPC claims Z; chapter 5's robust DPC claims Z (+) D, its Z on
    the prediction plus the prediction error D = P(W (+) -V): the facets of Z
    moved out by D's support, which is |w| + |v| on a position facet and 0 on
    a velocity one. The centralised baseline claims none."""
    from dpc.casestudy.designs import ROBUST_SETTINGS, THESIS_SETTINGS
    from dpc.casestudy.model import carts_model
    from dpc.mpc.claims import ClaimsTube, NoTube
    from dpc.mpc.design import cached_design

    nominal = cached_design(carts_model(), THESIS_SETTINGS)
    robust = cached_design(carts_model(), ROBUST_SETTINGS)
    for d in (nominal, robust):
        assert isinstance(d, ClaimsTube)
    A, b = nominal.claimed_tube(1)
    assert np.array_equal(A, nominal.agents[1].Z.A) and np.array_equal(b, nominal.agents[1].Z.b)
    A, b = robust.claimed_tube(1)
    Z = robust.agents[1].Z
    assert np.array_equal(A, Z.A)
    # D's support along a row a: |a_x| (w_x + v_x) + |a_y| (w_y + v_y), no velocity part
    w, v = np.array(ROBUST_SETTINGS.w_bound), np.array(ROBUST_SETTINGS.v_bound)
    expected = np.abs(A[:, [0, 2]]) @ (w + v)
    assert b - Z.b == pytest.approx(expected, abs=1e-9)
    assert np.any(expected > 0)
    assert NoTube().claimed_tube(0) is None and isinstance(NoTube(), ClaimsTube)
    # the prediction error: D itself on the positions, |x - xbar| <= |w| + |v| per axis
    assert nominal.claimed_estimate_error(1) is None and NoTube().claimed_estimate_error(0) is None
    A, b = robust.claimed_estimate_error(1)
    assert np.array_equal(A, [[1, 0], [0, 1], [-1, 0], [0, -1]])
    assert b == pytest.approx(np.concatenate([w + v, w + v]), abs=1e-12)


def test_robust_dpc_at_the_real_noise_plans_from_predictions_outside_its_claimed_d():
    """6.4's robust DPC claims x - xbar in D = W (+) -V with its design's
    boxes, |w| <= 2, |v| <= 0.5 mm: |x - xbar| <= 2.5 mm per axis. The UWB
    noise it meets has standard deviations sqrt(845) = 29.1 mm (x) and
    sqrt(566) = 23.8 mm (y): even alone, v_x is within +-2.5 mm with
    probability 2 Phi(2.5 / 29.1) - 1 = 6.9 %, so at least 93 % of the
    predictions should be outside D, whatever w and the predictor add (they
    are independent of v and symmetric). The estimate metric sees it at
    every plan, while the tube check (Z (+) D, hundreds of mm) sees none."""
    from scipy.stats import norm
    sim, run = build("6_4_robust_dpc.yaml")
    m = run.metrics()
    inside_x = 2 * norm.cdf(2.5 / math.sqrt(845.0)) - 1
    assert inside_x == pytest.approx(0.0685, abs=5e-4)
    for i, agent in enumerate(run.agents):
        a = m["agents"][f"agent{i + 1}"]
        est = a["estimate_error"]
        assert est["claimed"] and est["checked"] == a["steps"] == len(plans(sim, agent.source))
        assert est["unchecked"] == 0 and a["steps"] >= 290
        # a binomial lower tail: 4 standard deviations below (1 - 6.9 %) of the steps
        n = est["checked"]
        floor = n * (1 - inside_x) - 4 * math.sqrt(n * inside_x * (1 - inside_x))
        assert est["exits"] >= floor, (est["exits"], floor)
        assert est["worst_mm"] > 2.5 and est["used"] > 2.0
        assert a["tube"]["exits"] == 0        # the loose claim that hides it


def test_dpc_with_noise_it_was_not_designed_for_leaves_its_tube_at_every_counted_step():
    """6.3 with a constant 0.25 s delay: the whole state sampled at k tau arrives
    at k tau + 0.25 s and releases the agent, so a 60 s run has the k with
    k tau + 0.25 < 60, k = 0..298: 299 jobs, 299 steps, 299 plans, each
    checked, none unchecked, none without a state; with noise v and w that
    chapter 4's design ignores the true state leaves Z."""
    delay_s, duration_s = 0.25, 60.0
    n = math.ceil((duration_s - delay_s) / TAU_S)
    assert n == 299
    sim, run = build("6_3_dpc_delay_noise.yaml",
                     {("networks", "uwb"): {"model": "constant", "delay_s": delay_s}})
    m = run.metrics()
    for i, agent in enumerate(run.agents):
        a = m["agents"][f"agent{i + 1}"]
        assert a["jobs"] == a["steps"] == len(plans(sim, agent.source)) == n
        assert a["tube"]["checked"] == n and a["tube"]["unchecked"] == 0 and a["no_state"] == 0
        assert a["tube"]["claimed"] and a["tube"]["exits"] > 0 and a["tube"]["worst_mm"] > 0
        assert a["tube"]["used"] > 1.0
    assert m["qp"]["steps"] == m["qp"]["jobs"] == 2 * n and m["qp"]["no_state"] == 0


def test_every_plan_is_checked_when_sensors_sample_off_the_state_grid():
    """6.2 with 50 ms of controller CPU per job: a sensor released while its
    node's controller runs samples late, off the tau grid of the state records.
    Every plan is still checked (the old check skipped those silently)."""
    sim, run = build("6_2_dpc_with_delay.yaml", {("duration_s",): 20.0,
                                                 ("setup", "controller_exec_time"): 0.05})
    m = run.metrics()
    off = 0
    for i, agent in enumerate(run.agents):
        ps = plans(sim, agent.source)
        off += sum(not on_grid(p.data["state_time_s"], TAU_S) for p in ps)
        tube = m["agents"][f"agent{i + 1}"]["tube"]
        assert tube["checked"] == len(ps) > 90
        assert tube["unchecked"] == 0 and m["agents"][f"agent{i + 1}"]["steps"] == len(ps)
    assert off > 0          # the case is real: some plans' instants are off the grid


def test_every_plan_is_checked_on_the_replica_with_a_coarse_state_grid():
    """The replica recording its state every 0.3 s: control instants k tau =
    0.2 k are on that grid only every third step; the UWB samples (10 Hz) give
    the truth at every one of them."""
    sim, run = build("6_4_robust_dpc_replica.yaml", {("duration_s",): 10.0,
                                                     ("setup", "record_period_s"): 0.3})
    m = run.metrics()
    for i, agent in enumerate(run.agents):
        ps = plans(sim, agent.source)
        assert sum(not on_grid(p.data["state_time_s"], 0.3) for p in ps) > len(ps) / 2
        tube = m["agents"][f"agent{i + 1}"]["tube"]
        assert tube["checked"] == len(ps) > 40 and tube["unchecked"] == 0


def test_the_truth_history_changes_nothing_in_the_run(tmp_path, monkeypatch):
    """Same seed, with and without the in-memory truth: the same log bytes."""
    import netsim.plants.monitor as monitor

    over = {**QUIET, ("outputs", "mcap"): True, ("duration_s",): 5.0,
            ("setup", "controller_exec_time"): 0.05}
    run_experiment(THESIS / "6_2_dpc_with_delay.yaml", tmp_path / "with", 3, over,
                   progress=False)
    monkeypatch.setattr(monitor.StateHistory, "_on_record", lambda self, record: None)
    run_experiment(THESIS / "6_2_dpc_with_delay.yaml", tmp_path / "without", 3, over,
                   progress=False)
    assert (tmp_path / "with" / "run.mcap").read_bytes() == \
        (tmp_path / "without" / "run.mcap").read_bytes()


# -- jobs without a state ----------------------------------------------------------------
def test_jobs_before_the_first_measurement_are_counted_as_no_state():
    """Robust DPC runs at j tau + 30 ms; with a constant 0.5 s UWB delay the first
    position (sampled at 0) arrives at 0.5 s, so the jobs at 0.03, 0.23 and
    0.43 s have no state (velocities come without delay). In 60 s: 300 jobs
    (0.03 + 0.2 j < 60), 3 without a state, 297 steps, each plan checked."""
    delay_s, offset_s, duration_s = 0.5, 0.03, 60.0
    jobs = math.ceil((duration_s - offset_s) / TAU_S)
    blind = math.ceil((delay_s - offset_s) / TAU_S)
    assert (jobs, blind) == (300, 3)
    sim, run = build("6_4_robust_dpc.yaml",
                     {("networks", "uwb"): {"model": "constant", "delay_s": delay_s}})
    m = run.metrics()
    for i, agent in enumerate(run.agents):
        a = m["agents"][f"agent{i + 1}"]
        assert (a["jobs"], a["no_state"], a["steps"]) == (jobs, blind, jobs - blind)
        assert a["tube"]["checked"] == len(plans(sim, agent.source)) == jobs - blind
        assert a["tube"]["unchecked"] == 0
    assert m["qp"]["no_state"] == 2 * blind and m["qp"]["steps"] == 2 * (jobs - blind)


# -- bound violations --------------------------------------------------------------------
def test_nominal_dpc_with_delay_exceeds_the_velocity_limit_and_the_metrics_say_so():
    """6.2 (nominal DPC, UWB delay): counted from the trace's state records,
    cart 2's velocity goes beyond 80 mm/s; metrics.json has the same count and
    worst value, and the force of every applied input (actuate records)."""
    sim, run = build("6_2_dpc_with_delay.yaml")
    m = run.metrics()
    limit = run.design.settings.x_max[1]
    assert limit == 80.0
    for i, robot in enumerate(run.robots):
        xs = np.array([r.data["x"] for r in sim.trace.of_kind("state") if r.source == robot])
        speed = np.abs(xs[:, [1, 3]]).max(axis=1)
        v = m["agents"][f"agent{i + 1}"]["violations"]["velocity"]
        assert v["samples"] == len(xs) and v["count"] == int(np.sum(speed > limit))
        assert v["worst_mm_s"] == pytest.approx(speed.max(), abs=0)
        us = np.array([r.data["u"] for r in sim.trace.of_kind("actuate")
                       if r.source == f"agent{i + 1}/actuator"])
        f = m["agents"][f"agent{i + 1}"]["violations"]["force"]
        assert f["samples"] == len(us) and f["worst_mN"] == pytest.approx(np.abs(us).max(), abs=0)
    v2 = m["agents"]["agent2"]["violations"]["velocity"]
    assert v2["count"] > 0 and v2["worst_mm_s"] > 80.0
    assert m["max_violation"]["velocity_mm_s"] == pytest.approx(v2["worst_mm_s"] - 80.0)


def test_the_centralised_baseline_claims_no_tube_and_reports_its_steps():
    """One controller measuring every tau from 0 with no delay: 10 s give 50
    jobs, 50 steps; it claims no tube, so nothing is checked or unchecked."""
    _, run = build("baseline_centralized_mpc.yaml", {("duration_s",): 10.0})
    m = run.metrics()
    assert (m["qp"]["jobs"], m["qp"]["steps"], m["qp"]["no_state"]) == (50, 50, 0)
    for a in m["agents"].values():
        assert a["tube"] == {**a["tube"], "claimed": False, "checked": 0, "unchecked": 0,
                             "exits": 0}
        assert a["violations"]["force"]["samples"] == 50


# -- the sweep summary -------------------------------------------------------------------
def test_the_sweep_summary_has_the_failure_columns(tmp_path):
    out = tmp_path / "sweep"
    assert main(["sweep", str(ROOT / "experiments" / "sweeps" / "dpc_vs_robust.yaml"),
                 "--out", str(out), "--replicates", "1", "--set", "duration_s=2",
                 "--workers", "1", "--quiet"]) == 0
    columns = set(pq.read_schema(out / "summary.parquet").names)
    for agent in ("agent1", "agent2"):
        p = f"metric.agents.{agent}."
        assert {p + "no_state", p + "jobs", p + "steps", p + "fallbacks", p + "qp_infeasible",
                p + "fallback_streak_max", p + "tube.checked", p + "tube.unchecked",
                p + "tube.exits", p + "tube.worst_mm", p + "tube.used",
                p + "violations.velocity.count", p + "violations.velocity.worst_mm_s",
                p + "violations.position.count", p + "violations.force.worst_mN",
                p + "axes.x.overshoot_mm"} <= columns
    assert {"metric.qp.no_state", "metric.qp.fallbacks", "metric.qp.infeasible",
            "metric.qp.jobs", "metric.max_violation.velocity_mm_s"} <= columns


@pytest.mark.slow
@pytest.mark.parametrize("name", ["6_2_dpc_with_delay.yaml", "6_3_dpc_delay_noise.yaml"])
def test_nominal_dpc_exceeds_80_mm_s_on_every_seed(tmp_path, name):
    """docs/cli.md's table: nominal DPC goes beyond the 80 mm/s velocity limit
    on each of the 20 seeds of 6.2 and of 6.3, and every plan is checked."""
    counts, worst = [], []
    for seed in range(20):
        m = run_experiment(THESIS / name, tmp_path / str(seed), seed, dict(QUIET),
                           progress=False)
        v = [a["violations"]["velocity"] for a in m["agents"].values()]
        counts.append(sum(x["count"] for x in v))
        worst.append(max(x["worst_mm_s"] for x in v))
        for a in m["agents"].values():
            assert a["tube"]["unchecked"] == 0 and a["tube"]["checked"] == a["steps"]
    print(f"\n{name}: |v| > 80 mm/s on {sum(c > 0 for c in counts)} of 20 seeds, "
          f"{min(counts)}-{max(counts)} samples per run, worst {min(worst):.1f}-"
          f"{max(worst):.1f} mm/s")
    assert all(c > 0 for c in counts) and min(worst) > 80.0


def test_a_run_settles_only_when_every_axis_does():
    """The run's settling time was max() over the axes: an axis that never
    settles (nan) was lost when an axis at 0.0 (one that starts at its goal)
    came first, so a run where a robot never settled reported 0.0 s."""
    import math

    from netsim.experiments.metrics import settled_all, settling_time

    t = np.arange(0.0, 10.0, 0.1)
    at_goal = np.zeros_like(t)                      # settled from the start: 0.0
    far = np.full_like(t, 100.0)                    # never within 2 %: nan
    approach = 100.0 * np.exp(-t)                   # within 2 % from t = ln 50 = 3.91 s on
    axes = [settling_time(t, y, reference=100.0) for y in (at_goal, far, approach)]
    assert axes[0] == 0.0 and math.isnan(axes[1]) and axes[2] == pytest.approx(4.0)
    assert max(axes) == 4.0                          # the old definition: the nan is lost
    assert math.isnan(settled_all(axes)) and math.isnan(settled_all(axes[::-1]))
    assert settled_all([axes[0], axes[2]]) == pytest.approx(4.0)
    assert math.isnan(settled_all([]))


def test_a_run_interrupted_between_two_robots_records_still_has_its_series():
    """Ctrl-C can land between robot 1's and robot 2's state records of one
    instant: the series keeps the instants both robots have (it used to fail
    on 41 records against 40)."""
    sim, run = build("6_2_dpc_with_delay.yaml", {("duration_s",): 1.0, **QUIET})
    t, x, _ = run.series()
    # the interrupt came before robot 2's last record: the run never saw it
    t2, x2, u2 = run.records.states["robot2"]
    del t2[-1], x2[-x.shape[1] // 2:], u2[-len(u2) // len(t):]
    t_cut, x_cut, u_cut = run.series()
    assert len(t_cut) == len(t) - 1 and x_cut.shape == (len(t) - 1, x.shape[1])
    assert np.array_equal(x_cut, x[:-1]) and len(u_cut) == len(t) - 1
    assert run.metrics()["agents"]["agent2"]["steps"] > 0


def test_run_records_keep_every_plan_state_whatever_its_length():
    """A centralised plan's x is the whole state (4 M entries: 400 for 100
    carts); the lengths were kept in a bytearray, which holds 255 at most.
    Each plan comes back with its instant, x_hat and x as recorded, None
    where the record had none."""
    from dpc.plugin.collect import RunRecords
    from netsim.core.trace import TraceRecord

    rec = RunRecords([])
    big = [float(k) for k in range(400)]
    rec.on_record(TraceRecord(0.2, "plan", "mpc", {"state_time_s": 0.2, "x": big}))
    rec.on_record(TraceRecord(0.4, "plan", "mpc", {"state_time_s": None, "x_hat": [1.0, 2.0],
                                                   "x": [3.0]}))
    (t0, hat0, x0), (t1, hat1, x1) = rec.plans()["mpc"]
    assert t0 == 0.2 and hat0 is None and x0.tolist() == big
    assert t1 is None and hat1.tolist() == [1.0, 2.0] and x1.tolist() == [3.0]


def test_run_records_plans_read_the_same_on_every_pass_one_plan_at_a_time():
    """The metrics read a source's plans twice (tube, then estimate): each
    pass gives the same plans, and a pass makes them as it goes (the plans
    of a long run are not all held at once)."""
    import gc
    import weakref

    from dpc.plugin.collect import RunRecords
    from netsim.core.trace import TraceRecord

    rec = RunRecords([])
    for k in range(1000):
        rec.on_record(TraceRecord(0.2 * k, "plan", "a1", {
            "state_time_s": 0.2 * k, "x_hat": [float(k), 1.0], "x": [float(-k)]}))
    rows = rec.plans()["a1"]
    seen = [weakref.ref(x) for _, _, x in rows]      # each plan's x, once the pass is on
    gc.collect()
    # a pass made each plan as it went: none is held once it has moved on
    assert sum(r() is not None for r in seen) == 0
    assert len(rows) == 1000
    first = [(t, h.tolist(), x.tolist()) for t, h, x in rows]
    assert first == [(t, h.tolist(), x.tolist()) for t, h, x in rows]
    assert first[999] == (0.2 * 999, [999.0, 1.0], [-999.0])
