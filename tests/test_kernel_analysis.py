"""Schedulability analysis against the simulated worst case: deadlines
shorter than periods, release jitter, context-switch overhead, EDF's
processor-demand test (the numbers are worked out by hand in the comments)."""
import math

import pytest

import netsim as ns


def test_deadlines_shorter_than_periods_are_checked_against_the_deadline():
    # (C, T, D) = (1, 4, 4), (2, 10, 2.5): R_2 = 2 + 1 = 3 > 2.5 (fits T = 10)
    assert ns.response_time_analysis([1, 2], [4, 10]) == [1, 3]
    assert ns.response_time_analysis([1, 2], [4, 10], deadlines_s=[4, 2.5]) == [1, math.inf]
    with pytest.raises(ValueError, match="D <= T"):
        ns.response_time_analysis([1], [4], deadlines_s=[5])


def test_release_jitter_equals_the_simulated_worst_case():
    """tau1 (C 2, T 10, J 4), tau2 (C 7, T 20): w = 7 + ceil((w + 4) / 10) 2
    gives 11 (without the jitter, 9). Simulated: tau1's first job released 4
    late at 0 (nominal -4), the next on time at 6; tau2 at 0 runs 2-6 and
    8-11."""
    assert ns.response_time_analysis([2, 7], [10, 20]) == [2, 9]
    r = ns.response_time_analysis([2, 7], [10, 20], jitter_s=[4, 0])
    assert r == [6, 11]           # tau1: its own 4 of jitter + 2
    sim = ns.Simulation()
    node = ns.Node(sim, "cpu")
    t1 = node.add_task(ns.EventTask("t1", ns.Segment(None, 0.002), priority=1))
    t2 = node.add_task(ns.PeriodicTask("t2", ns.Segment(None, 0.007), period_s=0.020,
                                       priority=2))
    for at in (0.0, 0.006, 0.016):
        sim.call_at(at, ns.Phase.RELEASE, t1.trigger)
    sim.run(0.019)
    assert t2.stats.response_times_s == [pytest.approx(0.011)]


@pytest.mark.parametrize("switch_s, expected_s", [
    (0.0, [0.001, 0.003, 0.010]),
    # C + 2c = 1.2, 2.2, 3.2 ms: R1 = 1.2; R2 = 2.2 + 1.2 = 3.4;
    # R3: 6.6 -> 3.2 + 2*1.2 + 2*2.2 = 10.0 -> 3.2 + 3*1.2 + 2*2.2 = 11.2 (fixed point)
    (0.0001, [0.0012, 0.0034, 0.0112]),
])
def test_context_switch_cost_adds_what_the_analysis_predicts(switch_s, expected_s):
    tasks = [(0.001, 0.004), (0.002, 0.006), (0.003, 0.013)]
    c = [t[0] for t in tasks]
    p = [t[1] for t in tasks]
    assert ns.response_time_analysis(c, p, context_switch_s=switch_s) == \
        pytest.approx(expected_s, abs=1e-12)
    sim = ns.Simulation()
    node = ns.Node(sim, "cpu", context_switch_s=switch_s)
    ts = [node.add_task(ns.PeriodicTask(f"t{i}", ns.Segment(None, ci), period_s=ti,
                                        priority=i)) for i, (ci, ti) in enumerate(tasks)]
    sim.run(2 * 0.156 + 1e-9)          # two hyperperiods (lcm 4, 6, 13 = 156 ms)
    assert [t.stats.max_response_s for t in ts] == pytest.approx(expected_s, abs=1e-12)


def test_edf_processor_demand_test_and_the_simulation_agree():
    # (C, T, D) = (2, 5, 3), (4, 7, 6): h(13) = floor(15/5) 2 + floor(14/7) 4 = 14 > 13
    assert ns.processor_demand(13, [2, 4], [5, 7], [3, 6]) == 14
    assert not ns.edf_schedulable([2, 4], [5, 7], [3, 6])
    assert ns.edf_schedulable([2, 4], [5, 7], [4, 7])      # U = 0.971, h(d) <= d
    assert not ns.edf_schedulable([3, 4], [5, 7])          # U > 1
    for deadlines, misses in (((0.003, 0.006), True), ((0.004, 0.007), False)):
        sim = ns.Simulation()
        node = ns.Node(sim, "cpu", scheduler="edf")
        ts = [node.add_task(ns.PeriodicTask(f"t{i}", ns.Segment(None, c), period_s=t,
                                            deadline_s=d))
              for i, (c, t, d) in enumerate(zip((0.002, 0.004), (0.005, 0.007), deadlines))]
        sim.run(0.035 * 2)
        assert (sum(t.stats.deadline_misses for t in ts) > 0) == misses


def test_pip_blocking_terms():
    # three tasks, two monitors: tau3 holds A for 3 and B for 2, tau2 holds B for 4;
    # tau1 uses A and B: blocked once per monitor (max 3 + 4) and once per lower
    # task (3 from tau3 max(3, 2), 4 from tau2): min(7, 7) = 7; tau2 (uses B, and A
    # is used above it): per task max(3, 2) = 3, per monitor 3 + 2 = 5 -> 3
    cs = [{"A": 1.0, "B": 1.0}, {"B": 4.0}, {"A": 3.0, "B": 2.0}]
    assert ns.pip_blocking(cs) == [7.0, 3.0, 0.0]
