"""Kernel speed against bare SimPy, measured in the same run.

(a) message ping-pong between two nodes over an ideal network: each message
    is delivered through the event queue and releases a task on the receiving
    node, whose code sends the reply; beside it, the same ping-pong written
    with two SimPy processes and two Stores.
(b) a sampled control loop (LTI plant, periodic sensor, Gaussian network,
    event-triggered controller and actuator).

Prints messages (or periods) per wall second and the ratio bare/netsim.
Target: netsim's overhead over bare SimPy at most 3x on (a).
"""
from __future__ import annotations

import argparse
import gc
import time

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


def best_of(fn, repeat: int, *args) -> float:
    return max(fn(*args) for _ in range(repeat))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--messages", type=int, default=100_000)
    parser.add_argument("--periods", type=int, default=20_000)
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()

    bare = best_of(bare_simpy_pingpong, args.repeat, args.messages)
    print(f"(a) ping-pong, bare SimPy          : {bare:12,.0f} messages/s")
    # Fairness check: netsim raises the youngest GC threshold while running;
    # bare SimPy under the same setting.
    old = gc.get_threshold()
    gc.set_threshold(50_000, *old[1:])
    bare_gc = best_of(bare_simpy_pingpong, args.repeat, args.messages)
    gc.set_threshold(*old)
    print(f"(a) ping-pong, bare SimPy, same GC : {bare_gc:12,.0f} messages/s")
    bare = max(bare, bare_gc)
    for trace in (False, True):
        ours = best_of(netsim_pingpong, args.repeat, args.messages, trace)
        label = "trace on " if trace else "trace off"
        print(f"(a) ping-pong, netsim ({label})  : {ours:12,.0f} messages/s   "
              f"overhead bare/netsim = {bare / ours:.2f}x (target <= 3x)")
    for trace in (False, True):
        loop = best_of(netsim_loop, args.repeat, args.periods, trace)
        label = "trace on " if trace else "trace off"
        print(f"(b) sampled loop, netsim ({label}): {loop:12,.0f} periods/s "
              f"(~{5 * loop:,.0f} task jobs and packets/s)")


if __name__ == "__main__":
    main()
