"""Broadcast sends (TrueTime's destination 0) on every network, network
priorities from the node number (TrueTime's default) and non-preemptible
tasks (ttNonPreemptible)."""
import pytest

import netsim as ns


def _nodes(sim, n):
    return [ns.Node(sim, f"n{i + 1}") for i in range(n)]


@pytest.mark.parametrize("make", [
    lambda sim: ns.IdealNetwork(sim, "net"),
    lambda sim: ns.ConstantDelayNetwork(sim, "net", 0.001),
    lambda sim: ns.CANBus(sim, "net", rate_bps=1e6),
    lambda sim: ns.TDMABus(sim, "net", rate_bps=1e6, slot_s=0.001,
                           schedule=["n1", "n2", "n3", "n4"]),
])
def test_a_broadcast_reaches_every_other_node_with_the_port(make):
    sim = ns.Simulation()
    net = make(sim)
    nodes = _nodes(sim, 4)
    got = {}
    for node in nodes[1:3]:        # n2 and n3 listen on "hello"; n4 does not
        node.add_task(ns.EventTask("rx", lambda job: got.setdefault(job.node.name,
                                                                    job.message.payload),
                                   triggers=["hello"]))
    nodes[0].mailbox("hello")       # the sender's own port gets nothing
    for dst in (ns.BROADCAST, 0):
        sim.call_at(0.0, ns.Phase.RELEASE, net.send, nodes[0], dst, "hello", dst, 8)
    sim.run(0.1)
    assert got == {"n2": "*", "n3": "*"}
    # one transmission each, received by each of the 2 listening nodes
    assert net.stats.sent == 2 and net.stats.delivered == 4
    assert "hello" not in nodes[3].mailboxes


def test_node_numbers_are_the_default_can_priority():
    """Three frames queued at 0 by nodes 3, 1, 2: without priorities they go
    by node number, 1 then 2 then 3, each 100 bits at 100 kbit/s = 1 ms."""
    sim = ns.Simulation()
    bus = ns.CANBus(sim, "can", rate_bps=100_000, overhead_bits=0, min_frame_bits=0)
    nodes = _nodes(sim, 3)
    sink = ns.Node(sim, "sink")
    assert [n.number for n in nodes + [sink]] == [1, 2, 3, 4]
    for i in (2, 0, 1):
        sim.call_at(0.0, ns.Phase.RELEASE, bus.send, nodes[i], sink, "p", i, 100)
    sim.run(0.01)
    done = [(r.data["src"], r.time_s) for r in sim.trace.of_kind("delivered")]
    assert done == [("n1", pytest.approx(0.001)), ("n2", pytest.approx(0.002)),
                    ("n3", pytest.approx(0.003))]
    # an explicit priority still wins over the default
    sim = ns.Simulation()
    bus = ns.CANBus(sim, "can", rate_bps=100_000, overhead_bits=0, min_frame_bits=0)
    a, b = _nodes(sim, 2)
    sim.call_at(0.0, ns.Phase.RELEASE, bus.send, a, b, "p", None, 100)
    sim.call_at(0.0, ns.Phase.RELEASE, bus.send, b, a, "p", None, 100, 0)
    sim.run(0.01)
    assert [r.data["src"] for r in sim.trace.of_kind("delivered")] == ["n2", "n1"]


def test_a_non_preemptible_job_keeps_the_cpu():
    """low (C 3 ms, from 0) non-preemptible; high (C 1 ms, from 1 ms) waits
    for it: responds at 4 ms, 3 ms after release; preemptible, 1 ms."""
    for preemptible, response_s in ((True, 0.001), (False, 0.003)):
        sim = ns.Simulation()
        node = ns.Node(sim, "cpu")
        low = node.add_task(ns.PeriodicTask("low", ns.Segment(None, 0.003), period_s=1.0,
                                            priority=2))
        low.preemptible = preemptible
        high = node.add_task(ns.PeriodicTask("high", ns.Segment(None, 0.001), period_s=1.0,
                                             offset_s=0.001, priority=1))
        sim.run(0.01)
        assert high.stats.response_times_s == [pytest.approx(response_s)]
        assert low.stats.response_times_s == [pytest.approx(0.004 if preemptible else 0.003)]
