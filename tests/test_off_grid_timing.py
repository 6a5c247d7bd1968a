"""Media whose slots, cycles and frames are not whole nanoseconds.

The kernel puts every event on a nanosecond grid, so an event meant for a
slot's start runs up to half a nanosecond before or after it. A medium must
treat that as the slot's start: a frame that fills its slot exactly fits it,
frames chained back to back stay on the protocol's own clock, and nothing
waits for an instant that the grid has already passed. At rates such as
3 Mbit/s (a 100-bit frame is 33,333.3 ns) the media below wasted slots, or,
PROFINET, scheduled the same instant again for ever.

Each test counts, from the protocol's definition alone, how many frames the
medium must carry and where each must start, at on-grid rates (1 Mbit/s)
and off-grid ones.
"""
from __future__ import annotations

import pytest

import netsim as ns

from time_limit import time_limit

#: Rates whose bit times are whole ns (1 Mbit/s) and ones whose are not.
RATES = [1e6, 3e6, 7e6, 9.7e6, 115_200.0]


def saturate(net_factory, senders, frames, bits, until_s):
    sim = ns.Simulation(seed=0)
    net = net_factory(sim)
    nodes = {n: ns.Node(sim, n) for n in [*senders, "rx"]}
    box = nodes["rx"].mailbox("in", ns.Fifo, capacity=10 * frames * len(senders))
    for k in range(frames):
        for s in senders:
            net.send(nodes[s], nodes["rx"], "in", k, bits)
    with time_limit(60):
        sim.run(until_s)
    starts = sorted(r.time_s for r in sim.trace.records if r.kind == "tx_start")
    return net, starts, box


@pytest.mark.parametrize("rate", RATES)
def test_tdma_frames_that_fill_their_slot_use_every_slot(rate):
    """Slots of exactly one 100-bit frame, owned by a and b in turn, both
    saturated: frame j starts at the start of slot j, for all 400."""
    slot_s = 100 / rate
    net, starts, box = saturate(lambda sim: ns.TDMABus(sim, "t", rate, slot_s=slot_s,
                                                      schedule=["a", "b"]),
                                ["a", "b"], 200, 100, 1000 * slot_s)
    assert len(starts) == 400 and len(box) == 400
    worst = max(abs(t - j * slot_s) for j, t in enumerate(starts))
    assert worst <= 0.5e-9 + 1e-12, worst          # on the grid: within half a ns


@pytest.mark.parametrize("rate", RATES)
def test_tdma_frames_back_to_back_fill_a_slot_of_ten(rate):
    """Slots of exactly ten frames: all ten go in each slot; the k-th frame of
    a slot starts k frame times after the slot's start (no drift)."""
    frame_s = 100 / rate
    slot_s = 10 * frame_s
    net, starts, box = saturate(lambda sim: ns.TDMABus(sim, "t", rate, slot_s=slot_s,
                                                      schedule=["a", "b"]),
                                ["a", "b"], 100, 100, 100 * slot_s)
    assert len(starts) == 200
    worst = max(abs(t - ((j // 10) * slot_s + (j % 10) * frame_s))
                for j, t in enumerate(starts))
    assert worst <= 0.5e-9 + 1e-12, worst


@pytest.mark.parametrize("rate", RATES)
def test_flexray_static_and_dynamic_segments_use_every_slot_and_minislot(rate):
    """A cycle of two static slots (a, b) of one 100-bit frame each and 20
    minislots of 10 bits owned by c and d in turn, 10-bit dynamic frames
    (one minislot each), no idle time: every cycle carries 2 static and 20
    dynamic frames, each at its slot's or minislot's start."""
    slot_s, mini_s = 100 / rate, 10 / rate
    cycle_s = 2 * slot_s + 20 * mini_s
    sim = ns.Simulation(seed=0)
    net = ns.FlexRayBus(sim, "fr", rate, slot_bits=100, schedule=["a", "b"],
                        dynamic_schedule=["c", "d"] * 10, minislot_bits=10, idle_bits=0)
    nodes = {n: ns.Node(sim, n) for n in ["a", "b", "c", "d", "rx"]}
    nodes["rx"].mailbox("in", ns.Fifo, capacity=10_000)
    cycles = 30
    for k in range(cycles):
        for s in ("a", "b"):
            net.send(nodes[s], nodes["rx"], "in", k, 100)
        for _ in range(10):
            for s in ("c", "d"):
                net.send(nodes[s], nodes["rx"], "in", k, 10)
    with time_limit(60):
        sim.run(cycles * cycle_s + 0.5 * mini_s)
    starts = sorted(r.time_s for r in sim.trace.records if r.kind == "tx_start")
    expected = [c * cycle_s + off for c in range(cycles)
                for off in [0.0, slot_s] + [2 * slot_s + k * mini_s for k in range(20)]]
    assert len(starts) == len(expected) == 22 * cycles
    worst = max(abs(t - e) for t, e in zip(starts, expected))
    assert worst <= 0.5e-9 + 1e-12, worst


@pytest.mark.parametrize("rate", RATES)
def test_profinet_nrt_frames_fill_every_nrt_interval(rate):
    """A cycle of 100 bits of sync and 1000 of NRT, one link a -> rx, 100-bit
    frames: ten frames an NRT interval, the k-th k frame times after it
    opens, for 40 cycles. (At 3 Mbit/s this hung: a retry for an instant
    the grid had put in the past was scheduled at that instant again.)"""
    frame_s = 100 / rate
    cycle_s = 1100 / rate
    net, starts, box = saturate(lambda sim: ns.ProfinetIO(
        sim, "pn", rate, nrt_bits=1000, sync_bits=100, links=[["a", "rx"]]),
        ["a"], 400, 100, 41 * cycle_s)
    assert len(starts) == 400 and len(box) == 400
    worst = max(abs(t - ((j // 10) * cycle_s + frame_s + (j % 10) * frame_s))
                for j, t in enumerate(starts))
    assert worst <= 0.5e-9 + 1e-12, worst


@pytest.mark.parametrize("rate", RATES)
def test_profinet_irt_frames_keep_their_row_for_thousands_of_cycles(rate):
    """An IRT row 50 bit times into the IRT phase, 100 long, repeated every
    cycle (100 bits of sync, the row's 150, 1000 of NRT): after 3,000 cycles
    its frames still leave at ``c * cycle + sync + 50 bits`` (timed from
    now, each cycle added the grid's rounding: 1 us of drift by then at
    3 Mbit/s)."""
    sync_s, cycle_s = 100 / rate, 1250 / rate
    sim = ns.Simulation(seed=0)
    net = ns.ProfinetIO(sim, "pn", rate, nrt_bits=1000, sync_bits=100, links=[["a", "rx"]],
                        irt_schedule=[{"port": "io", "src": "a", "dst": "rx",
                                       "start_s": 50 / rate, "transmission_s": 100 / rate}])
    assert net.cycle_s == pytest.approx(cycle_s)
    nodes = {n: ns.Node(sim, n) for n in ["a", "rx"]}
    nodes["rx"].mailbox("io", ns.Register)
    net.send(nodes["a"], nodes["rx"], "io", 0, 100)
    with time_limit(60):
        sim.run(3000.5 * cycle_s)
    starts = [r.time_s for r in sim.trace.records if r.kind == "tx_start"]
    assert len(starts) == 3001          # cycles 0 .. 3000
    worst = max(abs(t - (c * cycle_s + sync_s + 50 / rate)) for c, t in enumerate(starts))
    assert worst <= 0.5e-9 + 1e-12, worst
