"""Kernel speed against bare SimPy, measured in the same run.

(a) message ping-pong between two nodes over an ideal network: each message
    is delivered through the event queue and releases a task on the receiving
    node, whose code sends the reply; beside it, the same ping-pong written
    with two SimPy processes and two Stores.
(b) a sampled control loop (LTI plant, periodic sensor, Gaussian network,
    event-triggered controller and actuator).

Both sides run the same number of times, interleaved (bare, netsim, bare,
...), and the medians are compared; bare SimPy runs with netsim's GC
setting too. Prints messages (or periods) per wall second and the ratio
bare/netsim. Target: netsim with the trace on at most 2x bare SimPy on (a).
"""
from __future__ import annotations

import argparse
import gc
import time

import numpy as np
import simpy

import netsim as ns


def bare_simpy_pingpong(n_messages: int) -> float:
    env = simpy.Environment()
    box_a, box_b = simpy.Store(env), simpy.Store(env)
    count = [0]

    def player(inbox: simpy.Store, outbox: simpy.Store):
        while True:
            msg = yield inbox.get()
            count[0] += 1
            if count[0] >= n_messages:
                return
            yield outbox.put(msg + 1)

    env.process(player(box_a, box_b))
    env.process(player(box_b, box_a))
    box_a.put(0)
    t0 = time.perf_counter()
    env.run()
    wall = time.perf_counter() - t0
    assert count[0] == n_messages
    return n_messages / wall


def netsim_pingpong(n_messages: int, trace: bool) -> float:
    sim = ns.Simulation(seed=0, trace=trace)
    net = ns.IdealNetwork(sim, "net")
    a, b = ns.Node(sim, "a"), ns.Node(sim, "b")
    count = [0]

    def reply(other: ns.Node):
        def code(job: ns.Job) -> None:
            count[0] += 1
            if count[0] < n_messages:
                net.send(job.node, other, "in", job.message.payload + 1)
        return code

    a.add_task(ns.EventTask("player", reply(b), triggers=["in"]))
    b.add_task(ns.EventTask("player", reply(a), triggers=["in"]))
    sim.call_at(0.0, ns.Phase.RELEASE, net.send, b, a, "in", 0)
    t0 = time.perf_counter()
    sim.run()
    wall = time.perf_counter() - t0
    assert count[0] == n_messages, count[0]
    return n_messages / wall


def netsim_loop(periods: int, trace: bool) -> float:
    sim = ns.Simulation(seed=0, trace=trace)
    plant = ns.LTIPlant(sim, "plant", [[0, 1], [-2, -0.5]], [[0], [1]], x0=[1, 0])
    ns.networked_loop(sim, plant, ns.StaticGain([[2.0, 1.0]]), 0.1,
                      sensor_network=ns.GaussianDelayNetwork(sim, "uwb", mean_s=0.03, std_s=0.01),
                      actuator_network=ns.IdealNetwork(sim, "bt"))
    t0 = time.perf_counter()
    sim.run(periods * 0.1)
    wall = time.perf_counter() - t0
    return periods / wall


def interleaved(contenders: dict, repeat: int) -> dict[str, float]:
    """Each contender run ``repeat`` times, in turns (a load change on the
    machine hits them alike); the median rate of each."""
    rates: dict[str, list[float]] = {k: [] for k in contenders}
    for _ in range(repeat):
        for label, (fn, args) in contenders.items():
            rates[label].append(fn(*args))
    return {k: float(np.median(v)) for k, v in rates.items()}


def pingpong_rate(messages: int = 100_000, repeat: int = 3) -> float:
    """Bare SimPy's ping-pong rate on this machine now (messages/s, median of
    ``repeat``, under netsim's GC setting): the yardstick other benchmarks
    print beside their speed."""
    old = gc.get_threshold()
    gc.set_threshold(50_000, *old[1:])
    try:
        return float(np.median([bare_simpy_pingpong(messages) for _ in range(repeat)]))
    finally:
        gc.set_threshold(*old)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--messages", type=int, default=100_000)
    parser.add_argument("--periods", type=int, default=20_000)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    n = args.messages
    print(f"(a) compares the same {n:,} messages of a two-player ping-pong: bare SimPy "
          "(two processes, two Stores) against netsim (two nodes, an ideal network, event "
          f"tasks); {args.repeat} interleaved repetitions each, medians")
    old = gc.get_threshold()

    def bare_same_gc(m: int) -> float:
        # netsim raises the youngest GC threshold while running: bare SimPy gets it too
        gc.set_threshold(50_000, *old[1:])
        try:
            return bare_simpy_pingpong(m)
        finally:
            gc.set_threshold(*old)

    r = interleaved({"bare": (bare_simpy_pingpong, (n,)), "bare_gc": (bare_same_gc, (n,)),
                     "off": (netsim_pingpong, (n, False)), "on": (netsim_pingpong, (n, True))},
                    args.repeat)
    print(f"(a) ping-pong, bare SimPy          : {r['bare']:12,.0f} messages/s")
    print(f"(a) ping-pong, bare SimPy, same GC : {r['bare_gc']:12,.0f} messages/s "
          "(the baseline below)")
    bare = r["bare_gc"]
    for key, label in (("off", "trace off"), ("on", "trace on ")):
        print(f"(a) ping-pong, netsim ({label})  : {r[key]:12,.0f} messages/s   "
              f"overhead bare/netsim = {bare / r[key]:.2f}x (target <= 2x with the trace on)")
    loops = interleaved({"off": (netsim_loop, (args.periods, False)),
                         "on": (netsim_loop, (args.periods, True))}, args.repeat)
    for key, label in (("off", "trace off"), ("on", "trace on ")):
        print(f"(b) sampled loop, netsim ({label}): {loops[key]:12,.0f} periods/s "
              f"(~{5 * loops[key]:,.0f} task jobs and packets/s)")


if __name__ == "__main__":
    main()
