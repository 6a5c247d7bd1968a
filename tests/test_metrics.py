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


def test_overshoot_beyond_sees_a_swing_from_the_target():
    """A signal that starts at its target and swings out to 30 then -12 has a
    far-side overshoot of 0 by definition; beyond a band of 10 it overshoots by
    30 - 10 = 20 (either side counts). From away, it is the far-side excursion
    in the signal's units: the second-order formula times the initial error."""
    t = np.linspace(0, 10, 10_001)
    y = 30.0 * np.sin(np.pi * t / 5) * (t <= 5) - 12.0 * np.sin(np.pi * (t - 5) / 5) * (t > 5)
    assert metrics.overshoot(y) == 0.0                      # the old definition: blind
    assert metrics.overshoot_beyond(y, band=10.0) == pytest.approx(20.0, abs=1e-9)
    assert metrics.overshoot_beyond(y, band=40.0) == 0.0    # stays within the band
    assert metrics.overshoot_beyond(-y, band=10.0) == pytest.approx(20.0, abs=1e-9)
    zeta, wn = 0.3, 2.0
    t = np.linspace(0, 30, 300_001)
    e = 120.0 * second_order_step(zeta, wn, t)
    expected = 120.0 * math.exp(-math.pi * zeta / math.sqrt(1 - zeta ** 2))
    assert metrics.overshoot_beyond(e, band=5.0) == pytest.approx(expected, rel=1e-6)
    with pytest.raises(ValueError):
        metrics.overshoot_beyond(e, band=-1.0)


def test_bound_exceedance_counts_samples_beyond_and_the_largest_value():
    v = np.array([[10.0, -20.0], [85.0, 0.0], [-90.0, 81.0], [0.0, -79.0]])
    assert metrics.bound_exceedance(v, 80.0) == {"samples": 4, "count": 2, "worst": 90.0}
    assert metrics.bound_exceedance(v, [100.0, 80.0]) == {"samples": 4, "count": 1,
                                                          "worst": 90.0}
    assert metrics.bound_exceedance(np.zeros((0, 2)), 1.0)["count"] == 0


class _Integrator(ns.Plant):
    """x' = u with u = 1 from x(0) = 0: x(t) = t."""

    def __init__(self, sim):
        super().__init__(sim, "i", [0.0], n_inputs=1, u0=[1.0])

    def flow(self, t0, x0, u, dt):
        return x0 + u * dt


def test_state_history_keeps_the_truth_where_sensors_sampled_and_never_integrates():
    """dx/dt = 1 from 0: a sensor sampling every 0.1 s from 0.05 s and the state
    traced every 0.2 s; the history holds x = t at both grids, nothing
    elsewhere, and a record at an instant where the plant was not read (a
    sample of another plant) stores nothing rather than integrating it."""
    from netsim.plants.monitor import StateHistory

    sim = ns.Simulation(seed=0)
    plant = _Integrator(sim)
    node = ns.Node(sim, "n")
    ns.Sensor(node, plant, node, period_s=0.1, offset_s=0.05)
    ns.record_states(plant, 0.2)
    history = StateHistory(plant)
    sim.call_at(0.33, ns.Phase.RELEASE, lambda: sim.record("sample", "other/sensor", y=[0.0]))
    sim.run(1.0)
    for t_s in (0.05, 0.15, 0.95, 0.0, 0.2, 0.8):
        assert history.at(t_s) == pytest.approx([t_s], abs=1e-12)
    assert history.at(0.33) is None and history.at(0.1) is None
    assert len(history) == 10 + 5


def test_state_history_derives_only_the_instants_asked_for_once_each():
    """With ``derive``, the history keeps the plant's state at each capture
    and derives what ``at`` answers when an instant is first asked for:
    never for an instant nobody asks about, once for one asked twice."""
    from netsim.plants.monitor import StateHistory

    sim = ns.Simulation(seed=0)
    plant = _Integrator(sim)
    ns.record_states(plant, 0.1)
    derived = []

    def derive(x):
        derived.append(float(x[0]))
        return 2 * x

    history = StateHistory(plant, derive=derive)
    sim.run(1.0)
    assert len(history) == 10 and derived == []         # kept at 0.0 ... 0.9, none derived
    assert history.at(0.3) == pytest.approx([0.6], abs=1e-12)
    assert history.at(0.3) == pytest.approx([0.6], abs=1e-12)
    assert history.at(0.7) == pytest.approx([1.4], abs=1e-12)
    assert history.at(0.35) is None
    assert derived == pytest.approx([0.3, 0.7], abs=1e-12)


def test_a_run_keeps_no_trace_record_and_its_metrics_do_not_change(tmp_path):
    """The runner keeps no record of a DPC run in memory (they stream to the
    log): its metrics equal those of the same run with every record kept."""
    import json
    from pathlib import Path

    from netsim.core.trace import Trace
    from netsim.experiments.runner import run_experiment

    file = Path(__file__).resolve().parents[1] / "experiments/thesis/6_4_robust_dpc_replica.yaml"
    traces = []
    original = Trace.retain

    def spy(self, keep):
        traces.append(self)
        original(self, keep)

    over = {("duration_s",): 6.0, ("outputs", "figures"): False}
    Trace.retain = spy
    try:
        kept_none = run_experiment(file, tmp_path / "a", 0, over, progress=False)
        Trace.retain = lambda self, keep: original(self, None)   # keep everything
        kept_all = run_experiment(file, tmp_path / "b", 0, over, progress=False)
    finally:
        Trace.retain = original
    assert len(traces[0].records) == 0 and traces[0].count("start") > 0
    def deterministic(m):   # without the wall-clock fields (run times, QP times)
        if isinstance(m, dict):
            return {k: deterministic(v) for k, v in m.items()
                    if k not in ("run", "qp_time", "time")}
        return m

    kept_none, kept_all = deterministic(kept_none), deterministic(kept_all)
    assert json.dumps(kept_none, sort_keys=True, default=str) == \
        json.dumps(kept_all, sort_keys=True, default=str)
    assert (tmp_path / "a" / "run.mcap").read_bytes() == (tmp_path / "b" / "run.mcap").read_bytes()


def test_a_listener_gets_only_its_kinds_in_subscription_order():
    from netsim.core.trace import Trace

    trace, got = Trace(), []
    trace.subscribe(lambda r: got.append(("all", r.kind)))
    trace.subscribe(lambda r: got.append(("qp", r.kind)), ["qp"])
    trace.record(0.0, "sample", "s", {})
    trace.subscribe(lambda r: got.append(("sample", r.kind)), {"sample"})   # after a record
    trace.record(0.1, "qp", "c", {})
    trace.record(0.2, "sample", "s", {})
    assert got == [("all", "sample"), ("all", "qp"), ("qp", "qp"), ("all", "sample"),
                   ("sample", "sample")]


def _two_networks_into_b(keep_stale: bool):
    """a sends every 50 ms to b's ports in1 (ideal network) and in2 (Gaussian
    200 +- 100 ms), registers that reject stale packets; run 52 s."""
    sim = ns.Simulation(seed=3)
    if not keep_stale:
        sim.trace.retain({"sent": None, "delivered": None})     # no stale records kept
    ideal = ns.IdealNetwork(sim, "ideal")
    gauss = ns.GaussianDelayNetwork(sim, "gauss", mean_s=0.2, std_s=0.1)
    a, b = ns.Node(sim, "a"), ns.Node(sim, "b")
    b.mailbox("in1", ns.Register, drop_stale=True)
    b.mailbox("in2", ns.Register, drop_stale=True)
    sim.every(0.05, ns.Phase.RELEASE, lambda k: (ideal.send(a, b, "in1", k),
                                                 gauss.send(a, b, "in2", k)), until_s=49.99)
    sim.run(52)
    return sim, ideal, gauss, b


def test_stale_packets_are_counted_per_network():
    """Node a sends to two ports of b, each a register that rejects stale
    packets: over an ideal network (in order: never stale) and over a
    Gaussian one whose delays (200 +- 100 ms, packets 50 ms apart) reorder
    many. Each network's ``stale`` is its own: 0 for the ideal one, every
    stale record for the other. (Before, each network counted the stale
    packets of all of them: the ideal one showed the Gaussian one's.) The
    counts come from the mailboxes, so a trace that keeps no stale record
    gives the same."""
    sim, ideal, gauss, b = _two_networks_into_b(keep_stale=False)
    rejected = b.mailbox("in2").rejected_stale
    assert b.mailbox("in1").rejected_stale == 0 and rejected > 100     # 1000 sent
    assert sim.trace.count("stale") == rejected
    assert metrics.network_packet_stats(sim.trace, ideal)["stale"] == 0
    assert metrics.network_packet_stats(sim.trace, gauss)["stale"] == rejected
    # from records (a trace that keeps them), by the network each names
    sim, *_ = _two_networks_into_b(keep_stale=True)
    assert metrics.packet_stats(sim.trace, "ideal")["stale"] == 0
    assert metrics.packet_stats(sim.trace, "gauss")["stale"] == rejected
    assert metrics.packet_stats(sim.trace)["stale"] == rejected
