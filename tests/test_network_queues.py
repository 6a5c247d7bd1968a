"""The MACs' priority queue (netsim/networks/queues.py) gives heapq's order
on the same entries: checked on random pushes and pops, with orders that
mostly count up and sometimes come late (a frame held by a pre-processing
delay), and on a CAN bus whose senders' pre-processing delays make frames
reach arbitration out of their send order."""
from __future__ import annotations

import heapq

import numpy as np

import netsim as ns
from netsim.networks.queues import PriorityFifo


def test_pops_come_in_heapq_order():
    rng = np.random.default_rng(5)
    late_pushes = pops = 0
    for trial in range(200):
        fifo, heap = PriorityFifo(), []
        order = 0
        for _ in range(int(rng.integers(1, 80))):
            if heap and rng.random() < 0.4:
                assert fifo.head() == heap[0]
                assert fifo.pop() == heapq.heappop(heap)
                pops += 1
            else:
                order += 1
                late = rng.random() < 0.2 and order > 5
                o = order - int(rng.integers(1, 5)) + 0.5 if late else order
                late_pushes += late
                entry = (int(rng.integers(0, 4)), o, f"x{trial}.{order}")
                fifo.push(entry)
                heapq.heappush(heap, entry)
            assert len(fifo) == fifo.size == len(heap)
            assert fifo.first == (heap[0] if heap else None)    # kept after every change
        while heap:
            assert fifo.pop() == heapq.heappop(heap)
            assert fifo.first == (heap[0] if heap else None)
            pops += 1
        assert fifo.size == 0 and fifo.first is None
    assert late_pushes > 500 and pops > 5000      # both paths were taken, many times


def test_can_arbitrates_by_priority_then_send_order_after_pre_delays():
    """n0 sends first but waits 3 frame times in its pre-processing delay;
    n1's frames arrive meanwhile. Among equal priorities the smaller
    sequence number (the earlier send) wins; a smaller priority wins first."""
    sim = ns.Simulation(seed=0, trace=False)
    bus = ns.CANBus(sim, "bus", 1e6, truetime_timing=True,
                    pre_delay_s={"n0": 300e-6, "n1": 0.0})
    n0, n1, rx = ns.Node(sim, "n0"), ns.Node(sim, "n1"), ns.Node(sim, "rx")
    box = rx.mailbox("in", ns.Fifo, capacity=100)
    sent = []
    for k in range(4):                       # seq 1..4 from n0, priority 5
        sent.append(bus.send(n0, rx, "in", ("n0", k), 100, priority=5))
    for k in range(6):                       # seq 5..10 from n1, priority 5 then 4
        sent.append(bus.send(n1, rx, "in", ("n1", k), 100, priority=5 if k < 3 else 4))
    sim.run()
    got = [p.payload for p in box.take()]
    # at 0 only n1's six are queued: (4, 8), (4, 9), (4, 10) go first, one
    # 100-us frame each; at 300 us n0's four (5, 1..4) join n1's (5, 5..7),
    # pushed after them with smaller sequence numbers (the queue's late
    # path), and win, in send order; then n1's three
    assert got == [("n1", 3), ("n1", 4), ("n1", 5), ("n0", 0), ("n0", 1), ("n0", 2),
                   ("n0", 3), ("n1", 0), ("n1", 1), ("n1", 2)]
    assert [round(p.arrival_s * 1e6) for p in sent[:4]] == [400, 500, 600, 700]


def test_a_tdma_subclass_keeps_its_own_medium_free_hook():
    """TDMABus binds its slots' plan as the medium_free hook (a call fewer a
    frame); a subclass that overrides the hook must still have it called."""
    calls = []

    class Counting(ns.TDMABus):
        def medium_free(self) -> None:
            calls.append(self.sim.now)
            super().medium_free()

    sim = ns.Simulation(seed=0, trace=False)
    bus = Counting(sim, "bus", 1e6, slot_s=1e-3, schedule=["a"])
    a, rx = ns.Node(sim, "a"), ns.Node(sim, "rx")
    box = rx.mailbox("in", ns.Fifo, capacity=10)
    for k in range(3):
        bus.send(a, rx, "in", k, 100)
    sim.run()
    assert [p.payload for p in box.take()] == [0, 1, 2] and len(calls) == 3
    plain = ns.TDMABus(sim, "bus2", 1e6, slot_s=1e-3, schedule=["a"])
    assert plain.medium_free == plain.slots.plan and bus.medium_free != bus.slots.plan


def test_profinet_and_flexray_subclasses_keep_their_hooks():
    """PROFINET's links reuse nrt_start's last answer without a call, and
    FlexRay's transmit indexes the PHY's memo, but a subclass's own
    nrt_start, is_dynamic and minislots_of are still asked at every frame."""
    asked: list[str] = []

    class Pn(ns.ProfinetIO):
        def nrt_start(self, earliest_s: float, duration_s: float) -> float:
            asked.append("nrt_start")
            return super().nrt_start(earliest_s, duration_s)

    # 1 Mbit/s: 100-bit frames take 100 us; the cycle is 100 us of sync, then a
    # 1000-us NRT interval. Three frames sent at 0: the first try (at 0) is
    # answered 100 us and retried then; frame 1 starts at 100 us, 2 at 200, 3 at
    # 300 (each in the frame before it's end), so nrt_start is asked 4 times
    sim = ns.Simulation(seed=0, trace=False)
    pn = Pn(sim, "pn", 1e6, sync_bits=100, nrt_bits=1000, links=[["a", "rx"]])
    a, rx = ns.Node(sim, "a"), ns.Node(sim, "rx")
    box = rx.mailbox("in", ns.Fifo, capacity=10)
    for k in range(3):
        pn.send(a, rx, "in", k, 100)
    sim.run()
    assert [round(p.arrival_s * 1e6) for p in box.take()] == [200, 300, 400]
    assert asked == ["nrt_start"] * 4

    asked.clear()

    class Fr(ns.FlexRayBus):
        def is_dynamic(self, packet) -> bool:
            asked.append("is_dynamic")
            return True             # every frame in the dynamic segment

        def minislots_of(self, packet) -> int:
            asked.append("minislots_of")
            return super().minislots_of(packet)

    sim = ns.Simulation(seed=0, trace=False)
    fr = Fr(sim, "fr", 1e6, slot_bits=100, schedule=["a"], dynamic_schedule=["a"] * 4,
            minislot_bits=50, idle_bits=100)
    a, rx = ns.Node(sim, "a"), ns.Node(sim, "rx")
    box = rx.mailbox("in", ns.Fifo, capacity=10)
    for k in range(2):
        fr.send(a, rx, "in", k, 100)
    sim.run()
    # a owns the static slot, yet both frames went dynamic: the static slot
    # (0-100 us) stays empty, and a 100-bit frame takes two 50-bit minislots
    # from 100 us: frame 0 ends at 200 us, frame 1 at 300 us
    assert [round(p.arrival_s * 1e6) for p in box.take()] == [200, 300]
    assert asked == ["is_dynamic", "minislots_of"] * 2
