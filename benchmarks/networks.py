"""Shared media under saturation: frames per wall second, netsim against a bare
SimPy model of the same medium written plainly, in the same run.

Every sender has ``--frames`` frames of 100 bits queued at time 0 (saturation)
at 1 Mbit/s; the medium delivers them all. The bare models do the same work
(the same frames, the same order and times) with one SimPy process and plain
lists: CAN (the smallest priority wins each arbitration), TDMA (each slot's
owner sends the frames that fit), round robin (one frame a turn, then the
token). Medians of ``--repeat`` runs; prints frames/s and the ratio
bare/netsim. Target: at most 2x. CSMA/CD, FDMA, FlexRay, PROFINET and the
radios have no bare twin here yet.
"""
from __future__ import annotations

import argparse
import statistics
import time
from typing import Callable

import simpy

import netsim as ns

RATE_BPS = 1e6
BITS = 100
FRAME_S = BITS / RATE_BPS
NODES = ["n0", "n1", "n2", "n3"]


# -- bare SimPy ---------------------------------------------------------------------------------
def bare_can(frames: int) -> int:
    env = simpy.Environment()
    queues = {i: list(range(frames)) for i in range(len(NODES))}   # priority = node index
    delivered = []

    def bus():
        while any(queues.values()):
            winner = min(i for i, q in queues.items() if q)
            frame = queues[winner].pop(0)
            yield env.timeout(FRAME_S)
            delivered.append((winner, frame))

    env.process(bus())
    env.run()
    return len(delivered)


def bare_tdma(frames: int) -> int:
    env = simpy.Environment()
    slot_s = 10 * FRAME_S
    queues = [list(range(frames)) for _ in NODES]
    delivered = []

    def bus():
        slot = 0
        while any(queues):
            owner = slot % len(NODES)
            end = (slot + 1) * slot_s
            while queues[owner] and env.now + FRAME_S <= end + 1e-12:
                frame = queues[owner].pop(0)
                yield env.timeout(FRAME_S)
                delivered.append((owner, frame))
            slot += 1
            if env.now < slot * slot_s:
                yield env.timeout(slot * slot_s - env.now)

    env.process(bus())
    env.run()
    return len(delivered)


def bare_round_robin(frames: int) -> int:
    env = simpy.Environment()
    token_s = FRAME_S
    queues = [list(range(frames)) for _ in NODES]
    delivered = []

    def bus():
        turn = 0
        while any(queues):
            q = queues[turn % len(NODES)]
            if q:
                frame = q.pop(0)
                yield env.timeout(FRAME_S)
                delivered.append((turn % len(NODES), frame))
            yield env.timeout(token_s)
            turn += 1

    env.process(bus())
    env.run()
    return len(delivered)


# -- netsim -------------------------------------------------------------------------------------
def saturate(make: Callable[[ns.Simulation], ns.Network], frames: int) -> int:
    sim = ns.Simulation(seed=0, trace=False)
    net = make(sim)
    nodes = [ns.Node(sim, n) for n in NODES]
    rx = ns.Node(sim, "rx")
    rx.mailbox("in", ns.Fifo)
    for i, node in enumerate(nodes):
        for _ in range(frames):
            net.send(node, rx, "in", None, BITS, i)
    sim.run(1e9)
    return net.stats.delivered


MEDIA = {
    "can": (bare_can, lambda sim: ns.CANBus(sim, "bus", RATE_BPS, truetime_timing=True)),
    "tdma": (bare_tdma, lambda sim: ns.TDMABus(sim, "bus", RATE_BPS, slot_s=10 * FRAME_S,
                                               schedule=NODES)),
    "round_robin": (bare_round_robin, lambda sim: ns.RoundRobinBus(
        sim, "bus", RATE_BPS, nodes=NODES, min_frame_bits=BITS)),
}


def frames_per_s(run: Callable[[], int], repeat: int) -> float:
    rates = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        n = run()
        rates.append(n / (time.perf_counter() - t0))
    return statistics.median(rates)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=2000, help="frames per sender")
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    total = args.frames * len(NODES)
    for name, (bare, make) in MEDIA.items():
        assert bare(args.frames) == total == saturate(make, args.frames)
        b = frames_per_s(lambda: bare(args.frames), args.repeat)
        o = frames_per_s(lambda: saturate(make, args.frames), args.repeat)
        print(f"{name:12s} bare SimPy {b:10.0f} frames/s   netsim {o:10.0f} frames/s   "
              f"overhead bare/netsim {b / o:4.2f}x (target <= 2x)")


if __name__ == "__main__":
    main()
