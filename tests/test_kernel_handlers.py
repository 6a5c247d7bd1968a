"""Interrupt handlers and timers (ttCreateHandler, ttCreateTimer,
ttCreatePeriodicTimer, ttRemoveTimer, ttAttachTriggerHandler,
ttAttachNetworkHandler), overrun handlers (ttAttachDLHandler,
ttAttachWCETHandler) and the same-instant order of timers."""
import pytest

import netsim as ns


def test_handler_runs_above_every_task_whatever_the_numbers():
    """A task of priority -100 runs 5 ms from 0; a timer at 1 ms invokes a
    handler of priority 50 taking 2 ms: the handler ends at 3 ms, the task at 7."""
    sim = ns.Simulation()
    node = ns.Node(sim, "cpu")
    task = node.add_task(ns.PeriodicTask("t", ns.Segment(None, 0.005), period_s=1.0,
                                         priority=-100))
    seen = []
    hdl = node.add_task(ns.Handler("h", ns.Segment(lambda j: seen.append(j.message), 0.002),
                                   priority=50))
    ns.create_timer(node, "once", 0.001, hdl)
    sim.run(0.5)
    assert task.stats.response_times_s == [pytest.approx(0.007)]
    assert hdl.stats.response_times_s == [pytest.approx(0.002)]
    assert seen == ["once"] and "once" not in node.timers


def test_handlers_order_by_their_priority_and_queue_invocations():
    sim = ns.Simulation()
    node = ns.Node(sim, "cpu")
    order = []
    lo = node.add_task(ns.Handler("lo", ns.Segment(lambda j: order.append(("lo", j.now)), 0.001),
                                  priority=2))
    hi = node.add_task(ns.Handler("hi", ns.Segment(lambda j: order.append(("hi", j.now)), 0.001),
                                  priority=1))
    sim.call_at(0.0, ns.Phase.TIMER, lo.trigger)
    sim.call_at(0.0, ns.Phase.TIMER, lo.trigger)     # a second invocation queues
    sim.call_at(0.0005, ns.Phase.TIMER, hi.trigger)  # preempts lo
    sim.run(0.1)
    assert order == [("lo", 0.0), ("hi", pytest.approx(0.0005)), ("lo", pytest.approx(0.002))]
    assert lo.stats.finished == 2 and lo.stats.overruns == 1


def test_periodic_timer_handler_and_task_give_the_servo_delay():
    """TrueTime's servo implementation 4: a periodic timer (6 ms) invokes a
    sampling handler that posts to a mailbox; the controller task it releases
    computes 2 ms and outputs: 2 ms from sample to output, every period."""
    sim = ns.Simulation()
    node = ns.Node(sim, "cpu")
    samples, outputs = [], []

    def sampler(job):
        samples.append(job.now)
        job.node.mailbox("samples").post(job.now)

    node.mailbox("samples", ns.Fifo, capacity=10)    # ttCreateMailbox('Samples', 10)
    hdl = node.add_task(ns.Handler("sampler", sampler))
    node.add_task(ns.EventTask("pid", [ns.Segment(None, 0.002),
                                       ns.Segment(lambda j: outputs.append(j.now))],
                               triggers=["samples"]))
    timer = ns.create_periodic_timer(node, "timer", 0.006, hdl)
    sim.call_at(0.0601, ns.Phase.TIMER, ns.remove_timer, node, "timer")
    sim.run(0.1)
    # expiries at 0, 6, ..., 60 ms (11), then removed
    assert timer.expiries == 11 and "timer" not in node.timers
    assert samples == pytest.approx([0.006 * k for k in range(11)])
    assert [o - s for s, o in zip(samples, outputs)] == pytest.approx([0.002] * 11)


def test_trigger_and_network_handlers():
    sim = ns.Simulation()
    net = ns.ConstantDelayNetwork(sim, "net", 0.003)
    src, dst = ns.Node(sim, "src"), ns.Node(sim, "dst")
    got = []
    rx = dst.add_task(ns.Handler("rx", lambda j: got.append((j.now, j.message.payload))))
    dst.attach_network_handler("in", rx)
    ext = dst.add_task(ns.Handler("ext", lambda j: got.append((j.now, j.message))))
    dst.attach_trigger_handler("button", ext)
    sim.call_at(0.001, ns.Phase.RELEASE, net.send, src, dst, "in", "hello")
    sim.call_at(0.002, ns.Phase.TIMER, dst.external_trigger, "button", 7)
    sim.run(0.01)
    assert got == [(pytest.approx(0.002), 7), (pytest.approx(0.004), "hello")]
    with pytest.raises(ValueError, match="is not one of its tasks"):
        src.attach_trigger_handler("x", rx)


def test_timer_phase_is_after_deliveries_and_before_releases():
    sim = ns.Simulation()
    net = ns.ConstantDelayNetwork(sim, "net", 0.01)
    a, b = ns.Node(sim, "a"), ns.Node(sim, "b")
    hdl = b.add_task(ns.Handler("h", lambda j: None))
    b.add_task(ns.PeriodicTask("p", lambda j: None, period_s=0.01))
    ns.create_periodic_timer(b, "tick", 0.01, hdl)
    sim.call_at(0.0, ns.Phase.RELEASE, net.send, a, b, "in", 1)
    sim.run(0.015)
    at = [(r.kind, r.source) for r in sim.trace if r.time_s == pytest.approx(0.01)
          and r.kind in ("delivered", "timer", "release")]
    assert at == [("delivered", "net/net"), ("timer", "b/tick"), ("release", "b/h"),
                  ("release", "b/p")]


def test_deadline_overrun_handler_kills_the_late_job():
    """threeservos mode 3: C = 15 ms, T = D = 10 ms, and a deadline handler
    that kills the late job: every job is killed at its deadline, the next one
    starts then, none finishes."""
    sim = ns.Simulation()
    node = ns.Node(sim, "cpu", scheduler="edf")
    t = node.add_task(ns.PeriodicTask("t", ns.Segment(None, 0.015), period_s=0.010))
    kills = []

    def dl_miss(job):
        kills.append(job.now)
        job.message.kill()

    t.deadline_handler = node.add_task(ns.Handler("dl", dl_miss))
    sim.run(0.0995)
    assert kills == pytest.approx([0.01 * k for k in range(1, 10)])
    assert t.stats.killed == 9 and t.stats.finished == 0 and t.stats.deadline_misses == 9
    starts = [r.time_s for r in sim.trace.of_kind("start") if r.source == "cpu/t"]
    assert starts == pytest.approx([0.01 * k for k in range(10)])


def test_wcet_overrun_handler_fires_when_the_budget_is_used():
    """Budget 3 ms, 5 ms of work, preempted for 2 ms at 1 ms: the budget is used
    up at 3 + 2 = 5 ms; the handler kills the job then (no finish)."""
    sim = ns.Simulation()
    node = ns.Node(sim, "cpu")
    t = node.add_task(ns.PeriodicTask("t", ns.Segment(None, 0.005), period_s=1.0,
                                      priority=2, wcet_s=0.003))
    node.add_task(ns.PeriodicTask("hp", ns.Segment(None, 0.002), period_s=1.0,
                                  offset_s=0.001, priority=1))
    fired = []

    def overrun(job):
        fired.append((job.now, job.message.exec_s))
        job.message.kill()

    t.wcet_handler = node.add_task(ns.Handler("wcet", overrun))
    sim.run(0.5)
    assert fired == [(pytest.approx(0.005), pytest.approx(0.003))]
    assert t.stats.wcet_overruns == 1 and t.stats.killed == 1 and t.stats.finished == 0
    # exactly the budget is not an overrun
    sim = ns.Simulation()
    node = ns.Node(sim, "cpu")
    t = node.add_task(ns.PeriodicTask("t", [ns.Segment(None, 0.001), ns.Segment(None, 0.002)],
                                      period_s=1.0, wcet_s=0.003))
    sim.run(0.5)
    assert t.stats.wcet_overruns == 0 and t.stats.finished == 1
