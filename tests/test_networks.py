"""Network models: delay statistics, reordering, loss, CAN and TDMA timing."""
from pathlib import Path

import numpy as np
import pytest
from scipy import integrate, stats

import netsim as ns

DATA = Path(__file__).resolve().parents[1] / "experiments" / "data"


def stream(sim, net, n, period_s=0.1, **send):
    """Send n packets from node a to node b every period_s."""
    a = ns.Node(sim, "a")
    b = ns.Node(sim, "b")
    sim.every(period_s, ns.Phase.RELEASE, lambda k: net.send(a, b, "in", k, **send),
              until_s=(n - 1) * period_s + 1e-9)
    return a, b


def arrivals(sim):
    recs = sim.trace.of_kind("delivered")
    seq = np.array([r.data["seq"] for r in recs])
    delay = np.array([r.data["delay_s"] for r in recs])
    return seq, delay


@pytest.fixture(scope="module")
def gaussian_run():
    n = 100_000
    sim = ns.Simulation(seed=11)
    net = ns.GaussianDelayNetwork(sim, "uwb", 0.2062, 0.0414)  # the thesis's 206.2 / 41.4 ms
    a, b = stream(sim, net, n)
    b.mailbox("in", drop_stale=True)
    sim.run(n * 0.1 + 2.0)
    return sim, net, b, n


def test_gaussian_delay_statistics(gaussian_run):
    sim, net, _, n = gaussian_run
    seq, delay = arrivals(sim)
    assert len(delay) == n == net.stats.delivered
    assert abs(delay.mean() - 0.2062) < 0.01 * 0.2062
    assert abs(delay.std(ddof=1) - 0.0414) < 0.01 * 0.0414
    assert delay.min() >= 0.0


def _truncnorm(mean, std, low):
    return stats.truncnorm((low - mean) / std, np.inf, loc=mean, scale=std)


def test_gaussian_out_of_order_fraction_matches_analysis(gaussian_run):
    """Packets of a 10 Hz stream: (a) packet k overtakes k-1 with probability
    P(D_{k-1} - D_k > h); (b) packet k arrives after some later packet (and is
    stale) with probability 1 - int f(d) prod_j P(D > d - j h) dd."""
    sim, net, b, n = gaussian_run
    h = 0.1
    D = _truncnorm(0.2062, 0.0414, 0.0)
    lo, hi = D.ppf(1e-12), D.ppf(1 - 1e-12)
    p_adjacent = integrate.quad(lambda d: D.pdf(d) * D.sf(d + h), lo, hi, limit=200)[0]
    p_fresh = integrate.quad(lambda d: D.pdf(d) * np.prod([D.sf(d - j * h) for j in range(1, 8)]),
                             lo, hi, limit=200)[0]
    p_stale = 1 - p_fresh
    # closed form of (a) without truncation, as a cross-check of the integral
    assert p_adjacent == pytest.approx(stats.norm.sf(h / (0.0414 * np.sqrt(2))), rel=1e-4)

    sent = {r.data["seq"]: r.time_s for r in sim.trace.of_kind("sent")}
    arrival = np.empty(n)
    for r in sim.trace.of_kind("delivered"):
        arrival[r.data["seq"] - 1] = r.time_s
    overtaken = np.mean(arrival[1:] < arrival[:-1])
    se_a = np.sqrt(p_adjacent * (1 - p_adjacent) / (n - 1))
    assert abs(overtaken - p_adjacent) < 3 * se_a, (overtaken, p_adjacent, se_a)

    stale = b.mailbox("in").rejected_stale / n
    se_b = np.sqrt(p_stale * (1 - p_stale) / n)
    assert abs(stale - p_stale) < 3 * se_b, (stale, p_stale, se_b)
    assert len(sim.trace.of_kind("stale")) == b.mailbox("in").rejected_stale
    assert len(sent) == n


def test_table_3_1_csv_and_empirical_network():
    path = DATA / "uwb_delay_table_3_1.csv"
    printed = ns.networks.read_csv_column(path, "delay_printed")
    assert len(printed) == 50 and min(printed) == 11 and max(printed) == 30
    delay = ns.EmpiricalDelay.from_csv(path, "delay_printed", scale_s=0.010)
    values = np.array(delay.values_s)
    assert values.mean() == pytest.approx(0.2072, abs=1e-12)
    assert values.std(ddof=1) == pytest.approx(0.04257, abs=1e-5)
    assert np.allclose(ns.networks.read_csv_column(path, "delay_ms"), np.array(printed) * 10)

    sim = ns.Simulation(seed=5)
    net = ns.make_network(sim, "uwb", "empirical", file=str(path), column="delay_ms",
                          scale_s=1e-3)
    stream(sim, net, 20_000)
    sim.run(20_000 * 0.1 + 1)
    _, d = arrivals(sim)
    assert set(np.round(d, 9)) <= set(np.round(values, 9))
    se = values.std() / np.sqrt(len(d))
    assert abs(d.mean() - values.mean()) < 4 * se


def test_bernoulli_loss_rate_and_combination_with_delay():
    sim = ns.Simulation(seed=2)
    net = ns.ConstantDelayNetwork(sim, "lossy", 0.05, loss={"model": "bernoulli", "p": 0.2})
    stream(sim, net, 20_000)
    sim.run(2001)
    lost = net.stats.dropped / net.stats.sent
    assert abs(lost - 0.2) < 3 * np.sqrt(0.2 * 0.8 / 20_000)
    _, d = arrivals(sim)
    assert np.allclose(d, 0.05)


def test_gilbert_elliott_loss_is_bursty_with_stationary_rate():
    ge = ns.GilbertElliottLoss(p_good_bad=0.02, p_bad_good=0.2, loss_good=0.0, loss_bad=0.8)
    sim = ns.Simulation(seed=4)
    net = ns.IdealNetwork(sim, "ge", loss=ge)
    n = 50_000
    stream(sim, net, n)
    sim.run(n * 0.1 + 1)
    lost_seq = {r.data["seq"] for r in sim.trace.of_kind("dropped")}
    lost = np.array([s in lost_seq for s in range(1, n + 1)])
    p = ge.stationary_loss
    assert p == pytest.approx(0.02 * 0.8 / 0.22)
    assert abs(lost.mean() - p) < 0.1 * p
    # burstiness: P(loss | previous lost) far above the marginal rate
    cond = lost[1:][lost[:-1]].mean()
    assert cond > 3 * p


def test_can_arbitration_by_priority_and_frame_times():
    sim = ns.Simulation()
    bus = ns.CANBus(sim, "can", rate_bps=100_000, overhead_bits=47, min_frame_bits=47)
    nodes = {n: ns.Node(sim, n) for n in ("n1", "n2", "n3", "rx")}
    # three frames queued at the same instant by different nodes
    for name, prio, bits in (("n1", 5, 64), ("n2", 1, 8), ("n3", 3, 0)):
        sim.call_at(0.0, ns.Phase.RELEASE, bus.send, nodes[name], "rx", "in", name, bits, prio)
    # an urgent frame queued while the first is on the bus waits (no preemption)
    sim.call_at(0.0002, ns.Phase.RELEASE, bus.send, nodes["n1"], "rx", "in", "urgent", 16, 0)
    sim.run(1.0)
    starts = sim.trace.of_kind("tx_start")
    order = [r.data["src"] for r in starts]
    prios = [{1: 1, 2: 2, 3: 3, 4: 4}[r.data["seq"]] for r in starts]
    assert prios == [2, 4, 3, 1]  # seq numbers: n2 (prio 1), urgent (0), n3 (3), n1 (5)
    assert order == ["n2", "n1", "n3", "n1"]
    durations = [r.data["duration_s"] for r in starts]
    assert durations == pytest.approx([(8 + 47) / 1e5, (16 + 47) / 1e5, 47 / 1e5, (64 + 47) / 1e5])
    # back to back: each starts when the previous ends
    t = [r.time_s for r in starts]
    assert np.allclose(np.diff(t), durations[:-1])
    delivered = {r.data["seq"]: r.data["delay_s"] for r in sim.trace.of_kind("delivered")}
    assert delivered[2] == pytest.approx(55e-5)
    assert delivered[1] == pytest.approx(sum(durations))


def test_tdma_frames_leave_only_in_their_slots():
    sim = ns.Simulation(seed=8)
    slot = 0.001
    schedule = ["a", "b", "a", "c"]
    bus = ns.TDMABus(sim, "tdma", rate_bps=100_000, slot_s=slot, schedule=schedule)
    nodes = {n: ns.Node(sim, n) for n in ("a", "b", "c", "rx")}
    rng = np.random.default_rng(0)
    for _ in range(3000):
        src = str(rng.choice(["a", "b", "c"]))
        t = float(rng.uniform(0, 1.0))
        bits = int(rng.integers(10, 100))
        sim.call_at(t, ns.Phase.RELEASE, bus.send, nodes[src], "rx", "in", None, bits)
    sim.run(100.0)
    starts = sim.trace.of_kind("tx_start")
    assert len(starts) == 3000 == bus.stats.delivered
    cycle = slot * len(schedule)
    for r in starts:
        t0, dur = r.time_s, r.data["duration_s"]
        k = int(np.floor((t0 + 1e-12) / slot))
        slot_start = k * slot
        assert schedule[k % len(schedule)] == r.data["src"]
        assert t0 >= slot_start - 1e-12 and t0 + dur <= slot_start + slot + 1e-12
    # the medium carries one frame at a time
    ends = sorted((r.time_s, r.time_s + r.data["duration_s"]) for r in starts)
    assert all(e0 <= s1 + 1e-12 for (_, e0), (s1, _) in zip(ends, ends[1:]))
    assert cycle == pytest.approx(0.004)
    with pytest.raises(ValueError, match="does not fit"):
        bus.send(nodes["a"], "rx", "in", None, 200)


def test_unknown_network_name_is_a_clear_error():
    sim = ns.Simulation()
    with pytest.raises(KeyError, match="unknown network 'wifi'; known: can, constant"):
        ns.make_network(sim, "x", "wifi")


def test_tdma_frame_that_does_not_fit_the_rest_of_its_slot_waits():
    sim = ns.Simulation()
    bus = ns.TDMABus(sim, "tdma", rate_bps=100_000, slot_s=0.001, schedule=["a", "b"])
    a, _, _ = ns.Node(sim, "a"), ns.Node(sim, "b"), ns.Node(sim, "rx")
    # 80 bits = 0.8 ms: queued 0.3 ms into a's slot, it waits for a's next slot (2 ms)
    sim.call_at(0.0003, ns.Phase.RELEASE, bus.send, a, "rx", "in", None, 80)
    # 20 bits = 0.2 ms queued at 2.5 ms: fits at once
    sim.call_at(0.0025, ns.Phase.RELEASE, bus.send, a, "rx", "in", None, 20)
    sim.run(0.01)
    starts = [r.time_s for r in sim.trace.of_kind("tx_start")]
    assert starts == pytest.approx([0.002, 0.0028])
    delivered = [r.time_s for r in sim.trace.of_kind("delivered")]
    assert delivered == pytest.approx([0.0028, 0.003])


def test_actuator_ignores_stale_inputs():
    sim = ns.Simulation()
    plant = ns.LTIPlant(sim, "p", [[0.0]], [[1.0]], x0=[0.0])
    act_node = ns.Node(sim, "act")
    ctrl = ns.Node(sim, "ctrl")
    act = ns.Actuator(act_node, plant)
    net = ns.DelayNetwork(sim, "net", ns.ConstantDelay(0.0))
    # the input sent first arrives last: a reordering network, by hand
    first = ns.Packet(1, "net", "ctrl", "act", "u", [1.0], send_time_s=0.0)
    second = ns.Packet(2, "net", "ctrl", "act", "u", [2.0], send_time_s=0.1)
    sim.call_at(0.2, ns.Phase.DELIVER, net.deliver, second)
    sim.call_at(0.3, ns.Phase.DELIVER, net.deliver, first)
    sim.run(1.0)
    assert act.applied == 1
    assert plant.u.tolist() == [2.0]
    assert act_node.mailbox("u").rejected_stale == 1
    assert ctrl.name == "ctrl"
