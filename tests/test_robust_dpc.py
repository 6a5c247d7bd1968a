"""Robust networked DPC (chapter 5) on the E-PUCK replica with the thesis's
delays and noise, with the design of docs/robust-design.md."""
import dataclasses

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
