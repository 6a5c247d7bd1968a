"""CPU scheduling: response-time analysis, EDF vs fixed priority, segments,
overruns, clocks, measured execution times."""
import math
import time

import numpy as np
import pytest

import netsim as ns


def task_set(sim, scheduler, tasks):
    node = ns.Node(sim, "cpu", scheduler=scheduler)
    out = []
    for i, (c, t) in enumerate(tasks):
        out.append(node.add_task(ns.PeriodicTask(f"t{i}", ns.Segment(None, c), period_s=t,
                                                 priority=i)))
    return node, out


def test_response_time_analysis_textbook_value():
    # Burns & Wellings' example: (C, T) = (3, 7), (3, 12), (5, 20) -> R = 3, 6, 20
    assert ns.response_time_analysis([3, 3, 5], [7, 12, 20]) == [3, 6, 20]
    assert ns.response_time_analysis([2, 4], [5, 7]) == [2, math.inf]


@pytest.mark.parametrize("tasks", [
    [(0.001, 0.004), (0.002, 0.006), (0.003, 0.013)],
    [(0.003, 0.007), (0.003, 0.012), (0.005, 0.020)],
])
def test_fixed_priority_measured_maxima_equal_rta(tasks):
    sim = ns.Simulation()
    _, ts = task_set(sim, "fixed_priority", tasks)
    hyper = float(np.lcm.reduce([round(t * 1000) for _, t in tasks])) / 1000
    sim.run(2 * hyper + 1e-9)
    expected = ns.response_time_analysis([c for c, _ in tasks], [t for _, t in tasks])
    measured = [t.stats.max_response_s for t in ts]
    assert measured == pytest.approx(expected, abs=1e-12)
    assert all(t.stats.deadline_misses == 0 for t in ts)


def test_edf_schedules_a_set_that_fixed_priority_misses():
    tasks = [(0.002, 0.005), (0.004, 0.007)]  # U = 0.971
    misses = {}
    for policy in ("fixed_priority", "deadline_monotonic", "edf"):
        sim = ns.Simulation()
        _, ts = task_set(sim, policy, tasks)
        sim.run(0.035 * 4 + 1e-9)
        misses[policy] = [t.stats.deadline_misses for t in ts]
        recorded = sim.trace.of_kind("deadline_miss")
        assert len(recorded) == sum(misses[policy])
    assert misses["edf"] == [0, 0]
    assert misses["fixed_priority"][0] == 0 and misses["fixed_priority"][1] > 0
    assert misses["deadline_monotonic"] == misses["fixed_priority"]


def test_segments_code_runs_at_segment_start_and_preemption_is_traced():
    sim = ns.Simulation()
    node = ns.Node(sim, "cpu")
    stamps = []
    low = ns.PeriodicTask("low", [ns.Segment(lambda j: stamps.append(("a", j.now)), 0.004),
                                  ns.Segment(lambda j: stamps.append(("b", j.now)), 0.001)],
                          period_s=1.0, priority=5)
    high = ns.PeriodicTask("high", ns.Segment(None, 0.002), period_s=1.0, offset_s=0.001,
                           priority=1)
    node.add_task(low)
    node.add_task(high)
    sim.run(0.5)
    # low runs 1 ms, is preempted for 2 ms, finishes its 4 ms segment at 6 ms
    assert stamps == [("a", 0.0), ("b", pytest.approx(0.006))]
    assert low.stats.response_times_s == [pytest.approx(0.007)]
    kinds = [(r.kind, r.source) for r in sim.trace if r.kind in ("preempt", "resume")]
    assert kinds == [("preempt", "cpu/low"), ("resume", "cpu/low")]


def test_overrun_is_recorded_and_jobs_queue_or_skip():
    for policy, finished in (("queue", 10), ("skip", 5)):
        sim = ns.Simulation()
        node = ns.Node(sim, "cpu")
        t = node.add_task(ns.PeriodicTask("slow", ns.Segment(None, 0.015), period_s=0.010,
                                          on_overrun=policy))
        sim.run(0.0999)
        assert t.stats.overruns > 0
        assert len(sim.trace.of_kind("overrun")) == t.stats.overruns
        assert t.stats.finished == (6 if policy == "queue" else 5)
        if policy == "skip":
            assert t.stats.skipped == t.stats.overruns


def test_event_task_released_by_mailbox_and_trigger():
    sim = ns.Simulation()
    node = ns.Node(sim, "n")
    seen = []
    worker = node.add_task(ns.EventTask("worker", lambda j: seen.append((j.now, j.message)),
                                        triggers=["box"]))

    def producer(job):
        job.node.mailbox("box").post(job.index)
        if job.index == 2:
            worker.trigger("direct")

    node.add_task(ns.PeriodicTask("producer", producer, period_s=0.1, priority=-1))
    sim.run(0.25)
    assert seen == [(0.0, 0), (pytest.approx(0.1), 1), (pytest.approx(0.2), 2),
                    (pytest.approx(0.2), "direct")]


def test_clock_offset_and_drift_shift_periodic_releases():
    sim = ns.Simulation()
    clock = ns.Clock(offset_s=0.003, drift=1e-3)
    node = ns.Node(sim, "n", clock=clock)
    node.add_task(ns.PeriodicTask("t", lambda j: None, period_s=0.1, offset_s=0.01))
    sim.run(1.0)
    rel = [r.time_s for r in sim.trace.of_kind("release")]
    expected = [(0.01 + k * 0.1 - 0.003) / 1.001 for k in range(len(rel))]
    assert len(rel) == 10
    assert rel == pytest.approx(expected, abs=1e-9)  # event times are on the ns grid


def test_measured_execution_time_scales_wall_clock():
    sim = ns.Simulation()
    node = ns.Node(sim, "n")

    def busy(job):
        t0 = time.perf_counter()
        while time.perf_counter() - t0 < 0.002:
            pass

    t = node.add_task(ns.PeriodicTask("solver", ns.Segment(busy, ns.MeasuredTime(scale=10.0)),
                                      period_s=1.0))
    sim.run(0.5)
    r = t.stats.response_times_s[0]
    assert 0.020 <= r < 0.2


def test_random_execution_times_come_from_the_task_stream():
    def run(seed):
        sim = ns.Simulation(seed=seed)
        node = ns.Node(sim, "n")
        t = node.add_task(ns.PeriodicTask("t", ns.Segment(None, ns.UniformTime(0.001, 0.003)),
                                          period_s=0.01))
        sim.run(1.0)
        return t.stats.response_times_s

    a, b, c = run(1), run(1), run(2)
    assert a == b and a != c
    assert 0.001 <= min(a) and max(a) <= 0.003
    assert np.mean(a) == pytest.approx(0.002, abs=2e-4)


def test_delivery_is_visible_to_a_release_at_the_same_instant():
    """Phase order DELIVER < RELEASE: a periodic controller released at t sees
    the packet delivered at t; the segment ending at t (COMPLETE) comes first."""
    sim = ns.Simulation()
    net = ns.ConstantDelayNetwork(sim, "net", 0.1)
    src, dst = ns.Node(sim, "src"), ns.Node(sim, "dst")
    seen = []
    dst.add_task(ns.PeriodicTask("ctrl", lambda j: seen.append(
        None if dst.mailbox("in").latest is None else dst.mailbox("in").latest.payload),
        period_s=0.1))
    src.add_task(ns.PeriodicTask("tx", lambda j: net.send(j.node, dst, "in", j.index),
                                 period_s=0.1))
    sim.run(0.35)
    assert seen == [None, 0, 1, 2]
    order = [r.kind for r in sim.trace if r.time_s == pytest.approx(0.1)
             and r.kind in ("delivered", "release")]
    assert order[:2] == ["delivered", "release"]


def test_phase_order_holds_for_events_scheduled_from_different_instants():
    """0.0003 + (0.0008 - 0.0003) is 0.0007999999999999999 in floating point:
    an event scheduled at 0.0008 from 0.0003 must still fall on the same
    instant as one scheduled at 0.0008 from 0, so that phases order them."""
    a, t = 0.0003, 0.0008
    assert a + (t - a) != t             # the case is real
    sim = ns.Simulation(trace=False)
    order: list[str] = []
    sim.call_at(t, ns.Phase.RELEASE, order.append, "release (from 0)")
    sim.call_at(a, ns.Phase.PLANT, lambda: sim.call_at(t, ns.Phase.MEDIUM, order.append,
                                                       "medium (from 0.0003)"))
    sim.call_at(a, ns.Phase.PLANT, lambda: sim.call_in(t - a, ns.Phase.DELIVER, order.append,
                                                       "deliver (in 0.0005)"))
    sim.run()
    assert order == ["deliver (in 0.0005)", "release (from 0)", "medium (from 0.0003)"]
    assert sim.now == t


def test_simpy_processes_share_the_queue_with_netsim_calls():
    """A user's SimPy process (timeouts, an event it succeeds, a failure it
    catches) interleaves with netsim's calls by time, then by SimPy's
    priority against the phases (SimPy's NORMAL = 1 runs before every phase),
    and a run with a limit stops before it, with ``now`` at the limit."""
    sim = ns.Simulation(trace=False)
    env = sim.env
    seen: list[tuple[float, str]] = []

    def proc():
        yield env.timeout(0.001)
        seen.append((env.now, "process after 1 ms"))
        done = env.event()
        sim.call_in(0.001, ns.Phase.PLANT, done.succeed, "ok")
        value = yield done
        seen.append((env.now, f"process woken: {value}"))
        bad = env.event()
        bad.fail(ValueError("caught"))
        try:
            yield bad
        except ValueError as e:
            seen.append((env.now, str(e)))
        yield env.timeout(1.0)
        seen.append((env.now, "never: after the limit"))

    env.process(proc())
    sim.call_at(0.001, ns.Phase.RELEASE, lambda: seen.append((sim.now, "release at 1 ms")))
    sim.call_at(0.002, ns.Phase.MONITOR, lambda: seen.append((sim.now, "monitor at 2 ms")))
    sim.run(0.5)
    assert seen == [(0.001, "process after 1 ms"), (0.001, "release at 1 ms"),
                    (0.002, "process woken: ok"), (0.002, "caught"),
                    (0.002, "monitor at 2 ms")]
    assert sim.now == 0.5


def test_missing_node_and_bad_task_are_clear_errors():
    sim = ns.Simulation()
    net = ns.IdealNetwork(sim, "net")
    a = ns.Node(sim, "a")
    with pytest.raises(KeyError, match="network 'net': no node named 'ghost'"):
        net.send(a, "ghost", "in", 1)
    with pytest.raises(ValueError, match="period must be positive"):
        ns.PeriodicTask("t", lambda j: None, period_s=0.0)
    with pytest.raises(KeyError, match="unknown scheduler 'rr'"):
        ns.Node(sim, "b", scheduler="rr")
    a.add_task(ns.EventTask("t", lambda j: None))
    with pytest.raises(ValueError, match="already has a task 't'"):
        a.add_task(ns.EventTask("t", lambda j: None))
