"""Robust networked DPC (chapter 5) on the E-PUCK replica with the thesis's
delays and noise, with the design of docs/robust-design.md."""
import dataclasses
from pathlib import Path

import numpy as np
import pytest

from netsim import Inputs
from dpc.casestudy.carts import CART_LAYOUT
from dpc.casestudy.model import carts_model
from dpc.mpc import design as dsg
from dpc.mpc.state import DelayCompensation
from dpc.plugin import robust_study as rs


def test_thesis_bounds_make_the_robust_design_empty():
    d = dsg.design(carts_model(), dataclasses.replace(rs.ROBUST_SETTINGS, v_bound=(95.0, 80.0)))
    assert not d.feasible
    assert any("Xhat is empty" in p for p in d.problems)
    # the velocity tube alone is dozens of times the 80 mm/s limit
    assert d.agents[0].Z.axis_extents()[1][1] > 20 * 80


def test_largest_feasible_design_bound_on_v():
    b = rs.largest_feasible_v_bound(rs.ROBUST_SETTINGS, hi_mm=5.0, tol_mm=0.05)
    print(f"\nlargest feasible |v| design bound: {b:.2f} mm")
    assert 0.5 <= b < 2.0
    assert dsg.design(carts_model(), rs.ROBUST_SETTINGS).feasible


@pytest.mark.slow
def test_robust_dpc_on_the_replica_over_20_seeds():
    d = dsg.design(carts_model(), rs.ROBUST_SETTINGS)
    results = [rs.run_replica(d, seed, duration_s=60.0) for seed in range(20)]
    infeasible = sum(r.qp_infeasible for r in results)
    worst_v = max(r.max_speed_mm_s for r in results)
    worst_f = max(r.max_force_mN for r in results)
    worst_p = max(r.max_position_mm for r in results)
    radius = max(r.final_radius_mm for r in results)
    outside = np.mean([r.error_outside_design for r in results])
    print(f"\nrobust DPC, 20 seeds: QP infeasible {infeasible}, max |v| {worst_v:.1f} mm/s, "
          f"max |F| {worst_f:.1f} mN, max |p| {worst_p:.1f} mm, final radius <= {radius:.1f} mm, "
          f"prediction error outside D in {100 * outside:.1f} % of steps")
    assert infeasible == 0
    assert worst_v <= 80.0 and worst_f <= 160.0 and worst_p <= 1000.0
    assert radius < 30.0
    assert outside > 0.9      # the true noise is almost always beyond the design bound


def test_delay_compensation_predicts_from_the_sample_time():
    """(5.2) generalised: p(t_c) = p(t_s) + integral of the known velocity."""
    from netsim import Measurement

    vel = [Measurement(np.array([10.0 * k, -5.0]), 0.1 * k, "t", k) for k in range(5)]
    pos = [Measurement(np.array([100.0, 50.0]), 0.1, "u", 1)]
    inputs = Inputs({"meas": tuple(pos), "vel": tuple(vel)}, "meas")

    dc = DelayCompensation(CART_LAYOUT, origin=[0.0, 0.0], velocity_period_s=0.1,
                           rule="trapezoid")
    x = dc.state(0.43 - 0.03, inputs)        # control instant 0.4 s (released at 0.43 s)
    # from 0.1 s to 0.4 s: trapezoid of 10, 20, 30, 40 mm/s -> 0.1 * (15 + 25 + 35) = 7.5 mm
    assert x == pytest.approx([107.5, 40.0, 50.0 - 1.5, -5.0])
    assert dc.sample_s == 0.1       # what the state holds: the position sampled at 0.1 s


@pytest.mark.parametrize("rule", ["trapezoid", "euler"])
def test_delay_compensation_sums_the_velocities_as_numpy_would_bit_for_bit(rule):
    """The displacement is summed over a few floats per step; it must give
    the same floats as the arrays' ``out += h * (va or 0.5 * (va + vb))``
    from zeros, step by step in grid order (the logs of earlier versions
    stay byte-identical): 200 random velocity grids of 2 to 40 samples."""
    from netsim import Measurement

    rng = np.random.default_rng(7)
    h = 0.02
    for trial in range(200):
        n = int(rng.integers(2, 41))
        values = rng.normal(0.0, 80.0, (n, 2)) * rng.choice([1e-6, 1.0, 1e4], size=(n, 1))
        vel = [Measurement(values[k], h * k, "t", k) for k in range(n)]
        inputs = Inputs({"meas": (Measurement(np.array([3.0, -4.0]), 0.0, "u", 0),),
                         "vel": tuple(vel)}, "meas")
        dc = DelayCompensation(CART_LAYOUT, origin=[0.0, 0.0], velocity_period_s=h, rule=rule)
        x = dc.state(h * (n - 1), inputs)
        out = np.zeros(2)
        for k in range(n - 1):
            out += h * (values[k] if rule == "euler" else 0.5 * (values[k] + values[k + 1]))
        expected = np.array([3.0, -4.0]) + out
        assert x[list(CART_LAYOUT.positions)].tobytes() == expected.tobytes(), trial


def test_delay_compensation_keeps_the_last_200_velocity_samples():
    """1000 velocity samples on a 0.01 s grid (step 500's after step 700's):
    a position sampled 200 steps before the newest is still predicted, one
    201 steps before is not (its velocities are dropped), and the table
    holds those 201 samples, the late one dropped too."""
    from netsim import Measurement

    h, n = 0.01, 1000
    order = [k for k in range(701) if k != 500] + [500] + list(range(701, n))   # 500 late
    vel = [Measurement(np.array([1.0, 0.0]), h * k, "t", k) for k in order]
    dc = DelayCompensation(CART_LAYOUT, origin=[0.0, 0.0], velocity_period_s=h)

    def predicted(sample_k: int):
        inputs = Inputs({"meas": (Measurement(np.array([0.0, 0.0]), h * sample_k, "u", 0),),
                         "vel": tuple(vel)}, "meas")
        dc.reset()
        return dc.state(h * (n - 1), inputs)

    x = predicted(n - 1 - 200)
    assert x is not None and x[0] == pytest.approx(200 * h)
    assert predicted(n - 1 - 201) is None
    assert len(dc._vel) == 201 and min(dc._vel) == n - 1 - 200


def test_every_step_reports_the_age_of_what_it_planned_from(tmp_path):
    """Robust DPC has no age bound, so its ``stale_steps`` is None (it was 0
    by construction, even when it planned from measurements seconds old);
    ``measurement_age`` sees the age whatever the source. With every UWB
    measurement 0.3 s late (sampled every 0.1 s on the control grid), the
    newest one at each control instant is exactly 0.3 s old; with 90 % of
    them lost, steps plan from older ones (up to seconds)."""
    from netsim.experiments.runner import run_experiment

    base = Path(__file__).resolve().parents[1] / "experiments/thesis/6_4_robust_dpc.yaml"
    common = {("duration_s",): 20.0, ("outputs", "figures"): False}
    late = run_experiment(base, tmp_path / "late", overrides={
        **common, ("networks", "uwb"): {"model": "constant", "delay_s": 0.3}}, progress=False)
    lossy = run_experiment(base, tmp_path / "lossy", overrides={
        **common, ("networks", "uwb"): {"model": "gaussian", "mean_s": 0.2062, "std_s": 0.0414,
                                        "loss": {"model": "bernoulli", "p": 0.9}}},
        progress=False)
    for metrics in (late, lossy):
        for agent in metrics["agents"].values():
            assert agent["stale_steps"] is None
    for agent in late["agents"].values():
        age = agent["measurement_age"]
        assert age["count"] == agent["steps"] > 90       # 20 s at 0.2 s, less start-up
        assert age["median_ms"] == pytest.approx(300.0) and age["max_ms"] == pytest.approx(300.0)
    worst = max(a["measurement_age"]["max_ms"] for a in lossy["agents"].values())
    # (1 s old after about 8 samples lost in a row: 0.9**8 = 43 % at each of ~200 samples)
    assert worst >= 1000.0
