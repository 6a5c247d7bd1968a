"""Synchronisation: monitors with priority inheritance, events (free and of a
monitor), semaphores, blocking and failing mailbox operations."""
import pytest

import netsim as ns


def inversion_set(lock):
    """L (priority 3) computes 1 ms, enters at 1 ms and holds the lock 4 ms;
    H (priority 1, released at 1 ms) needs it for 1 ms; M (priority 2,
    released at 2 ms) computes 6 ms without it. ``lock(node)`` gives
    (acquire(job), release(job))."""
    sim = ns.Simulation()
    node = ns.Node(sim, "cpu")
    acquire, release = lock(node)

    def critical(pre_s, cs_s):
        segs = [ns.Segment(None, pre_s)] if pre_s else []
        return segs + [ns.Segment(acquire), ns.Segment(None, cs_s), ns.Segment(release)]

    low = node.add_task(ns.PeriodicTask("L", critical(0.001, 0.004), period_s=1.0, priority=3))
    high = node.add_task(ns.PeriodicTask("H", critical(0.0, 0.001), period_s=1.0, priority=1,
                                         offset_s=0.001))
    mid = node.add_task(ns.PeriodicTask("M", ns.Segment(None, 0.006), period_s=1.0, priority=2,
                                        offset_s=0.002))
    sim.run(0.5)
    return low, high, mid


def test_priority_inheritance_bounds_the_blocking_to_the_critical_section():
    def monitor(node):
        m = ns.Monitor(node, "mutex")
        return m.enter, m.exit

    low, high, mid = inversion_set(monitor)
    # H released at 1 ms, blocked until L leaves at 5 ms, runs 5-6: R_H = 5 ms,
    # blocking 4 ms = L's critical section = the analysis' B_H
    b_h = ns.pip_blocking([{"mutex": 0.001}, {}, {"mutex": 0.004}])
    assert b_h == pytest.approx([0.004, 0.004, 0.0])
    assert high.stats.response_times_s == [pytest.approx(0.005)]
    assert high.stats.response_times_s[0] - 0.001 == pytest.approx(b_h[0])
    assert high.stats.response_times_s[0] == pytest.approx(
        ns.response_time_analysis([0.001], [1.0], blocking_s=b_h[:1])[0])
    # M waits for L (inheriting H's priority) and H: 2 -> 12 ms
    assert mid.stats.response_times_s == [pytest.approx(0.010)]


def test_without_inheritance_the_medium_task_prolongs_the_inversion():
    def binary_semaphore(node):
        s = ns.Semaphore(node, "mutex", value=1, max_value=1)
        return s.take, lambda job: s.give()

    low, high, mid = inversion_set(binary_semaphore)
    # H blocks at 1 ms; L runs 1-2; M preempts L 2-8; L finishes its section
    # 8-11; H runs 11-12: R_H = 11 ms, blocked 10 ms = L's 4 + M's 6
    assert high.stats.response_times_s == [pytest.approx(0.011)]
    assert mid.stats.response_times_s == [pytest.approx(0.006)]
    assert low.stats.response_times_s == [pytest.approx(0.012)]


def test_monitor_event_wait_and_notify_all():
    """A consumer waits on a condition inside the monitor until a producer
    (every 10 ms) sets it: the wait releases the monitor, the notification
    hands it back."""
    sim = ns.Simulation()
    node = ns.Node(sim, "cpu")
    mon = ns.Monitor(node, "m")
    ready = ns.Event(node, "ready", mon)
    shared = {"items": 0}
    got = []

    def check(job):
        if shared["items"] == 0:
            ready.wait(job)
            job.set_next_segment(1)          # check again after the notification
        else:
            shared["items"] -= 1
            got.append(job.now)

    node.add_task(ns.EventTask("consumer", [ns.Segment(mon.enter), ns.Segment(check, 0.001),
                                            ns.Segment(mon.exit),
                                            ns.Segment(lambda j: j.set_next_segment(0))],
                               priority=1))

    def produce(job):
        shared["items"] += 1
        ready.notify_all()

    node.add_task(ns.PeriodicTask("producer", [ns.Segment(mon.enter), ns.Segment(produce, 0.002),
                                               ns.Segment(mon.exit)],
                                  period_s=0.010, offset_s=0.003, priority=2))
    sim.call_at(0.0, ns.Phase.RELEASE, node.tasks["consumer"].trigger)
    sim.run(0.035)
    # the producer enters at 3, 13, 23, 33 ms, notifies at once and holds the monitor
    # for its 2 ms; the consumer gets it back at 5 ms, first runs the 1 ms left of
    # the segment it waited in, then checks again and takes the item at 6 ms
    assert got == pytest.approx([0.006, 0.016, 0.026])


def test_free_event_notified_by_a_network_handler():
    """TrueTime's ttGetMsg pattern: a handler notifies a free event on each
    message, a task waiting on it reads the message 1 ms later."""
    sim = ns.Simulation()
    net = ns.ConstantDelayNetwork(sim, "net", 0.002)
    src, dst = ns.Node(sim, "src"), ns.Node(sim, "dst")
    event = ns.Event(dst, "message")
    read = []
    rx = dst.add_task(ns.Handler("rx", lambda j: event.notify_all()))
    dst.attach_network_handler("in", rx)
    reader = dst.add_task(ns.EventTask("reader", [
        ns.Segment(event.wait), ns.Segment(None, 0.001),
        ns.Segment(lambda j: read.append((j.now, dst.mailbox("in").latest.payload))),
        ns.Segment(lambda j: j.set_next_segment(0))]))
    sim.call_at(0.0, ns.Phase.RELEASE, reader.trigger)
    src.add_task(ns.PeriodicTask("tx", lambda j: net.send(j.node, dst, "in", j.index),
                                 period_s=0.010))
    sim.run(0.03)
    assert read == [(pytest.approx(0.003), 0), (pytest.approx(0.013), 1),
                    (pytest.approx(0.023), 2)]


def test_semaphore_counts_and_wakes_first_come_first_served():
    sim = ns.Simulation()
    node = ns.Node(sim, "cpu")
    sem = ns.Semaphore(node, "s", value=0)
    order = []
    for name, prio in (("a", 2), ("b", 1)):
        node.add_task(ns.PeriodicTask(name, [ns.Segment(sem.take),
                                             ns.Segment(lambda j: order.append(j.task.name))],
                                      period_s=1.0, priority=prio,
                                      offset_s=0.0 if name == "a" else 0.001))
    sim.call_at(0.005, ns.Phase.RELEASE, sem.give)
    sim.call_at(0.006, ns.Phase.RELEASE, sem.give)
    sim.call_at(0.007, ns.Phase.RELEASE, sem.give)
    sim.run(0.5)
    # a waited first (FIFO, though b is more urgent); the third give leaves 1
    assert order == ["a", "b"] and sem.value == 1
    binary = ns.Semaphore(node, "bin", value=1, max_value=1)
    binary.give()
    assert binary.value == 1


def test_mailbox_try_post_fails_when_full_and_blocking_operations_wait():
    sim = ns.Simulation()
    node = ns.Node(sim, "cpu")
    box = node.mailbox("box", ns.Fifo, capacity=2)
    assert box.try_post(1) and box.try_post(2)
    assert not box.try_post(3) and box.refused == 1 and list(box.take()) == [1, 2]
    fetched, posted = [], []

    def fetch(job):
        box.fetch_wait(job)

    consumer = node.add_task(ns.EventTask("consumer", [
        ns.Segment(fetch), ns.Segment(lambda j: fetched.append((j.now, box.retrieve(j))), 0.001),
        ns.Segment(None, 0.004), ns.Segment(lambda j: j.set_next_segment(0))], priority=1))

    def post(job):
        if not box.post_wait(job, job.index):
            posted.append(("blocked", job.index, job.now))

    node.add_task(ns.PeriodicTask("producer", ns.Segment(post), period_s=0.001, priority=0,
                                  until_s=0.0045))
    sim.call_at(0.0, ns.Phase.RELEASE, consumer.trigger)
    sim.run(0.02)
    # the (more urgent) producer posts item 0 at 0, which the consumer fetches at
    # once; the consumer then fetches every 5 ms: items 1, 2 fill the box (capacity
    # 2), the producer's job 3 at 3 ms blocks until the fetch at 5 ms makes room,
    # and job 4 (4 ms) queues behind it, starts at 5 ms when job 3 has posted, and
    # finds the box full again
    assert [f for _, f in fetched] == [0, 1, 2, 3]
    assert [t for t, _ in fetched] == pytest.approx([0.0, 0.005, 0.010, 0.015])
    assert posted == [("blocked", 3, pytest.approx(0.003)), ("blocked", 4, pytest.approx(0.005))]
