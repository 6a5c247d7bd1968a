"""Run metrics against closed forms."""
import math

import numpy as np
import pytest

import netsim as ns
from netsim.experiments import metrics


def second_order_step(zeta, wn, t):
    """Unit-step error e(t) = y(t) - 1 of wn^2 / (s^2 + 2 zeta wn s + wn^2), from e(0) = -1."""
    wd = wn * math.sqrt(1 - zeta ** 2)
    phi = math.acos(zeta)
    return -np.exp(-zeta * wn * t) * np.sin(wd * t + phi) / math.sqrt(1 - zeta ** 2)


def test_overshoot_and_settling_match_the_second_order_formulas():
    zeta, wn = 0.3, 2.0
    t = np.linspace(0, 30, 300_001)
    e = second_order_step(zeta, wn, t)
    expected = math.exp(-math.pi * zeta / math.sqrt(1 - zeta ** 2))
    assert metrics.overshoot(e) == pytest.approx(expected, rel=1e-6)
    ts = metrics.settling_time(t, e, band=0.02)
    # the envelope bound exp(-zeta wn t)/sqrt(1-zeta^2) = 0.02 is an upper bound
    envelope = -math.log(0.02 * math.sqrt(1 - zeta ** 2)) / (zeta * wn)
    assert 0.7 * envelope < ts <= envelope
    assert np.all(np.abs(e[t >= ts]) <= 0.02 + 1e-12)
    assert np.abs(e[t >= ts - 0.01]).max() > 0.02 - 1e-3


def test_monotone_decay_has_no_overshoot_and_known_iae():
    t = np.linspace(0, 20, 200_001)
    y = 3.0 * np.exp(-t / 2.0)
    assert metrics.overshoot(y) == 0.0
    assert metrics.settling_time(t, y) == pytest.approx(2.0 * math.log(50), abs=1e-3)
    assert metrics.iae(t, y) == pytest.approx(6.0 * (1 - math.exp(-10)), rel=1e-6)
    assert metrics.max_violation(np.array([1.0, -3.0, 2.0]), 2.5) == pytest.approx(0.5)


def test_packet_and_timing_stats_from_a_trace():
    sim = ns.Simulation(seed=1)
    net = ns.ConstantDelayNetwork(sim, "n", 0.05, loss={"model": "bernoulli", "p": 0.5})
    a, b = ns.Node(sim, "a"), ns.Node(sim, "b")
    sim.every(0.1, ns.Phase.RELEASE, lambda k: net.send(a, b, "in", k), until_s=99.95)
    sim.run(101)
    st = metrics.packet_stats(sim.trace, "n")
    assert st["sent"] == 1000 and st["delivered"] + st["dropped"] == 1000
    assert st["delay_mean_ms"] == pytest.approx(50.0) and st["delay_std_ms"] < 1e-9
    ts = metrics.timing_stats([0.001, 0.002, 0.003])
    assert ts["median_ms"] == pytest.approx(2.0) and ts["max_ms"] == pytest.approx(3.0)
