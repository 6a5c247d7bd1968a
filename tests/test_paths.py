"""Path tracking (thesis 6.5): goals as waypoints in time, shifted costs and
terminal constraint."""
import numpy as np
import pytest

import netsim as ns
from dpc.casestudy.carts import CART_LAYOUT
from dpc.casestudy.designs import THESIS_SETTINGS
from dpc.casestudy.model import carts_model
from dpc.casestudy.params import THESIS_X0_DEVIATION
from dpc.mpc import design, paths
from dpc.plugin import carts_loop

TIMES = [0.0, 20.0, 40.0, 60.0]
GOALS = [[[0, 0], [0, 0]], [[100, 0], [100, 0]], [[100, 100], [100, 100]], [[-50, 50], [-50, 50]]]


def track(waypoints):
    d = design.design(carts_model(), THESIS_SETTINGS)
    sim = ns.Simulation()
    loop = carts_loop.carts_dpc(sim, d, THESIS_X0_DEVIATION, goals=waypoints)
    rec = []
    sim.every(0.2, ns.Phase.MONITOR, lambda k: rec.append(loop.plant.state))
    sim.run(80.0)
    return loop, np.array(rec)


def test_waypoints_ramp_and_hold():
    wp = paths.Waypoints.of(TIMES, GOALS, max_rate_mm_s=10.0, layout=CART_LAYOUT)
    assert wp.goal(0.0, 1).tolist() == [0, 0, 0, 0]
    assert wp.position(25.0, 0) == pytest.approx([50.0, 0.0])        # 10 mm/s for 5 s
    assert wp.position(39.9, 0) == pytest.approx([100.0, 0.0])
    with pytest.raises(ValueError, match="increase"):
        paths.Waypoints.of([0, 0], GOALS[:2], layout=CART_LAYOUT)


def test_dpc_reaches_every_waypoint():
    loop, r = track(paths.Waypoints.of(TIMES, GOALS, max_rate_mm_s=20.0, layout=CART_LAYOUT))
    for t_end, goal in zip(TIMES[1:] + [80.0], GOALS):
        x = r[int(round(t_end / 0.2)) - 1]
        err = np.abs(x[[0, 2, 4, 6]] - np.array(goal).ravel()).max()
        assert err < 1.0, (t_end, err)
    assert all(a.stats.qp_failures == 0 for a in loop.agents)
    assert np.abs(r[:, [1, 3, 5, 7]]).max() <= 80.0


def test_goal_jumps_are_recorded_infeasibilities_and_the_candidate_keeps_going():
    loop, r = track(paths.Waypoints.of(TIMES, GOALS, layout=CART_LAYOUT))
    failures = [a.stats.qp_failures for a in loop.agents]
    print(f"\ngoal jumps without ramp: QP failures per agent {failures}, "
          f"reasons {[a.stats.reasons for a in loop.agents]}")
    assert min(failures) > 0 and all(a.stats.fallbacks == f for a, f in zip(loop.agents, failures))
    final = r[-1][[0, 2, 4, 6]]
    assert np.abs(final - np.array(GOALS[-1]).ravel()).max() < 1.0
