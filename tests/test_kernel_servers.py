"""Bandwidth servers (CBS, TBS) against their analytic guarantees: under
overload a CBS with budget Q and period T gives its task exactly Q/T of the
CPU, and a TBS of utilisation U gives deadlines max(r, d_prev) + C/U that EDF
meets when the total utilisation is at most one."""
import pytest

import netsim as ns

Q_S, T_S = 0.001, 0.004     # a 25 % server
WORK_S = 0.100              # the served job: 100 budgets of work


def _served(hard: bool, hog: bool):
    sim = ns.Simulation(seed=0)
    node = ns.Node(sim, "cpu", scheduler="edf")
    # One job that wants the CPU for 100 ms: it would take all of it.
    task = node.add_task(ns.PeriodicTask("hungry", ns.Segment(None, WORK_S), period_s=10.0))
    other = None
    if hog:
        # C 3, T 4: with the server's 25 %, the CPU is exactly full.
        other = node.add_task(ns.PeriodicTask("periodic", ns.Segment(None, 0.003),
                                              period_s=0.004))
    cbs = ns.ConstantBandwidthServer(node, "cbs", Q_S, T_S, hard=hard)
    cbs.attach(task)
    sim.run(0.5)
    return task, other, cbs


def test_a_hard_cbs_alone_gives_exactly_q_over_t():
    task, _, cbs = _served(hard=True, hog=False)
    # Q in each period T, from 0: the 100th millisecond of work is done in
    # the 100th period, 1 ms after it starts: 99 T + Q = 397 ms.
    (response,) = task.stats.response_times_s
    assert response == pytest.approx(99 * T_S + Q_S, abs=1e-9)
    assert cbs.overruns == 99           # the last budget is used up by the finish
    assert WORK_S / response == pytest.approx(Q_S / T_S, rel=0.01)


@pytest.mark.parametrize("hard", [False, True])
def test_a_cbs_beside_a_periodic_task_gives_exactly_q_over_t(hard):
    task, other, _ = _served(hard=hard, hog=True)
    (response,) = task.stats.response_times_s
    # Exactly Q per T: the work ends in the 100th period, (396, 400] ms.
    assert 99 * T_S < response <= 100 * T_S + 1e-9
    # and the periodic task (U = 0.75, 0.75 + 0.25 = 1) meets every deadline
    assert other.stats.deadline_misses == 0
    assert other.stats.finished == 125          # released at 0, 4, ..., 496 ms


def test_a_soft_cbs_takes_an_idle_cpu():
    task, _, cbs = _served(hard=False, hog=False)
    # Nothing else to run: a soft CBS keeps postponing its deadline and runs on.
    assert task.stats.response_times_s == [pytest.approx(WORK_S)]
    assert cbs.overruns == 99


def test_cbs_resets_when_a_job_arrives_at_an_idle_server():
    sim = ns.Simulation()
    node = ns.Node(sim, "cpu", scheduler="edf")
    task = node.add_task(ns.EventTask("t", ns.Segment(None, 0.0005)))
    cbs = ns.ConstantBandwidthServer(node, "cbs", Q_S, T_S)
    cbs.attach(task)
    sim.call_at(0.0, ns.Phase.RELEASE, task.trigger)
    sim.call_at(0.010, ns.Phase.RELEASE, task.trigger)
    sim.run(0.02)
    # c_s = 0 >= (d_s - 0) U at 0; then 0.5 ms left >= (4 - 10) U at 10 ms
    assert cbs.periods == 2
    assert cbs.deadline_s == pytest.approx(0.014)
    assert task.stats.response_times_s == [pytest.approx(0.0005)] * 2


def test_tbs_deadlines_are_max_of_release_and_last_plus_c_over_u():
    sim = ns.Simulation()
    node = ns.Node(sim, "cpu", scheduler="edf")
    # C 1 ms every 2 ms (50 %) through a 25 % TBS: deadlines 4, 8, 12, ... ms
    deadlines = []
    served = node.add_task(ns.PeriodicTask(
        "served", ns.Segment(lambda job: deadlines.append(job.deadline_abs_s), 0.001),
        period_s=0.002, wcet_s=0.001))
    other = node.add_task(ns.PeriodicTask("periodic", ns.Segment(None, 0.003),
                                          period_s=0.004))
    tbs = ns.TotalBandwidthServer(node, "tbs", 0.25)
    tbs.attach(served)
    sim.run(0.2)
    assert deadlines[:5] == pytest.approx([0.004, 0.008, 0.012, 0.016, 0.020])
    # U 0.25 + 0.75 = 1: EDF meets every deadline, the TBS's too
    assert served.stats.deadline_misses == other.stats.deadline_misses == 0
    # the served task gets 25 %: one job per 4 ms (50 in 200 ms, the last at 200)
    assert served.stats.finished in (49, 50)


def test_servers_check_their_parameters():
    sim = ns.Simulation()
    node = ns.Node(sim, "cpu", scheduler="edf")
    task = node.add_task(ns.PeriodicTask("t", ns.Segment(None, 0.001), period_s=0.01))
    with pytest.raises(ns.ConfigurationError, match="budget <= period"):
        ns.ConstantBandwidthServer(node, "bad", 0.02, 0.01)
    with pytest.raises(ns.ConfigurationError, match="wcet_s"):
        ns.TotalBandwidthServer(node, "tbs", 0.5).attach(task)
    cbs = ns.ConstantBandwidthServer(node, "cbs", 0.001, 0.01)
    cbs.attach(task)
    with pytest.raises(ns.ConfigurationError, match="already has server"):
        ns.ConstantBandwidthServer(node, "cbs2", 0.001, 0.01).attach(task)
    assert ns.server_registry.get("cbs") is ns.ConstantBandwidthServer
