"""Shared media under saturation: frames per CPU second, netsim against a bare
SimPy model of the same medium written plainly, in the same run.

Every sender has ``--frames`` frames of 100 bits queued at time 0 (saturation)
for one receiver; the medium delivers them all. Each bare model does the same
work with SimPy timeouts (and a Store for the switch), plain deques and
lists: it makes the same record per frame at its send (netsim's own
``Packet``, ``send_all``), queues it at its sender, carries it and sets its
arrival time into the receiver's list, so both sides build and hand over the
same objects: the same frames, in the same order, at the same times. Before
timing, each pair is checked to deliver the same packets, every field equal
(times to the nanosecond; ``deliveries``). What each pair compares:

- ``can``: 4 senders, 1 Mbit/s, TrueTime timing; bare: the lowest-numbered
  sender with a frame wins each arbitration.
- ``tdma``: 4 senders, slots of 10 frames; bare: each slot's owner sends the
  frames that fit, then the bus waits for the next slot.
- ``round_robin``: 4 senders, the token takes one frame time; bare: a turn is
  one frame (if any) then the token.
- ``csma_cd``: ONE sender (several would collide and back off at random):
  frames back to back; bare: a timeout per frame.
- ``fdma``: 4 senders with a quarter of the rate each; bare: one process per band.
- ``flexray``: static slots of 10 frames for n0 and n1, a dynamic segment of
  20 minislots (two per frame) owned n2, n2, n3, n3, ... and an idle segment;
  bare: one process walking each cycle's slots and minislots.
- ``profinet``: NRT frames on a star of links to the receiver, a cycle of a
  sync interval and 10 frames of NRT; bare: one process per link.
- ``switched``: switched Ethernet (not a SharedMedium in netsim: full-duplex
  links, but the switch's output port to the receiver is shared by all four
  senders); bare: one process per uplink, a Store and one process for the
  output port.
- ``wlan``: 802.11b DCF at 10 Mbit/s, ONE sender (deterministic but for its
  post-backoff), data frame, SIFS, ACK, DIFS and the backoff; bare: the same
  waits, the backoff drawn from the same seeded stream in the same order.
- ``zigbee``: 802.15.4 unslotted CSMA/CA, ONE sender: backoff, CCA, frame,
  turnaround, ACK; bare: the same waits, the same seeded stream.

One-sender media carry 4 x ``--frames`` frames, so every medium delivers the
same number. Timing: ``--repeat`` interleaved repetitions (bare, netsim,
bare, ...), CPU time (``time.process_time``) of building, sending and
running, medians; the bare models run under the GC setting netsim's run uses.
Prints frames/s of both and the ratio bare/netsim per medium (of the
medians), with the range of the repetitions' own ratios (each bare run and
the netsim run after it: how far the machine's load moved it), after bare
SimPy's ping-pong rate from the same run (the machine's yardstick,
``benchmarks/kernel.py``). Target: netsim at most 2x the bare model's time.
"""
from __future__ import annotations

import argparse
import gc
import statistics
import time
from collections import deque
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Callable, Iterable, Iterator

import numpy as np
import simpy

import netsim as ns
from netsim.networks import WLAN, DcfTiming, ZigBee
from netsim.core.messages import Packet
from netsim.core.seeding import spawn_key

RATE_BPS = 1e6
BITS = 100
FRAME_S = BITS / RATE_BPS
NODES = ["n0", "n1", "n2", "n3"]
#: Every delivered packet's fields (``deliveries``), in delivery order.
Deliveries = list[tuple]


@contextmanager
def netsim_gc() -> Iterator[None]:
    """The GC setting of ``Simulation.run``, for the bare models' runs."""
    old = gc.get_threshold()
    gc.set_threshold(max(old[0], 50_000), *old[1:])
    try:
        yield
    finally:
        gc.set_threshold(*old)


def run_bare(env: simpy.Environment) -> None:
    with netsim_gc():
        env.run()


# -- bare SimPy ---------------------------------------------------------------------------------
def send_all(senders: list[str], per_sender: int) -> dict[str, deque[Packet]]:
    """A plain model's sends at time 0, as ``netsim_run`` makes them: per
    sender in turn, ``per_sender`` packets of ``BITS`` to ``rx``'s port
    ``in``, numbered in send order, the sender's index as priority; each
    queued at its sender. The record is netsim's own :class:`Packet`, so both
    sides build the same object per frame (and set its ``arrival_s``)."""
    queues: dict[str, deque[Packet]] = {}
    seq = 0
    for i, node in enumerate(senders):
        queue = queues[node] = deque()
        for k in range(per_sender):
            seq += 1
            queue.append(Packet(seq, "bus", node, "rx", "in", k, BITS, i, 0.0))
    return queues


def bare_can(frames: int) -> list:
    env = simpy.Environment()
    queues = list(send_all(NODES, frames).values())   # priority = index
    delivered: list = []

    def bus():
        while True:
            ready = [q for q in queues if q]
            if not ready:
                return
            frame = ready[0].popleft()
            yield env.timeout(FRAME_S)
            frame.arrival_s = env.now
            delivered.append(frame)

    env.process(bus())
    run_bare(env)
    return delivered


TDMA_SLOT_S = 10 * FRAME_S


def bare_tdma(frames: int) -> list:
    env = simpy.Environment()
    queues = list(send_all(NODES, frames).values())
    delivered: list = []

    def bus():
        slot = 0
        while any(queues):
            q = queues[slot % len(NODES)]
            for _ in range(10):              # the frames that fit the slot
                if not q:
                    break
                frame = q.popleft()
                yield env.timeout(FRAME_S)
                frame.arrival_s = env.now
                delivered.append(frame)
            slot += 1
            if env.now < slot * TDMA_SLOT_S:
                yield env.timeout(slot * TDMA_SLOT_S - env.now)

    env.process(bus())
    run_bare(env)
    return delivered


def bare_round_robin(frames: int) -> list:
    env = simpy.Environment()
    queues = list(send_all(NODES, frames).values())
    delivered: list = []

    def bus():
        turn = 0
        while any(queues):
            q = queues[turn % len(NODES)]
            if q:
                frame = q.popleft()
                yield env.timeout(FRAME_S)
                frame.arrival_s = env.now
                delivered.append(frame)
            yield env.timeout(FRAME_S)       # passing the token
            turn += 1

    env.process(bus())
    run_bare(env)
    return delivered


def bare_csma_cd(frames: int) -> list:
    env = simpy.Environment()
    queue = send_all(["n0"], 4 * frames)["n0"]
    delivered: list = []

    def sender():
        while queue:
            frame = queue.popleft()
            yield env.timeout(FRAME_S)
            frame.arrival_s = env.now
            delivered.append(frame)

    env.process(sender())
    run_bare(env)
    return delivered


def bare_fdma(frames: int) -> list:
    env = simpy.Environment()
    delivered: list = []

    def band(queue: deque):
        while queue:
            frame = queue.popleft()
            yield env.timeout(4 * FRAME_S)   # a quarter of the rate
            frame.arrival_s = env.now
            delivered.append(frame)

    for queue in send_all(NODES, frames).values():
        env.process(band(queue))
    run_bare(env)
    return delivered


FR_SLOT_BITS, FR_MINISLOT_BITS, FR_IDLE_BITS = 10 * BITS, BITS // 2, BITS
FR_STATIC = ["n0", "n1"]
FR_DYNAMIC = ["n2", "n2", "n3", "n3"] * 5


def bare_flexray(frames: int) -> list:
    env = simpy.Environment()
    queues = send_all(NODES, frames)
    delivered: list = []
    slot_s, minislot_s = FR_SLOT_BITS / RATE_BPS, FR_MINISLOT_BITS / RATE_BPS
    static_s = len(FR_STATIC) * slot_s
    cycle_s = static_s + len(FR_DYNAMIC) * minislot_s + FR_IDLE_BITS / RATE_BPS

    def send_at(t: float, frame):
        if env.now < t:
            yield env.timeout(t - env.now)
        yield env.timeout(FRAME_S)
        frame.arrival_s = env.now
        delivered.append(frame)

    def bus():
        cycle = 0
        while any(queues.values()):
            start = cycle * cycle_s
            for i, owner in enumerate(FR_STATIC):        # 10 frames a static slot
                q = queues[owner]
                for j in range(FR_SLOT_BITS // BITS):
                    if q:
                        yield from send_at(start + i * slot_s + j * FRAME_S, q.popleft())
            k = 0
            while k < len(FR_DYNAMIC):                   # a frame takes two minislots
                q = queues[FR_DYNAMIC[k]]
                if q:
                    yield from send_at(start + static_s + k * minislot_s, q.popleft())
                    k += 2
                else:
                    k += 1
            cycle += 1

    env.process(bus())
    run_bare(env)
    return delivered


PN_SYNC_BITS, PN_NRT_BITS = BITS, 10 * BITS


def bare_profinet(frames: int) -> list:
    env = simpy.Environment()
    delivered: list = []
    cycle_s = (PN_SYNC_BITS + PN_NRT_BITS) / RATE_BPS

    def link(queue: deque):
        cycle = 0
        while queue:
            yield env.timeout(cycle * cycle_s + PN_SYNC_BITS / RATE_BPS - env.now)
            for _ in range(PN_NRT_BITS // BITS):       # the frames that fit the NRT interval
                if queue:
                    frame = queue.popleft()
                    yield env.timeout(FRAME_S)
                    frame.arrival_s = env.now
                    delivered.append(frame)
            cycle += 1

    for queue in send_all(NODES, frames).values():
        env.process(link(queue))
    run_bare(env)
    return delivered


def bare_switched(frames: int) -> list:
    env = simpy.Environment()
    delivered: list = []
    output = simpy.Store(env)          # the switch's port towards the receiver

    def uplink(queue: deque):
        while queue:
            frame = queue.popleft()
            yield env.timeout(FRAME_S)
            output.put(frame)

    def downlink():
        while True:
            frame = yield output.get()
            yield env.timeout(FRAME_S)
            frame.arrival_s = env.now
            delivered.append(frame)

    for queue in send_all(NODES, frames).values():
        env.process(uplink(queue))
    env.process(downlink())
    run_bare(env)
    return delivered


WLAN_RATE_BPS = 10e6
DCF = DcfTiming(WLAN_RATE_BPS, 20e-6, 10e-6, 50e-6, 31, 1023, 192e-6)


def same_stream(network: str) -> np.random.Generator:
    """The backoff stream netsim's network ``network`` draws from at seed 0."""
    seq = np.random.SeedSequence(entropy=0, spawn_key=spawn_key(f"net/{network}/backoff"))
    return np.random.Generator(np.random.PCG64(seq))


def bare_wlan(frames: int) -> list:
    env = simpy.Environment()
    rng = same_stream("wlan")
    t = DCF
    data_s = t.phy_header_s + (t.mac_header_bits + BITS) / t.rate_bps
    ack_s = t.phy_header_s + t.ack_bits / t.rate_bps
    queue = send_all(["n0"], 4 * frames)["n0"]
    delivered: list = []

    def station():
        while queue:                  # the first frame finds the medium idle: at once
            frame = queue.popleft()
            yield env.timeout(data_s)
            frame.arrival_s = env.now
            delivered.append(frame)
            yield env.timeout(t.sifs_s + ack_s)                  # SIFS, the ACK
            slots = int(rng.integers(0, t.cw_min + 1))           # post-backoff
            yield env.timeout(t.difs_s + slots * t.slot_s)

    env.process(station())
    run_bare(env)
    return delivered


ZB_RATE_BPS, ZB_HEADER_BITS, ZB_ACK_BITS = 250e3, 48, 40
ZB_PERIOD_S, ZB_CCA_S, ZB_TURNAROUND_S, ZB_MIN_BE = 320e-6, 128e-6, 192e-6, 3


def bare_zigbee(frames: int) -> list:
    env = simpy.Environment()
    rng = same_stream("zigbee")
    data_s = (ZB_HEADER_BITS + BITS) / ZB_RATE_BPS
    ack_s = (ZB_HEADER_BITS + ZB_ACK_BITS) / ZB_RATE_BPS
    queue = send_all(["n0"], 4 * frames)["n0"]
    delivered: list = []

    def station():
        while queue:
            frame = queue.popleft()
            slots = int(rng.integers(0, 2 ** ZB_MIN_BE))       # backoff, then CCA
            yield env.timeout(slots * ZB_PERIOD_S + ZB_CCA_S)
            yield env.timeout(data_s)
            frame.arrival_s = env.now
            delivered.append(frame)
            yield env.timeout(ZB_TURNAROUND_S + ack_s)          # turnaround, the ACK

    env.process(station())
    run_bare(env)
    return delivered


# -- netsim -------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Medium:
    """A benchmark pair: netsim's network, its senders, and the bare model."""

    make: Callable[[ns.Simulation], ns.Network]
    bare: Callable[[int], list]
    senders: tuple[str, ...] = tuple(NODES)


POSITIONS = {"n0": (0.0, 0.0), "rx": (1.0, 0.0)}

MEDIA: dict[str, Medium] = {
    "can": Medium(lambda sim: ns.CANBus(sim, "bus", RATE_BPS, truetime_timing=True), bare_can),
    "tdma": Medium(lambda sim: ns.TDMABus(sim, "bus", RATE_BPS, slot_s=TDMA_SLOT_S,
                                          schedule=NODES), bare_tdma),
    "round_robin": Medium(lambda sim: ns.RoundRobinBus(sim, "bus", RATE_BPS, nodes=NODES,
                                                       min_frame_bits=BITS), bare_round_robin),
    "csma_cd": Medium(lambda sim: ns.CSMACDBus(sim, "bus", RATE_BPS, min_frame_bits=BITS),
                      bare_csma_cd, ("n0",)),
    "fdma": Medium(lambda sim: ns.FDMABus(sim, "bus", RATE_BPS, nodes=NODES,
                                          shares=[0.25] * 4), bare_fdma),
    "flexray": Medium(lambda sim: ns.FlexRayBus(
        sim, "bus", RATE_BPS, slot_bits=FR_SLOT_BITS, schedule=FR_STATIC,
        dynamic_schedule=FR_DYNAMIC, minislot_bits=FR_MINISLOT_BITS,
        idle_bits=FR_IDLE_BITS), bare_flexray),
    "profinet": Medium(lambda sim: ns.ProfinetIO(
        sim, "bus", RATE_BPS, nrt_bits=PN_NRT_BITS, sync_bits=PN_SYNC_BITS,
        links=[[n, "rx"] for n in NODES]), bare_profinet),
    "switched": Medium(lambda sim: ns.SwitchedEthernet(sim, "bus", RATE_BPS), bare_switched),
    "wlan": Medium(lambda sim: WLAN(sim, "wlan", POSITIONS, rate_bps=WLAN_RATE_BPS),
                   bare_wlan, ("n0",)),
    "zigbee": Medium(lambda sim: ZigBee(sim, "zigbee", POSITIONS), bare_zigbee, ("n0",)),
}


def netsim_run(medium: Medium, frames: int) -> ns.Fifo:
    """Build, saturate and run the netsim network; the receiver's mailbox."""
    sim = ns.Simulation(seed=0, trace=False)
    net = medium.make(sim)
    nodes = [ns.Node(sim, n) for n in medium.senders]
    rx = ns.Node(sim, "rx")
    per_sender = frames * len(NODES) // len(nodes)
    box = rx.mailbox("in", ns.Fifo, capacity=per_sender * len(nodes))
    for i, node in enumerate(nodes):
        for k in range(per_sender):
            net.send(node, rx, "in", k, BITS, i)
    sim.run()
    return box


def deliveries(packets: Iterable[Packet]) -> Deliveries:
    """What a receiver got, in arrival order: every field of every packet
    (times in integer ns; the network's name aside, which differs)."""
    return [(round(p.arrival_s * 1e9), p.seq, p.src, p.dst, p.port, p.payload, p.size_bits,
             p.priority, round(p.send_time_s * 1e9)) for p in packets]


def check(name: str, frames: int) -> int:
    """Assert that both sides of ``name`` deliver the same frames at the same
    times in the same order; the number of frames."""
    medium = MEDIA[name]
    ours = deliveries(netsim_run(medium, frames).take())
    bare = deliveries(medium.bare(frames))
    assert len(ours) == frames * len(NODES), (name, len(ours))
    if ours != bare:
        first = next(i for i, (a, b) in enumerate(zip(ours, bare)) if a != b) \
            if len(ours) == len(bare) else min(len(ours), len(bare))
        raise AssertionError(f"{name}: netsim and bare SimPy differ from delivery {first}: "
                             f"{ours[first:first + 3]} against {bare[first:first + 3]}")
    return len(ours)


def cpu_s(fn: Callable, *args) -> float:
    t0 = time.process_time()
    fn(*args)
    return time.process_time() - t0


def main() -> None:
    import kernel      # benchmarks/kernel.py, beside this script

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=2000, help="frames per sender (of 4)")
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--media", nargs="*", default=list(MEDIA), choices=list(MEDIA))
    args = parser.parse_args()
    yardstick = kernel.pingpong_rate(messages=min(100_000, 50 * args.frames))
    print(f"bare SimPy ping-pong (the machine's yardstick): {yardstick:,.0f} messages/s")
    for name in args.media:
        medium = MEDIA[name]
        total = check(name, args.frames)
        bare_s, ours_s = [], []
        for _ in range(args.repeat):        # interleaved: a load change hits both alike
            bare_s.append(cpu_s(medium.bare, args.frames))
            ours_s.append(cpu_s(netsim_run, medium, args.frames))
        b = total / max(statistics.median(bare_s), 1e-9)
        o = total / max(statistics.median(ours_s), 1e-9)
        # each repetition's own ratio (its bare run and the netsim run right after
        # it): their spread shows how far the machine's load moved the figure
        pairs = [n / max(bs, 1e-9) for bs, n in zip(bare_s, ours_s)]
        print(f"{name:12s} bare SimPy {b:10.0f} frames/s   netsim {o:10.0f} frames/s   "
              f"overhead bare/netsim {b / o:4.2f}x (target <= 2x; repetitions "
              f"{min(pairs):.2f}-{max(pairs):.2f}x)")


if __name__ == "__main__":
    main()
