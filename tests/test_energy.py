"""Issue 14, energy: a battery per node (TrueTime's battery block) drained by the
CPU's work and by the bits sent and received; an empty battery stops the node.
Expected levels are the configured rates times the work, by hand."""
import pytest

import netsim as ns


def loaded(sim, name, energy_j, exec_s=0.01, send_to=None, net=None, bits=100):
    node = ns.Node(sim, name)
    node.mailbox("in")
    battery = ns.Battery(node, energy_j, cpu_j_per_s=2.0, send_j_per_bit=1e-3,
                         receive_j_per_bit=5e-4)

    def code(job):
        if send_to is not None:
            net.send(node, send_to, "in", job.index, bits)
    node.add_task(ns.PeriodicTask("work", ns.Segment(code, exec_s), period_s=0.1))
    return node, battery


def test_batteries_drain_by_the_energy_per_bit_and_per_cpu_second():
    sim = ns.Simulation()
    net = ns.IdealNetwork(sim, "net")
    rx = ns.Node(sim, "rx")
    rx.mailbox("in")
    rx_battery = ns.Battery(rx, 10.0, cpu_j_per_s=2.0, receive_j_per_bit=5e-4)
    _, battery = loaded(sim, "tx", 10.0, send_to="rx", net=net)
    sim.run(0.45)                       # jobs at 0, 0.1, ..., 0.4: five of 10 ms
    cpu_j = 5 * 0.01 * 2.0              # 0.1 J
    send_j = 5 * 100 * 1e-3             # 0.5 J
    assert battery.level_j == pytest.approx(10.0 - cpu_j - send_j, abs=1e-12)
    assert rx_battery.level_j == pytest.approx(10.0 - 5 * 100 * 5e-4, abs=1e-12)


def test_a_node_whose_battery_runs_out_stops():
    sim = ns.Simulation()
    net = ns.IdealNetwork(sim, "net")
    node, battery = loaded(sim, "n", 0.05)          # 0.02 J a job
    other = ns.Node(sim, "other")
    other.mailbox("in")
    sim.call_at(0.3, ns.Phase.RELEASE, net.send, other, "n", "in", "late", 8)
    sim.run(1.0)
    # two jobs leave 0.01 J: the third (from 0.2 s) runs 0.01 / 2 = 5 ms
    empty = sim.trace.of_kind("battery_empty")
    assert [r.time_s for r in empty] == pytest.approx([0.205])
    assert battery.empty and battery.level_j == 0.0 and not node.alive
    task = node.tasks["work"]
    assert task.stats.released == 3 and len(sim.trace.of_kind("finish")) == 2
    assert [r.data["reason"] for r in sim.trace.of_kind("dropped")] == ["node_stopped"]
    node_sends = ns.IdealNetwork(sim, "after")
    node_sends.send(node, "other", "in", None, 8)
    assert node_sends.stats.dropped == 1 and node_sends.stats.delivered == 0


def test_a_stopped_station_neither_receives_nor_sends_on_a_radio():
    sim = ns.Simulation(seed=2)
    wlan = ns.networks.WLAN(sim, "w", positions={"a": (0, 0), "b": (5, 0)})
    a, b = ns.Node(sim, "a"), ns.Node(sim, "b")
    for n in (a, b):
        n.mailbox("in")
    ns.Battery(b, 1e-3, receive_j_per_bit=1e-5)     # 100 bits empty it
    sim.call_at(0.0, ns.Phase.RELEASE, wlan.send, a, "b", "in", 1, 100)
    sim.call_at(0.1, ns.Phase.RELEASE, wlan.send, a, "b", "in", 2, 100)
    sim.call_at(0.2, ns.Phase.RELEASE, wlan.send, b, "a", "in", 3, 100)
    sim.run(1.0)
    assert [r.data["seq"] for r in sim.trace.of_kind("delivered")] == [1]
    assert not b.alive
    assert len(b.mailbox("in").take()) == 1 and not a.mailbox("in").take()
