"""Seeds: same seed, same trace; another seed, another trace; streams are
independent of which other components exist."""
import numpy as np

import netsim as ns
from netsim.examples import servo_can


def trace_of(seed, interference=True):
    result = servo_can.run(duration_s=0.5, seed=seed, interference=interference)
    return result.sim.trace.records


def test_same_seed_identical_trace_other_seed_different():
    a, b, c = trace_of(7), trace_of(7), trace_of(8)
    assert len(a) > 1000
    assert a == b
    assert a != c


def test_adding_a_component_does_not_change_other_draws():
    def delays(extra):
        sim = ns.Simulation(seed=42)
        net = ns.GaussianDelayNetwork(sim, "uwb", 0.2062, 0.0414)
        if extra:
            other = ns.GaussianDelayNetwork(sim, "other", 0.2062, 0.0414)
            ns.Node(sim, "c")
        a, b = ns.Node(sim, "a"), ns.Node(sim, "b")
        for k in range(200):
            sim.call_at(0.1 * k, ns.Phase.RELEASE, net.send, a, b, "in", k)
            if extra:
                sim.call_at(0.1 * k, ns.Phase.RELEASE, other.send, a, "c", "in", k)
        sim.run(30)
        return [r.data["delay_s"] for r in sim.trace.of_kind("delivered")
                if r.source == "net/uwb"]

    assert delays(False) == delays(True)


def test_streams_are_keyed_and_recorded():
    bank = ns.core.seeding.SeedBank(3)
    x = bank.stream("net/a/delay").random(3)
    y = ns.core.seeding.SeedBank(3).stream("net/a/delay").random(3)
    z = ns.core.seeding.SeedBank(3).stream("net/b/delay").random(3)
    assert np.array_equal(x, y) and not np.array_equal(x, z)
    assert bank.keys == ["net/a/delay"]
