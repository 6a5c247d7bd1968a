"""Issue 14, wireless: range from path loss and the threshold, links that break
as robots drive apart, 802.11 DCF saturation throughput against Bianchi's
model, same seed same trace."""
import math

import numpy as np
import pytest
from scipy.optimize import brentq

import netsim as ns
from netsim.networks import WLAN, FreeSpaceLoss, LogDistanceLoss, PowerLawLoss
from netsim.networks.radio import frame_success_probability


def listening(sim, *names):
    out = {n: ns.Node(sim, n) for n in names}
    for node in out.values():
        node.mailbox("in")
    return out


def test_path_loss_formulas_by_hand():
    assert PowerLawLoss(3.5).loss_db(100.0) == pytest.approx(70.0)          # 10 * 3.5 * 2
    # Friis at 2.4 GHz, 10 m: 20 log10(4 pi 10 2.4e9 / c)
    assert FreeSpaceLoss(2.4e9).loss_db(10.0) == pytest.approx(
        20 * math.log10(4 * math.pi * 10 * 2.4e9 / 299_792_458.0))
    assert LogDistanceLoss(3.0, reference_loss_db=40.0).loss_db(10.0) == pytest.approx(70.0)
    # TrueTime's example: 100 bits, p = 0.1, 5 % coding: 1 - Phi(5 / 3) ~ 0.0478
    snr = brentq(lambda s: 0.5 * math.erfc(math.sqrt(s)) - 0.1, 1e-6, 10)
    assert frame_success_probability(snr, 100, 0.05) == pytest.approx(0.0478, abs=2e-4)


def test_nothing_is_delivered_beyond_the_range():
    """20 dBm, threshold -70 dBm, TrueTime's 1/d^3.5: range 10^(90 / 35) m."""
    rng_m = 10 ** (90 / 35)
    pos = {"tx": (0.0, 0.0), "near": (0.99 * rng_m, 0.0), "far": (0.0, 1.01 * rng_m)}
    sim = ns.Simulation()
    net = WLAN(sim, "w", positions=pos, tx_power_dbm=20, threshold_dbm=-70,
               path_loss={"model": "truetime", "exponent": 3.5}, retry_limit=2)
    assert net.range_m() == pytest.approx(rng_m, rel=1e-9)
    n = listening(sim, "tx", "near", "far")
    for k in range(10):
        sim.call_at(0.01 * k, ns.Phase.RELEASE, net.send, n["tx"], ns.BROADCAST, "in", k, 800)
        sim.call_at(0.2 + 0.01 * k, ns.Phase.RELEASE, net.send, n["tx"], "far", "in", k, 800)
    sim.run(2.0)
    got = [r.data["dst"] for r in sim.trace.of_kind("delivered")]
    assert got == ["near"] * 10
    drops = sim.trace.of_kind("dropped")
    assert len(drops) == 10 and {r.data["reason"] for r in drops} == {"retry_limit"}
    # each unicast to "far" was tried 1 + retry_limit times
    tries = [r for r in sim.trace.of_kind("tx_start") if r.time_s >= 0.2]
    assert len(tries) == 30


def test_two_robots_that_drive_apart_lose_their_link_at_the_predicted_distance():
    """Each drives away at 1 m/s from the origin: 2 t metres apart. With
    free-space loss at 2.4 GHz, 0 dBm and a -80 dBm threshold, the link ends
    at d = c / (4 pi f) * 10^(80 / 20), so at t = d / 2."""
    d_break = 299_792_458.0 / (4 * math.pi * 2.4e9) * 10 ** 4
    t_break = d_break / 2
    sim = ns.Simulation(seed=3)
    pos = {"r1": lambda t: (-t, 0.0), "r2": lambda t: (t, 0.0)}
    net = WLAN(sim, "w", positions=pos, tx_power_dbm=0, threshold_dbm=-80,
               path_loss={"model": "free_space", "frequency_hz": 2.4e9}, retry_limit=0)
    n = listening(sim, "r1", "r2")
    period = 0.05
    sim.every(period, ns.Phase.RELEASE, lambda k: net.send(n["r1"], "r2", "in", k, 400),
              until_s=2 * t_break)
    sim.run(2 * t_break + 1)
    sent = {r.data["seq"]: r.time_s for r in sim.trace.of_kind("sent")}
    ok = [sent[r.data["seq"]] for r in sim.trace.of_kind("delivered")]
    lost = [sent[r.data["seq"]] for r in sim.trace.of_kind("dropped")]
    assert ok and lost and max(ok) < min(lost)
    assert max(ok) <= t_break < min(lost) and min(lost) - max(ok) <= period + 1e-9
    assert t_break == pytest.approx(49.7, abs=0.05)


def test_a_position_read_from_a_plants_state_moves_with_it():
    """A cart on a line at 2 m/s, its x in mm (state [x_mm, v_mm_s, y_mm]) read with
    scale 0.001 from an offset of 1 m; the base at the origin. Free space at
    2.4 GHz, 0 dBm, -80 dBm threshold: the link reaches
    d = c / (4 pi f) 10^(80 / 20) = 99.4 m, so the cart leaves it at
    t = (99.4 - 1) / 2 = 49.2 s."""
    from netsim.networks import ZigBee
    d_break = 299_792_458.0 / (4 * math.pi * 2.4e9) * 10 ** 4
    t_break = (d_break - 1.0) / 2.0
    sim = ns.Simulation(seed=5)
    A = [[0.0, 1.0, 0.0], [0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]
    ns.LTIPlant(sim, "cart", A, [[0.0], [0.0], [0.0]], x0=[0.0, 2000.0, 0.0])
    pos = {"base": (0.0, 0.0),
           "tag": {"plant": "cart", "state": [0, 2], "scale_m": 0.001, "offset_m": [1.0, 0.0]}}
    net = ZigBee(sim, "z", positions=pos, threshold_dbm=-80,
                 path_loss={"model": "free_space", "frequency_hz": 2.4e9})
    n = listening(sim, "base", "tag")
    period = 0.5
    sim.every(period, ns.Phase.RELEASE, lambda k: net.send(n["tag"], "base", "in", k, 100),
              until_s=2 * t_break)
    seen = []
    sim.call_at(10.0, ns.Phase.MONITOR, lambda: seen.append(net.positions.at("tag", sim.now)))
    sim.run(2 * t_break + 1)
    assert seen == [pytest.approx((21.0, 0.0))]           # 1 m + 2 m/s x 10 s
    sent = {r.data["seq"]: r.time_s for r in sim.trace.of_kind("sent")}
    ok = [sent[r.data["seq"]] for r in sim.trace.of_kind("delivered")]
    lost = [sent[r.data["seq"]] for r in sim.trace.of_kind("dropped")]
    assert ok and lost and max(ok) < min(lost)
    assert max(ok) <= t_break < min(lost) and min(lost) - max(ok) <= period + 1e-9


def bianchi_throughput(n, W, m, t_slot, ts, tc, payload_s):
    """Bianchi (2000), IEEE JSAC 18(3): saturation throughput of the DCF,
    eqs. (7), (9) and (13): tau from the two-equation fixed point in p."""
    def tau_of(p):
        return 2 * (1 - 2 * p) / ((1 - 2 * p) * (W + 1) + p * W * (1 - (2 * p) ** m))
    p = brentq(lambda p: p - (1 - (1 - tau_of(p)) ** (n - 1)), 1e-9, 0.999)
    tau = tau_of(p)
    ptr = 1 - (1 - tau) ** n
    ps = n * tau * (1 - tau) ** (n - 1) / ptr
    return ps * ptr * payload_s / ((1 - ptr) * t_slot + ptr * ps * ts + ptr * (1 - ps) * tc)


@pytest.mark.parametrize("n", [5, 10, 20, 50])
def test_dcf_saturation_throughput_matches_bianchi(n):
    """Bianchi's FHSS parameters (Table II): 1 Mbit/s, 50 us slots, SIFS 28 us,
    DIFS 128 us, PHY header 128 bits, MAC header 272 bits, payload 8184 bits,
    ACK 112 bits + PHY header, W = 32, m = 3 (CWmax 255), no retry limit
    (Bianchi's assumption). A collision costs EIFS after the frame, as the
    standard defers, so Tc = Ts (Bianchi's eq. (14) with EIFS in place of
    DIFS). Normalised throughput within 5 %."""
    rate, hdr_s, mac, payload, ack = 1e6, 128e-6, 272, 8184, 112
    slot, sifs, difs = 50e-6, 28e-6, 128e-6
    data_s = hdr_s + (mac + payload) / rate
    ack_s = hdr_s + ack / rate
    ts = data_s + sifs + ack_s + difs
    tc = data_s + sifs + ack_s + difs
    expected = bianchi_throughput(n, 32, 3, slot, ts, tc, payload / rate)
    sim = ns.Simulation(seed=n, trace=False)
    angles = np.linspace(0, 2 * np.pi, n, endpoint=False)
    pos = {f"s{i}": (math.cos(a), math.sin(a)) for i, a in enumerate(angles)}
    pos["ap"] = (0.0, 0.0)
    net = WLAN(sim, "w", positions=pos, rate_bps=rate, slot_s=slot, sifs_s=sifs, difs_s=difs,
               cw_min=31, cw_max=255, phy_header_s=hdr_s, mac_header_bits=mac, ack_bits=ack,
               retry_limit=10_000)
    nodes = listening(sim, *pos)
    duration = 40.0
    per_station = int(duration / ts) + 10          # more than any station can send
    for i in range(n):
        for _ in range(per_station):
            net.send(nodes[f"s{i}"], "ap", "in", None, payload)
    sim.run(duration)
    measured = net.stats.delivered * payload / rate / duration
    assert measured == pytest.approx(expected, rel=0.05), (measured, expected)


def test_wlan_same_seed_same_trace():
    def trace(seed):
        sim = ns.Simulation(seed=seed)
        pos = {"a": (0.0, 0.0), "b": (5.0, 0.0), "c": (0.0, 5.0)}
        net = WLAN(sim, "w", positions=pos)
        n = listening(sim, *pos)
        for k in range(30):
            for s in ("a", "c"):
                sim.call_at(k * 0.001, ns.Phase.RELEASE, net.send, n[s], "b", "in", k, 8000)
        sim.run(1.0)
        return [(r.time_s, r.kind, tuple(sorted(r.data.items()))) for r in sim.trace.records]
    assert trace(1) == trace(1) and trace(1) != trace(2)


def test_zigbee_unslotted_csma_ca_backoffs_and_channel_access_failure():
    """A jammer holds the channel for 4 s (10^6 bits at 250 kbit/s); a frame
    queued at 1 ms finds it busy at every CCA: NB = 0..4 with BE = 3, 4, 5,
    5, 5, then channel access failure, 5 x (slots x 320 us + 128 us) later."""
    from netsim.networks import ZigBee
    sim = ns.Simulation(seed=2)
    pos = {"j": (0.0, 0.0), "a": (1.0, 0.0), "b": (2.0, 0.0)}
    net = ZigBee(sim, "z", positions=pos)
    n = listening(sim, *pos)
    sim.call_at(0.0, ns.Phase.RELEASE, net.send, n["j"], "b", "in", None, 10 ** 6)
    sim.call_at(0.001, ns.Phase.RELEASE, net.send, n["a"], "b", "in", None, 100)
    sim.run(10.0)
    backoffs = [r for r in sim.trace.of_kind("backoff") if r.data["src"] == "a"]
    assert [(r.data["nb"], r.data["be"]) for r in backoffs] == [(0, 3), (1, 4), (2, 5), (3, 5),
                                                                (4, 5)]
    assert all(0 <= r.data["slots"] <= 2 ** r.data["be"] - 1 for r in backoffs)
    drop = [r for r in sim.trace.of_kind("dropped") if r.data["src"] == "a"]
    assert [r.data["reason"] for r in drop] == ["channel_access_failure"]
    expected = 0.001 + sum(r.data["slots"] * 320e-6 + 128e-6 for r in backoffs)
    assert drop[0].time_s == pytest.approx(expected, abs=1e-9)
    # the jammer's frame: its own backoff and CCA, then 48 header bits + 10^6 bits
    # at 250 kbit/s
    (jam,) = [r for r in sim.trace.of_kind("backoff") if r.data["src"] == "j"]
    assert [r.time_s for r in sim.trace.of_kind("delivered")] == pytest.approx(
        [jam.data["slots"] * 320e-6 + 128e-6 + (10 ** 6 + 48) / 250e3])


def test_zigbee_acks_and_retries_take_the_standards_times():
    """A frame of 100 bits takes (48 + 100) / 250 kbit/s = 592 us; the ACK follows
    192 us (aTurnaroundTime) after it and takes (48 + 40) / 250 kbit/s = 352 us; the
    sender's next frame starts CSMA/CA when that ACK ends. Out of range, a frame is
    sent 1 + 3 times (macMaxFrameRetries), each after a fresh CSMA/CA (NB = 0,
    BE = 3), and dropped 864 us (macAckWaitDuration) after the last ends."""
    from netsim.networks import ZigBee
    sim = ns.Simulation(seed=4)
    pos = {"a": (0.0, 0.0), "b": (2.0, 0.0), "far": (1e6, 0.0)}
    net = ZigBee(sim, "z", positions=pos)
    n = listening(sim, *pos)
    for k in range(2):
        sim.call_at(0.0, ns.Phase.RELEASE, net.send, n["a"], "b", "in", k, 100)
    sim.call_at(0.1, ns.Phase.RELEASE, net.send, n["a"], "far", "in", "lost", 100)
    sim.run(1.0)
    backoffs = [r for r in sim.trace.of_kind("backoff") if r.data["src"] == "a"]
    starts = [r.time_s for r in sim.trace.of_kind("tx_start")]
    first = backoffs[0].data["slots"] * 320e-6 + 128e-6
    assert starts[0] == pytest.approx(first)
    assert backoffs[1].time_s == pytest.approx(first + 592e-6 + 192e-6 + 352e-6)
    assert net.stats.delivered == 2
    lost = backoffs[2:]
    assert [(r.data["nb"], r.data["be"]) for r in lost] == [(0, 3)] * 4
    ends = [s + 592e-6 for s in starts[2:]]
    assert [r.time_s for r in lost[1:]] == pytest.approx([e + 864e-6 for e in ends[:-1]])
    (drop,) = sim.trace.of_kind("dropped")
    assert drop.data["reason"] == "retry_limit"
    assert drop.time_s == pytest.approx(ends[-1] + 864e-6)


def test_wlan_frame_after_the_post_backoff_draws_a_backoff_if_the_medium_is_busy():
    """802.11b: a's post-backoff has run out when c's frame (8000 bits) is on the air;
    a frame of a's arriving then must back off (IEEE 802.11, 10.3.4.3): it starts
    k slots of 20 us after the medium is idle for DIFS again (after b's ACK), k drawn in
    0..31; the shortcut of sending at once would always give k = 0."""
    t = ns.networks.wlan.DCF_STANDARDS["802.11b"]
    data_s = t.phy_header_s + (272 + 8000) / 11e6
    ack_s = t.phy_header_s + 112 / 11e6
    ks = []
    for seed in range(6):
        sim = ns.Simulation(seed=seed)
        pos = {"a": (0.0, 0.0), "b": (3.0, 0.0), "c": (0.0, 3.0)}
        net = WLAN(sim, "w", positions=pos)
        n = listening(sim, *pos)
        sim.call_at(0.0, ns.Phase.RELEASE, net.send, n["a"], "b", "in", 0, 800)
        sim.call_at(0.05, ns.Phase.RELEASE, net.send, n["c"], "b", "in", 1, 8000)
        sim.call_at(0.0501, ns.Phase.RELEASE, net.send, n["a"], "b", "in", 2, 800)
        sim.run(0.1)
        starts = {r.data["seq"]: r.time_s for r in sim.trace.of_kind("tx_start")}
        idle = starts[3] - (0.05 + data_s + t.sifs_s + ack_s + t.difs_s)
        k = idle / t.slot_s
        assert abs(k - round(k)) < 1e-3 and 0 <= round(k) <= t.cw_min   # times in ns
        ks.append(round(k))
    assert max(ks) > 0


def radio_run(make, hold: bool):
    """Random unicasts among stations that hear each other badly (noise: ACKs
    and frames lost), one hidden from another; the trace and the counters."""
    sim = ns.Simulation(seed=3)
    pos = {"a": (0.0, 0.0), "b": (9.0, 0.0), "c": (18.0, 0.0), "d": (9.0, 4.0)}
    net = make(sim, pos)
    net._hold_timeouts = hold       # what is under test: held against scheduled at once
    nodes = listening(sim, *pos)
    rng = np.random.default_rng(5)
    names = list(pos)
    for k in range(300):
        src, dst = rng.choice(names, 2, replace=False)
        sim.call_at(round(rng.uniform(0, 0.3), 4), ns.Phase.RELEASE, net.send, nodes[src],
                    str(dst), "in", k, int(rng.choice([100, 800])))
    sim.run(0.6)
    return ([(r.time_s, r.kind, sorted(r.data.items())) for r in sim.trace.records],
            (net.stats.sent, net.stats.delivered, net.stats.dropped))


@pytest.mark.parametrize("make", [
    lambda sim, pos: WLAN(sim, "w", pos, tx_power_dbm=0, threshold_dbm=-40,
                          noise_floor_dbm=-48, retry_limit=2),
    # a timeout before the ACK's end: begin_ack schedules it
    lambda sim, pos: WLAN(sim, "w", pos, tx_power_dbm=0, threshold_dbm=-40,
                          noise_floor_dbm=-48, ack_timeout_s=100e-6),
    lambda sim, pos: ns.networks.ZigBee(sim, "z", pos, threshold_dbm=-40,
                                        noise_floor_dbm=-48),
], ids=["wlan", "wlan-short-timeout", "zigbee"])
def test_held_ack_timeouts_give_the_trace_of_timeouts_scheduled_at_once(make):
    held, scheduled = radio_run(make, True), radio_run(make, False)
    assert held == scheduled
    assert 0 < held[1][1] < held[1][0]  # some delivered, some not (the ACK paths ran)


@pytest.mark.parametrize("make", [
    # 802.15.4: the ACK ends turnaround (192 us) + (48 + 40) bits / 250 kbit/s = 544 us
    # after the frame, the sender stops waiting at 400 us
    lambda sim, pos: ns.networks.ZigBee(sim, "z", pos, ack_timeout_s=400e-6, retry_limit=2),
    # 802.11b: SIFS (10 us) and the ACK's preamble alone take longer than 20 us
    lambda sim, pos: WLAN(sim, "w", pos, ack_timeout_s=20e-6, retry_limit=2),
], ids=["zigbee", "wlan"])
def test_an_ack_later_than_its_timeout_answers_nothing(make):
    """A sender that has stopped waiting ignores the ACK that then arrives
    (it answers an attempt given up on): with every ACK late, each of 5
    frames on a clean link is sent 1 + retry_limit times, delivered once
    (duplicates recognised) and given up at the retry limit, which is traced
    ``unacknowledged`` and not counted as dropped (the receiver has it: each
    packet counts once). ZigBee crashed here before (the late ACK took the
    frame being retried off its queue)."""
    sim = ns.Simulation(seed=1)
    pos = {"a": (0.0, 0.0), "b": (1.0, 0.0)}
    net = make(sim, pos)
    a, b = ns.Node(sim, "a"), ns.Node(sim, "b")
    box = b.mailbox("in", ns.Fifo, capacity=100)
    for k in range(5):
        sim.call_at(0.01 * k, ns.Phase.RELEASE, net.send, a, b, "in", k, 100)
    sim.run(1.0)
    assert [p.payload for p in box.take()] == [0, 1, 2, 3, 4]
    assert len(sim.trace.of_kind("tx_start")) == 5 * (1 + 2)
    assert [r.data["reason"] for r in sim.trace.of_kind("unacknowledged")] == \
        ["retry_limit"] * 5
    assert not sim.trace.of_kind("dropped")
    assert (net.stats.sent, net.stats.delivered, net.stats.dropped) == (5, 5, 0)


@pytest.mark.parametrize("make", [
    lambda sim, pos: ns.networks.ZigBee(sim, "z", pos),
    lambda sim, pos: WLAN(sim, "w", pos),
], ids=["zigbee", "wlan"])
def test_a_radio_keeps_no_memory_per_frame_delivered(make):
    """What a radio keeps to deliver a retried frame once (``deliver_once``)
    does not grow with the frames delivered: after 4,000 frames the
    allocations still held by ``wireless.py`` are within 2 kB of those after
    200. (A set of every number delivered, as before, holds about 130 kB
    more: the test failed then.)"""
    import tracemalloc

    from netsim.networks import wireless

    def held(frames: int) -> int:
        sim = ns.Simulation(seed=0, trace=False)
        net = make(sim, {"a": (0.0, 0.0), "b": (1.0, 0.0)})
        a, b = ns.Node(sim, "a"), ns.Node(sim, "b")
        box = b.mailbox("in", ns.Fifo, capacity=frames)
        tracemalloc.start()
        try:
            for k in range(frames):
                net.send(a, b, "in", k, 100)
            sim.run()
            snapshot = tracemalloc.take_snapshot()
        finally:
            tracemalloc.stop()
        assert len(box) == frames and net.stats.delivered == frames
        mine = snapshot.filter_traces([tracemalloc.Filter(True, wireless.__file__)])
        return sum(stat.size for stat in mine.statistics("filename"))

    small, large = held(200), held(4000)
    assert large - small < 2000, (small, large)
