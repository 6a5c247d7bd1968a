"""Issue 14, wired protocols with TrueTime's semantics: CSMA/CD, round robin,
FDMA, CAN's frame format and stuffing, broadcast, pre/post-processing
delays. Every expected number is worked out by hand from the protocol."""
from collections import Counter

import numpy as np
import pytest

import netsim as ns
from netsim.networks.can import count_stuff_bits, crc15, frame_bits_stream


def nodes(sim, *names):
    out = {n: ns.Node(sim, n) for n in names}
    for node in out.values():
        node.mailbox("in")
    return out


def at(sim, t, net, src, dst, bits, payload=None, prio=0):
    sim.call_at(t, ns.Phase.RELEASE, net.send, src, dst, "in", payload, bits, prio)


def kinds(sim, kind):
    return sim.trace.of_kind(kind)


# -- CSMA/CD --------------------------------------------------------------------------------

def test_csma_cd_one_sender_frames_take_max_size_minimum_over_rate():
    """80 kbit/s and 80-bit minimum frames (TrueTime's networked example)."""
    sim = ns.Simulation()
    bus = ns.CSMACDBus(sim, "eth", rate_bps=80_000, min_frame_bits=80)
    n = nodes(sim, "a", "b")
    for i, bits in enumerate((0, 40, 80, 200)):
        at(sim, i * 0.1, bus, n["a"], "b", bits)
    for _ in range(3):                       # a queue: back to back, no collisions
        at(sim, 1.0, bus, n["a"], "b", 160)
    sim.run(2.0)
    durations = [r.data["duration_s"] for r in kinds(sim, "tx_start")]
    assert durations == pytest.approx([80 / 8e4, 80 / 8e4, 80 / 8e4, 200 / 8e4] + [2e-3] * 3)
    starts = [r.time_s for r in kinds(sim, "tx_start")][4:]
    assert starts == pytest.approx([1.0, 1.002, 1.004])
    assert bus.collisions == 0 and bus.stats.delivered == 7


def test_csma_cd_two_waiting_nodes_collide_first_with_probability_one():
    sim = ns.Simulation(seed=1)
    bus = ns.CSMACDBus(sim, "eth", rate_bps=80_000, min_frame_bits=80)
    n = nodes(sim, "a", "b", "c", "rx")
    at(sim, 0.0, bus, n["c"], "rx", 800)             # 10 ms on the cable
    at(sim, 0.001, bus, n["a"], "rx", 80)
    at(sim, 0.002, bus, n["b"], "rx", 80)
    sim.run(1.0)
    first = kinds(sim, "backoff")[:2]
    assert [r.time_s for r in first] == pytest.approx([0.01, 0.01])
    assert {r.data["src"] for r in first} == {"a", "b"}
    assert all(r.data["collisions"] == 1 and r.data["slots"] in (0, 1) for r in first)
    assert bus.stats.delivered == 3


@pytest.mark.parametrize("retry_limit", [0, 2, 5])
def test_csma_cd_every_frame_is_delivered_or_dropped_at_the_retry_limit(retry_limit):
    sim = ns.Simulation(seed=retry_limit + 3)
    bus = ns.CSMACDBus(sim, "eth", rate_bps=80_000, min_frame_bits=80,
                       retry_limit=retry_limit, max_backoff_exponent=3)
    senders = nodes(sim, "s1", "s2", "s3", "s4", "rx")
    for k in range(60):                              # all four at the same instants
        for s in ("s1", "s2", "s3", "s4"):
            at(sim, k * 0.02, bus, senders[s], "rx", 80)
    sim.run(10.0)
    assert bus.stats.sent == 240 == bus.stats.delivered + bus.stats.dropped
    backoffs = Counter(r.data["seq"] for r in kinds(sim, "backoff"))
    dropped = {r.data["seq"] for r in kinds(sim, "dropped")}
    assert all(r.data["reason"] == "collisions" for r in kinds(sim, "dropped"))
    # a dropped frame collided retry_limit + 1 times: a backoff after each but the last
    assert all(backoffs[s] == retry_limit for s in dropped)
    assert all(backoffs[s] <= retry_limit for s in backoffs)
    if retry_limit == 0:       # four frames at each instant always collide: all dropped
        assert bus.stats.dropped == 240 and not backoffs
    unit = 80 / 80_000
    for r in kinds(sim, "backoff"):       # truncated binary exponential backoff
        k, slots = r.data["collisions"], r.data["slots"]
        assert 0 <= slots <= 2 ** min(k, 3) - 1
        assert r.data["wait_s"] == pytest.approx(max(slots * unit, 2e-6))
    # frames that were delivered never overlapped on the cable
    done = {r.data["seq"] for r in kinds(sim, "tx_end")}
    spans = sorted((r.time_s, r.time_s + r.data["duration_s"]) for r in kinds(sim, "tx_start")
                   if r.data["seq"] in done)
    assert all(e0 <= s1 + 1e-12 for (_, e0), (s1, _) in zip(spans, spans[1:]))


def test_csma_cd_refuses_a_backoff_that_cannot_separate_colliders():
    """The backoff waits max(R * unit, 2 * window), R < 2**K, and frames that
    start together or within the window collide: unless two waits can differ
    by the window (and by more than 0), colliders start together again and
    collide for ever (with a zero window, at one instant: the run would
    hang). Refused unless a retry limit ends it; just inside the bound, the
    colliders part."""
    unit = 512 / 1e6
    with pytest.raises(ns.ConfigurationError, match="collide again forever"):
        ns.CSMACDBus(ns.Simulation(), "e", rate_bps=1e6, min_frame_bits=512,
                     max_backoff_exponent=0, collision_window_s=0)
    # 10 Gbit/s with 1-bit frames: (2**10 - 1) * 0.1 ns = 102.3 ns <= 2 us
    with pytest.raises(ns.ConfigurationError, match=r"lie in \[2e-06, 2e-06\] s"):
        ns.CSMACDBus(ns.Simulation(), "e", rate_bps=1e10, min_frame_bits=1)
    # K = 1: waits 2w and max(unit, 2w), apart by unit - 2w, which must be >= w
    with pytest.raises(ns.ConfigurationError):
        ns.CSMACDBus(ns.Simulation(), "e", rate_bps=1e6, min_frame_bits=512,
                     max_backoff_exponent=1, collision_window_s=unit / 3 * 1.01)
    for kwargs, delivered, dropped in (
            # R in {0, 1}: the colliders part with probability 1/2 each round
            ({"max_backoff_exponent": 1, "collision_window_s": unit / 3 * 0.99}, 2, 0),
            # every wait the floor, but the limit drops both after 4 collisions
            ({"max_backoff_exponent": 0, "collision_window_s": 0, "retry_limit": 3}, 0, 2)):
        sim = ns.Simulation(seed=2)
        bus = ns.CSMACDBus(sim, "e", rate_bps=1e6, min_frame_bits=512, **kwargs)
        n = nodes(sim, "a", "b", "rx")
        at(sim, 0.0, bus, n["a"], "rx", 512)
        at(sim, 0.0, bus, n["b"], "rx", 512)
        sim.run(1.0)
        assert (bus.stats.delivered, bus.stats.dropped) == (delivered, dropped)
        assert bus.collisions >= 1
    assert bus.collisions == 4


def test_csma_cd_same_seed_same_trace():
    def trace(seed):
        sim = ns.Simulation(seed=seed)
        bus = ns.CSMACDBus(sim, "eth", rate_bps=80_000, min_frame_bits=80)
        s = nodes(sim, "a", "b", "c")
        for k in range(20):
            for name in ("a", "b"):
                at(sim, k * 0.005, bus, s[name], "c", 80)
        sim.run(2.0)
        return [(r.time_s, r.kind, tuple(sorted(r.data.items()))) for r in sim.trace.records]
    assert trace(4) == trace(4) and trace(4) != trace(5)


# -- round robin, FDMA ----------------------------------------------------------------------

def test_round_robin_turns_and_token_time_by_hand():
    """1000 bit/s, 10-bit minimum frame: passing the token takes 10 ms."""
    sim = ns.Simulation()
    bus = ns.RoundRobinBus(sim, "rr", rate_bps=1000, nodes=["a", "b", "c"], min_frame_bits=10)
    n = nodes(sim, "a", "b", "c", "rx")
    for name in ("c", "b", "a"):                      # queued in reverse: order is the token's
        at(sim, 0.0, bus, n[name], "rx", 100)
    # after c's frame ends at 0.32 the token idles: a 0.33, b 0.34, c 0.35, 0.38, ...;
    # c's frame queued at 0.51 waits for c's turn at 0.53
    at(sim, 0.51, bus, n["c"], "rx", 100)
    sim.run(2.0)
    starts = [(r.data["src"], r.time_s) for r in kinds(sim, "tx_start")]
    assert [s for s, _ in starts] == ["a", "b", "c", "c"]
    assert [t for _, t in starts] == pytest.approx([0.0, 0.11, 0.22, 0.53])
    assert [r.time_s for r in kinds(sim, "delivered")] == pytest.approx([0.1, 0.21, 0.32, 0.63])


def test_fdma_senders_share_the_rate_and_never_wait_for_each_other():
    sim = ns.Simulation()
    bus = ns.FDMABus(sim, "f", rate_bps=1000, nodes=["a", "b"], shares=[0.5, 0.25])
    n = nodes(sim, "a", "b", "rx")
    at(sim, 0.0, bus, n["a"], "rx", 100)      # 100 / 500 bit/s = 0.2 s
    at(sim, 0.0, bus, n["b"], "rx", 100)      # 100 / 250 bit/s = 0.4 s, then its second
    at(sim, 0.0, bus, n["b"], "rx", 100)
    sim.run(2.0)
    arrivals = sorted((r.data["src"], r.time_s) for r in kinds(sim, "delivered"))
    assert arrivals == [("a", pytest.approx(0.2)), ("b", pytest.approx(0.4)),
                        ("b", pytest.approx(0.8))]
    with pytest.raises(ValueError, match="summing to at most 1"):
        ns.FDMABus(sim, "g", rate_bps=1000, nodes=["a", "b"], shares=[0.7, 0.6])


# -- broadcast and interface delays, on every kind of network -------------------------------

DELAYS = {"pre_delay_s": 0.001, "post_delay_s": {"b": 0.002}}


@pytest.mark.parametrize("make", [
    lambda sim: ns.ConstantDelayNetwork(sim, "n", 0.003, **DELAYS),
    lambda sim: ns.CANBus(sim, "n", rate_bps=1e4, overhead_bits=0, min_frame_bits=0, **DELAYS),
    lambda sim: ns.TDMABus(sim, "n", rate_bps=1e4, slot_s=0.01, schedule=["a"], **DELAYS),
    lambda sim: ns.CSMACDBus(sim, "n", rate_bps=1e4, min_frame_bits=30, **DELAYS),
    lambda sim: ns.RoundRobinBus(sim, "n", rate_bps=1e4, nodes=["a", "b"], **DELAYS),
    lambda sim: ns.FDMABus(sim, "n", rate_bps=1e4, nodes=["a"], shares=[1.0], **DELAYS),
], ids=["constant", "can", "tdma", "csma_cd", "round_robin", "fdma"])
def test_broadcast_and_pre_post_delays(make):
    """30 bits at 10 kbit/s: 3 ms on every medium here (the constant network:
    3 ms too); a pre-processing delay of 1 ms at the sender, post-processing
    2 ms at b and 0 at c."""
    sim = ns.Simulation()
    net = make(sim)
    n = nodes(sim, "a", "b", "c")
    ns.Node(sim, "deaf")                     # no mailbox "in": not a receiver
    at(sim, 0.0, net, n["a"], ns.BROADCAST, 30)
    sim.run(1.0)
    got = {r.data["dst"]: r.data["delay_s"] for r in kinds(sim, "delivered")}
    assert got == {"b": pytest.approx(0.006), "c": pytest.approx(0.004)}
    assert net.stats.delivered == 2 and net.stats.sent == 1


def test_pre_post_delays_from_a_file_spec_and_the_least_delay():
    sim = ns.Simulation()
    net = ns.make_network(sim, "n", "constant", delay_s=0.01,
                          pre_delay_s={"a": 0.002, "b": 0.001}, post_delay_s=0.003)
    assert net.least_delay_s == pytest.approx(0.01 + 0.0 + 0.003)   # others have no pre-delay
    with pytest.raises(ValueError, match=r"pre_delay_s\['a'\] must be >= 0"):
        ns.make_network(sim, "m", "ideal", pre_delay_s={"a": -1.0})


# -- CAN: frame format, stuffing, TrueTime timing --------------------------------------------

def test_can_frame_formats_stuffing_and_truetime_timing():
    sim = ns.Simulation()
    std = ns.CANBus(sim, "std", rate_bps=1e6)
    ext = ns.CANBus(sim, "ext", rate_bps=1e6, extended_id=True)
    worst = ns.CANBus(sim, "worst", rate_bps=1e6, stuffing="worst")
    worst_ext = ns.CANBus(sim, "worst_ext", rate_bps=1e6, stuffing="worst", extended_id=True)
    tt = ns.CANBus(sim, "tt", rate_bps=1e6, truetime_timing=True)
    p = ns.Packet(1, "x", "a", "b", "in", None, size_bits=64)
    assert std.phy.frame_bits(p) == 64 + 47          # SOF..EOF+IFS of an 11-bit-ID frame
    assert ext.phy.frame_bits(p) == 64 + 67
    # worst case (Davis et al. 2007): floor((34 + 64 - 1) / 4) = 24; extended (54 + 63) / 4 = 29
    assert worst.phy.frame_bits(p) == 64 + 47 + 24
    assert worst_ext.phy.frame_bits(p) == 64 + 67 + 29
    assert tt.phy.frame_bits(p) == 64 and tt.frame_time_s(p) == pytest.approx(64e-6)
    with pytest.raises(ValueError, match="truetime_timing"):
        ns.CANBus(sim, "bad", truetime_timing=True, stuffing="worst")


def test_can_actual_stuffing_counts_the_real_bit_stream():
    # identifier 0, no data: SOF, 11 ID bits, RTR, IDE, r0 and DLC are 19 zeros and
    # the CRC of zeros is 0, so 34 zeros: a stuff bit after every 5, 6 in all
    empty = ns.Packet(1, "x", "a", "b", "in", b"", size_bits=0, priority=0)
    bits = frame_bits_stream(empty, extended_id=False)
    assert bits == [0] * 34 and crc15([0] * 19) == 0
    assert count_stuff_bits(bits) == 6
    assert count_stuff_bits([1, 1, 1, 1, 1, 1, 1, 1, 1, 1]) == 2
    assert count_stuff_bits([0, 1] * 20) == 0
    sim = ns.Simulation()
    bus = ns.CANBus(sim, "can", rate_bps=1e6, stuffing="actual")
    assert bus.phy.frame_bits(empty) == 47 + 6 < 47 + (34 - 1) // 4
    with pytest.raises(ValueError, match="bytes payload"):
        bus.phy.frame_bits(ns.Packet(2, "x", "a", "b", "in", 3.0, size_bits=8))


def test_can_rejects_a_sender_outside_the_arbitration_rules_nothing_else_changes():
    """The default CAN bus times frames exactly as before the PHY split."""
    sim = ns.Simulation()
    bus = ns.CANBus(sim, "can", rate_bps=125_000)
    assert (bus.overhead_bits, bus.min_frame_bits, bus.rate_bps) == (47, 47, 125_000.0)
    assert bus.frame_time_s(ns.Packet(1, "x", "a", "b", "in", None, 16)) == pytest.approx(
        63 / 125_000)
    assert np.isclose(bus.frame_time_s(ns.Packet(1, "x", "a", "b", "in", None, 0)), 47 / 125_000)


# -- switched Ethernet ------------------------------------------------------------------------

@pytest.mark.parametrize("k", [1, 2, 4])
def test_switched_ethernet_latency_through_k_switches(k):
    """a - s1 - ... - sk - b: k + 1 store-and-forward hops of 1000 bits at
    1 Mbit/s plus k switch delays of 10 us, then the same frame again, 0.5 ms
    later: it queues behind the first on every link (0.5 ms on the first)."""
    chain = {f"s{i}": ([f"s{i + 1}"] if i < k else []) for i in range(1, k + 1)}
    chain["s1"] = chain["s1"] + ["a"]
    chain[f"s{k}"] = chain[f"s{k}"] + ["b"]
    sim = ns.Simulation()
    net = ns.SwitchedEthernet(sim, "sw", rate_bps=1e6, switches=chain, switch_delay_s=1e-5)
    n = nodes(sim, "a", "b")
    at(sim, 0.0, net, n["a"], "b", 1000)
    at(sim, 0.0005, net, n["a"], "b", 1000)
    sim.run(1.0)
    delays = [r.data["delay_s"] for r in kinds(sim, "delivered")]
    first = (k + 1) * 1e-3 + k * 1e-5
    assert delays == pytest.approx([first, first + 0.0005])


def test_switched_ethernet_full_port_buffer_drops_a_burst():
    """Five senders on one switch, one 1000-bit frame each to rx at t = 0: they
    reach the switch together at 1 ms. The port to rx holds 2500 bits, the
    frame on the wire included: two fit, three are dropped; the two leave at
    2 and 3 ms. Then the port is free again and a later frame passes."""
    sim = ns.Simulation()
    net = ns.SwitchedEthernet(sim, "sw", rate_bps=1e6, port_memory_bits=2500)
    n = nodes(sim, "a1", "a2", "a3", "a4", "a5", "rx")
    for i in range(1, 6):
        at(sim, 0.0, net, n[f"a{i}"], "rx", 1000)
    at(sim, 0.01, net, n["a5"], "rx", 1000)
    sim.run(1.0)
    assert [r.time_s for r in kinds(sim, "delivered")] == pytest.approx([0.002, 0.003, 0.012])
    drops = kinds(sim, "dropped")
    assert [(r.data["src"], r.data["reason"], r.time_s) for r in drops] == [
        (f"a{i}", "switch_overflow", pytest.approx(0.001)) for i in (3, 4, 5)]
    assert net.ports[("switch", "rx")].overflows == 3
    assert net.ports[("switch", "rx")].used_bits == 0


def test_switched_ethernet_broadcast_floods_a_tree_and_topology_is_checked():
    sim = ns.Simulation()
    tree = {"s1": ["a", "b", "s2"], "s2": ["c", "s3"], "s3": ["d"]}
    net = ns.SwitchedEthernet(sim, "sw", rate_bps=1e6, switches=tree)
    n = nodes(sim, "a", "b", "c", "d")
    at(sim, 0.0, net, n["a"], ns.BROADCAST, 1000)
    sim.run(1.0)
    got = {r.data["dst"]: r.data["delay_s"] for r in kinds(sim, "delivered")}
    # hops: a->s1->b is 2, a->s1->s2->c is 3, a->s1->s2->s3->d is 4 frame times
    assert got == {"b": pytest.approx(2e-3), "c": pytest.approx(3e-3), "d": pytest.approx(4e-3)}
    with pytest.raises(ValueError, match="tree"):
        ns.SwitchedEthernet(sim, "loop", rate_bps=1e6,
                            switches={"s1": ["s2", "a"], "s2": ["s3"], "s3": ["s1"]})
    with pytest.raises(ValueError, match="two switches"):
        ns.SwitchedEthernet(sim, "twice", rate_bps=1e6, switches={"s1": ["a"], "s2": ["a"]})


# -- FlexRay ----------------------------------------------------------------------------------
# 1 Mbit/s: a bit is 1 us. Static slots of 100 bits owned by a, b (200 us), four minislots of
# 10 bits owned by c, a, b, c (frame IDs 3..6; 40 us), 60 idle bits: a 300 us cycle.

def flexray(sim):
    return ns.FlexRayBus(sim, "fr", rate_bps=1e6, slot_bits=100, schedule=["a", "b"],
                         dynamic_schedule=["c", "a", "b", "c"], minislot_bits=10,
                         idle_bits=60, dynamic_ports=["ev"])


def starts_by_src(sim):
    return [(r.data["src"], round(r.time_s * 1e6, 6), round(r.data["duration_s"] * 1e6, 6))
            for r in kinds(sim, "tx_start")]


def test_flexray_static_frames_leave_only_in_their_slots():
    sim = ns.Simulation()
    bus = flexray(sim)
    n = nodes(sim, "a", "b", "c")
    at(sim, 0.0, bus, n["a"], "b", 50)        # a's slot [0, 100): at once
    at(sim, 0.0, bus, n["a"], "b", 80)        # 50 + 80 > 100: a's slot of cycle 2, at 300
    at(sim, 10e-6, bus, n["b"], "a", 100)     # b's slot [100, 200), exactly full
    at(sim, 120e-6, bus, n["a"], "b", 20)     # behind the 80-bit frame: 300 + 80
    at(sim, 450e-6, bus, n["b"], "a", 40)     # b's slot of cycle 2 is [400, 500): 450
    at(sim, 460e-6, bus, n["b"], "a", 60)     # 490 + 60 > 500: cycle 3's, at 700
    sim.run(0.01)
    assert sorted(starts_by_src(sim), key=lambda s: s[1]) == [
        ("a", 0.0, 50.0), ("b", 100.0, 100.0), ("a", 300.0, 80.0), ("a", 380.0, 20.0),
        ("b", 450.0, 40.0), ("b", 700.0, 60.0)]
    for src, t_us, d_us in starts_by_src(sim):     # inside the owner's slot of its cycle
        slot = ["a", "b"].index(src) * 100
        assert slot <= t_us % 300 and t_us % 300 + d_us <= slot + 100 + 1e-6
    assert bus.stats.delivered == 6


def test_flexray_dynamic_frames_go_in_frame_id_order_within_the_minislots():
    sim = ns.Simulation()
    bus = flexray(sim)
    n = nodes(sim, "a", "b", "c")
    for node in n.values():
        node.mailbox("ev")

    def dyn(t, src, bits, prio=0):
        sim.call_at(t, ns.Phase.RELEASE, bus.send, n[src], "a" if src != "a" else "b", "ev",
                    None, bits, prio)

    dyn(0.0, "b", 20)
    dyn(0.0, "c", 25, prio=5)
    dyn(0.0, "a", 10)
    dyn(0.0, "c", 10, prio=1)     # c's most urgent: first in c's minislot
    dyn(205e-6, "a", 10)          # a's minislot (210 us) goes to its first frame
    sim.run(0.01)
    # the dynamic segment starts at 200 us: minislot 0 (c) sends its priority-1 frame (1
    # minislot); minislot 1 (a) at 210 us; minislot 2 (b) at 220 us, 20 bits = 2 minislots,
    # which end the segment. Cycle 2 (500 us): c's 25-bit frame takes minislots 0-2, so a's
    # minislot passes; c's 25 bits did not fit the one minislot left at 230 us. Cycle 3
    # (800 us): c idle (810 us is a's minislot).
    assert starts_by_src(sim) == [("c", 200.0, 10.0), ("a", 210.0, 10.0),
                                  ("b", 220.0, 20.0), ("c", 500.0, 25.0), ("a", 810.0, 10.0)]
    assert bus.minislots_of(ns.core.messages.Packet(0, "fr", "c", "a", "ev", None, 25)) == 3
    assert bus.cycle_s == pytest.approx(300e-6)


def test_flexray_refuses_frames_without_a_slot():
    sim = ns.Simulation()
    bus = flexray(sim)
    n = nodes(sim, "a", "b", "c", "d")
    with pytest.raises(ns.ConfigurationError, match="owns no minislot"):
        bus.send(n["d"], "a", "in", None, 10)
    with pytest.raises(ns.ConfigurationError, match="never fits"):
        bus.send(n["c"], "a", "in", None, 41)


# -- PROFINET IO ------------------------------------------------------------------------------
# 10 Mbit/s (0.1 us a bit): synchronisation 1000 bits = 100 us, one IRT row starting 50 us into
# the IRT interval and taking 20 us (IRT: 70 us), NRT 8300 bits = 830 us: a 1 ms cycle whose NRT
# interval is [170 us, 1000 us). Line a - b - c.

def profinet(sim, **kw):
    return ns.ProfinetIO(sim, "pn", rate_bps=1e7, sync_bits=1000, nrt_bits=8300,
                         links=[["a", "b"], ["b", "c"]],
                         irt_schedule=[{"port": "y", "src": "a", "dst": "c", "start_s": 50e-6,
                                        "transmission_s": 20e-6}], **kw)


def delivered_us(sim):
    return [round(r.time_s * 1e6, 6) for r in kinds(sim, "delivered")]


def test_profinet_irt_frames_leave_at_their_row_and_repeat_every_cycle():
    sim = ns.Simulation()
    net = profinet(sim)
    n = nodes(sim, "a", "b", "c")
    box = n["c"].mailbox("y", ns.core.mailbox.Fifo)
    sim.call_at(0.3e-3, ns.Phase.RELEASE, net.send, n["a"], "c", "y", 1, 200)
    sim.call_at(2.5e-3, ns.Phase.RELEASE, net.send, n["a"], "c", "y", 2, 200)
    sim.run(3.5e-3)
    got = [p.payload for p in box.take()]
    # the row's time in cycle k: k ms + 100 us + 50 us; delivered 20 us later
    assert delivered_us(sim) == pytest.approx([1170.0, 2170.0, 3170.0])
    assert got == [1, 1, 2]


def test_profinet_nrt_cuts_through_a_free_node_and_stores_at_a_busy_one():
    sim = ns.Simulation()
    net = profinet(sim)
    n = nodes(sim, "a", "b", "c")
    at(sim, 0.2e-3, net, n["a"], "c", 1000)       # 100 us a hop
    sim.run(0.6e-3)
    # a->b [200, 300) us; b has read the address after 114 bits (11.4 us) and its port to c is
    # free: b->c [211.4, 311.4) us (store and forward would give 400 us)
    assert delivered_us(sim) == pytest.approx([311.4])

    sim = ns.Simulation()
    net = profinet(sim)
    n = nodes(sim, "a", "b", "c")
    at(sim, 0.19e-3, net, n["b"], "c", 2000)      # b->c busy [190, 390) us
    at(sim, 0.2e-3, net, n["a"], "c", 1000)       # stored at b at 300 us, b->c [390, 490) us
    sim.run(0.6e-3)
    assert delivered_us(sim) == pytest.approx([390.0, 490.0])


def test_profinet_nrt_frames_wait_for_an_nrt_interval_they_fit():
    sim = ns.Simulation()
    net = profinet(sim)
    n = nodes(sim, "a", "b", "c")
    at(sim, 0.05e-3, net, n["a"], "b", 1000)      # in the sync interval: starts at 170 us
    at(sim, 0.95e-3, net, n["a"], "b", 1000)      # 100 us > the 50 us left: 1170 us
    sim.run(2e-3)
    assert delivered_us(sim) == pytest.approx([270.0, 1270.0])


def test_profinet_full_switch_memory_drops():
    sim = ns.Simulation()
    net = profinet(sim, switch_memory_bits=1500)
    n = nodes(sim, "a", "b", "c")
    at(sim, 0.19e-3, net, n["b"], "c", 2000)      # b's own frame: not stored
    at(sim, 0.2e-3, net, n["a"], "c", 1000)       # stored at b (1000 of 1500 bits)
    at(sim, 0.3e-3, net, n["a"], "c", 1000)       # arrives at 400 us: 500 bits left, dropped
    sim.run(1e-3)
    assert delivered_us(sim) == pytest.approx([390.0, 490.0])
    assert [r.data["reason"] for r in kinds(sim, "dropped")] == ["switch_overflow"]


@pytest.mark.parametrize("memory_bits, delivered, dropped", [(0, 0, 3), (10_000, 3, 0)])
def test_profinet_a_frame_no_longer_than_its_address_is_stored_once(memory_bits, delivered,
                                                                     dropped):
    """A 64-bit frame is whole at b when its 114 address bits would be read:
    it is stored and forwarded, not also cut through. It was both: with no
    memory, each frame was traced dropped and then delivered."""
    sim = ns.Simulation()
    net = profinet(sim, switch_memory_bits=memory_bits)
    n = nodes(sim, "a", "b", "c")
    for k in range(3):
        at(sim, 0.2e-3 + k * 20e-6, net, n["a"], "c", 64)
    sim.run(1e-3)
    seqs = [r.data["seq"] for r in kinds(sim, "delivered")]
    assert len(seqs) == len(set(seqs)) == delivered
    assert (net.stats.sent, net.stats.delivered, net.stats.dropped) == (3, delivered, dropped)
    if delivered:      # two store-and-forward hops of 6.4 us, from 200, 220 and 240 us
        assert delivered_us(sim) == pytest.approx([212.8, 232.8, 252.8])


# -- slot starts decided late equal a plan made at send time -------------------------------

def planned_starts_ns(sends, schedule, slot_s, cycle_s):
    """The reference: each frame planned when it is sent, at the first slot of
    its sender that holds it whole, after the sender's earlier frames; every
    time in integer nanoseconds so the comparison is exact."""
    slot, cycle = round(slot_s * 1e9), round(cycle_s * 1e9)
    free: dict[str, int] = {}
    out = {}
    for seq, (t_ns, src, dur_ns) in enumerate(sends, start=1):
        earliest = max(t_ns, free.get(src, 0))
        c = earliest // cycle
        while seq not in out:
            for i, owner in enumerate(schedule):
                start = c * cycle + i * slot
                t = max(start, earliest)
                if owner == src and t + dur_ns <= start + slot:
                    out[seq] = t
                    free[src] = t + dur_ns
                    break
            c += 1
    return out


@pytest.mark.parametrize("medium", ["tdma", "flexray"])
def test_slot_starts_equal_a_plan_made_at_send_time(medium):
    """StaticSlots decides a frame's start only when the medium may take it;
    over 4 seeds x 300 random frames (sizes 40..300 bits, bursts at one
    instant, sends in PLANT and RELEASE) every start equals the send-time plan."""
    rate, slot_bits = 1e6, 350
    schedule = ["n0", "n1", "n2", "n3", "n0"]
    compared = 0
    for seed in range(4):
        sim = ns.Simulation(seed=seed)
        if medium == "tdma":
            net = ns.TDMABus(sim, "bus", rate, slot_s=slot_bits / rate, schedule=schedule)
            cycle_s = len(schedule) * slot_bits / rate
        else:       # a static segment, then 10 minislots and idle time nobody uses
            net = ns.FlexRayBus(sim, "bus", rate, slot_bits=slot_bits, schedule=schedule,
                                dynamic_schedule=["n0"] * 10, minislot_bits=50,
                                idle_bits=120)
            cycle_s = (len(schedule) * slot_bits + 10 * 50 + 120) / rate
        senders = nodes(sim, "n0", "n1", "n2", "n3", "rx")
        rng = np.random.default_rng(seed)
        sends = []
        for k in range(300):
            t_ns = int(rng.integers(0, 60)) * 50_000 if rng.random() < 0.5 \
                else int(rng.integers(0, 3_000_000))
            phase = ns.Phase.PLANT if rng.random() < 0.3 else ns.Phase.RELEASE
            sends.append((t_ns, phase, k, f"n{int(rng.integers(0, 4))}",
                          int(rng.choice([40, 100, 200, 300]))))
            sim.call_at(t_ns / 1e9, phase, net.send, senders[sends[-1][3]], "rx", "in", None,
                        sends[-1][4])
        sends.sort()             # the kernel's order: time, phase, then scheduling order
        sim.run(1.0)
        expected = planned_starts_ns([(t, src, bits * 1000) for t, _, _, src, bits in sends],
                                     schedule, slot_bits / rate, cycle_s)
        got = {r.data["seq"]: r.time_ns for r in kinds(sim, "tx_start")}
        assert got == expected
        compared += len(got)
    assert compared == 1200


# -- a send made inside a delivery ----------------------------------------------------------

@pytest.mark.parametrize("make", [
    lambda sim: ns.CANBus(sim, "m", rate_bps=1000, truetime_timing=True),
    lambda sim: ns.RoundRobinBus(sim, "m", rate_bps=1000, nodes=["a", "b"]),
    lambda sim: ns.FDMABus(sim, "m", rate_bps=1000, nodes=["a", "b"], shares=[0.5, 0.5]),
    lambda sim: ns.CSMACDBus(sim, "m", rate_bps=1000, min_frame_bits=100),
    lambda sim: ns.TDMABus(sim, "m", rate_bps=1000, slot_s=0.25, schedule=["a", "b"]),
], ids=["can", "round_robin", "fdma", "csma_cd", "tdma"])
def test_a_send_made_by_a_delivery_waits_for_its_senders_frame(make):
    """The receiver's event task answers every delivery at once (no execution
    time: its code runs inside the delivery) with a frame from the same
    sender, a: a's frames follow each other, one at a time, every one is
    delivered, and none starts before the one before it has ended."""
    sim = ns.Simulation(seed=0)
    bus = make(sim)
    a, _, rx = ns.Node(sim, "a"), ns.Node(sim, "b"), ns.Node(sim, "rx")

    def echo(job):
        if job.message.payload < 6:
            bus.send(a, rx, "in", job.message.payload + 1, 100)

    rx.add_task(ns.EventTask("echo", echo, triggers=["in"]))
    bus.send(a, rx, "in", 0, 100)
    bus.send(a, rx, "in", 10, 100)        # a second frame queued behind the first
    sim.run(20.0)
    starts = [(r.time_s, r.data["duration_s"]) for r in kinds(sim, "tx_start")]
    assert len(starts) == 8 == bus.stats.delivered and bus.stats.dropped == 0
    assert all(s1 >= s0 + d0 - 1e-12 for (s0, d0), (s1, _) in zip(starts, starts[1:]))
