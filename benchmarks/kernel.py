"""Kernel speed against bare SimPy, measured in the same run.

(a) message ping-pong between two nodes over an ideal network: each message
    is delivered through the event queue and releases a task on the receiving
    node, whose code sends the reply; beside it, the same ping-pong written
    with two SimPy processes and two Stores.
(b) a sampled control loop (LTI plant, periodic sensor, Gaussian network,
    event-triggered controller and actuator).
(c) 1,000 periodic tasks over 10 nodes under preemptive fixed priority
    (rate monotonic, 90 % utilisation per node), against the same schedule
    written plainly in SimPy: one process per task, a PreemptiveResource per
    CPU, a preempted job requesting the CPU again for what is left. Both
    must give the same jobs and response times; CPU time (process_time).

Both sides run the same number of times, interleaved (bare, netsim, bare,
...), and the medians are compared; bare SimPy runs with netsim's GC
setting too. (a) and (c) are timed in CPU time (``time.process_time``),
(b) in wall time. (a)'s overhead is the median over rounds of each round's
bare/netsim (paired: this VM was seen to halve bare SimPy's rate for a
while, which moved a ratio of medians between 1.2x and 2.2x). Prints
messages (or periods) per second and the ratio bare/netsim. Targets:
netsim with the trace on at most 2x bare SimPy on (a), at most 2x on (c).

With the trace on, every record of (a) (five a message: sent, delivered,
release, start, finish) is kept in memory, as a flat row that becomes a
``TraceRecord`` when ``sim.trace.records`` is read (``netsim/core/trace.py``).
That read is not part of the run; (a) prints its cost per record after.
"""
from __future__ import annotations

import argparse
import gc
import time
from typing import Callable

import numpy as np
import simpy

import netsim as ns


def bare_simpy_pingpong(n_messages: int, clock: Callable[[], float] = time.perf_counter
                        ) -> float:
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
    t0 = clock()
    env.run()
    wall = clock() - t0
    assert count[0] == n_messages
    return n_messages / wall


def netsim_pingpong(n_messages: int, trace: bool,
                    clock: Callable[[], float] = time.perf_counter) -> float:
    return _pingpong(n_messages, trace, clock)[0]


def read_records_us(n_messages: int) -> tuple[float, int]:
    """The ping-pong with the trace on, then its records read once
    (``sim.trace.records``: the stored rows become ``TraceRecord``
    objects): microseconds per record of that read (not part of the run's
    time above), and the number of records."""
    _, sim = _pingpong(n_messages, True)
    t0 = time.perf_counter()
    n = len(sim.trace.records)
    return 1e6 * (time.perf_counter() - t0) / n, n


def _pingpong(n_messages: int, trace: bool, clock: Callable[[], float] = time.perf_counter
              ) -> tuple[float, ns.Simulation]:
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
    t0 = clock()
    sim.run()
    wall = clock() - t0
    assert count[0] == n_messages, count[0]
    return n_messages / wall, sim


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


def task_set(n_tasks: int) -> list[tuple[int, float, float]]:
    """(priority, period, execution time) of one node's tasks: periods 10 to
    55 ms, C = 0.9 T / n, priorities rate monotonic (ties by index)."""
    periods = [0.010 + 0.005 * (i % 10) for i in range(n_tasks)]
    order = sorted(range(n_tasks), key=lambda i: (periods[i], i))
    prio = {i: rank for rank, i in enumerate(order)}
    return [(prio[i], periods[i], 0.9 * periods[i] / n_tasks) for i in range(n_tasks)]


def bare_simpy_fp(n_nodes: int, tasks: list, horizon_s: float) -> tuple[float, int, float]:
    env = simpy.Environment()
    done = [0, 0.0]

    def task(cpu: simpy.PreemptiveResource, prio: int, period_s: float, c_s: float):
        k = 0
        while True:
            release = k * period_s
            if release > env.now:
                yield env.timeout(release - env.now)
            left = c_s
            while left > 1e-12:
                start = None
                with cpu.request(priority=prio) as req:
                    try:
                        yield req
                        start = env.now
                        yield env.timeout(left)
                        left = 0.0
                    except simpy.Interrupt:
                        # preempted: running since start, or granted and taken back at once
                        if start is not None:
                            left -= env.now - start
            done[0] += 1
            done[1] += env.now - release
            k += 1

    for _ in range(n_nodes):
        cpu = simpy.PreemptiveResource(env, capacity=1)
        for prio, period_s, c_s in tasks:
            env.process(task(cpu, prio, period_s, c_s))
    t0 = time.process_time()
    env.run(until=horizon_s)
    return time.process_time() - t0, done[0], done[1]


def netsim_fp(n_nodes: int, tasks: list, horizon_s: float) -> tuple[float, int, float]:
    sim = ns.Simulation(seed=0, trace=False)
    all_tasks = []
    for k in range(n_nodes):
        node = ns.Node(sim, f"cpu{k}")
        for i, (prio, period_s, c_s) in enumerate(tasks):
            all_tasks.append(node.add_task(ns.PeriodicTask(
                f"t{i}", ns.Segment(None, c_s), period_s, priority=prio)))
    t0 = time.process_time()
    sim.run(horizon_s)
    wall = time.process_time() - t0
    return (wall, sum(t.stats.finished for t in all_tasks),
            sum(sum(t.stats.response_times_s) for t in all_tasks))


def interleaved(contenders: dict, repeat: int) -> dict[str, float]:
    """Each contender run ``repeat`` times, in turns (a load change on the
    machine hits them alike); the median rate of each."""
    return {k: float(np.median(v)) for k, v in interleaved_runs(contenders, repeat).items()}


def interleaved_runs(contenders: dict, repeat: int) -> dict[str, list[float]]:
    """Each contender's rates of ``repeat`` rounds, every contender once per round."""
    rates: dict[str, list[float]] = {k: [] for k in contenders}
    for _ in range(repeat):
        for label, (fn, args) in contenders.items():
            rates[label].append(fn(*args))
    return rates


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
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--tasks", type=int, default=1000, help="(c): tasks over 10 nodes")
    parser.add_argument("--horizon", type=float, default=1.0, help="(c): simulated seconds")
    args = parser.parse_args()
    if args.repeat < 1 or args.messages < 2 or args.periods < 1 or args.tasks < 10 \
            or not args.horizon > 0:
        parser.error("--repeat >= 1, --messages >= 2, --periods >= 1, --tasks >= 10 and "
                     "--horizon > 0")
    n = args.messages
    print(f"(a) compares the same {n:,} messages of a two-player ping-pong: bare SimPy "
          "(two processes, two Stores) against netsim (two nodes, an ideal network, event "
          f"tasks); CPU time, {args.repeat} rounds of one run each, in turn; rates are "
          "medians, and the overhead is the median of each round's bare/netsim")
    old = gc.get_threshold()

    def bare_same_gc(m: int) -> float:
        # netsim raises the youngest GC threshold while running: bare SimPy gets it too
        gc.set_threshold(50_000, *old[1:])
        try:
            return bare_simpy_pingpong(m, time.process_time)
        finally:
            gc.set_threshold(*old)

    cpu = time.process_time
    runs = interleaved_runs({"bare": (bare_simpy_pingpong, (n, cpu)),
                             "bare_gc": (bare_same_gc, (n,)),
                             "off": (netsim_pingpong, (n, False, cpu)),
                             "on": (netsim_pingpong, (n, True, cpu))}, args.repeat)
    r = {k: float(np.median(v)) for k, v in runs.items()}
    # paired: a round's runs follow each other within seconds, and a slower
    # spell of the machine (seen to halve bare SimPy's rate) hits both alike
    rounds = {k: [b / x for b, x in zip(runs["bare_gc"], runs[k])] for k in ("off", "on")}
    paired = {k: float(np.median(v)) for k, v in rounds.items()}
    print(f"(a) ping-pong, bare SimPy          : {r['bare']:12,.0f} messages/s")
    print(f"(a) ping-pong, bare SimPy, same GC : {r['bare_gc']:12,.0f} messages/s "
          "(the baseline below)")
    bare = r["bare_gc"]
    for key, label in (("off", "trace off"), ("on", "trace on ")):
        print(f"(a) ping-pong, netsim ({label})  : {r[key]:12,.0f} messages/s   "
              f"overhead bare/netsim = {paired[key]:.2f}x (target <= 2x with the trace on; "
              f"rounds {min(rounds[key]):.2f}-{max(rounds[key]):.2f}x; ratio of the medians "
              f"{bare / r[key]:.2f}x)")
    read_us, n_records = read_records_us(n)
    print(f"(a) reading the trace-on run's {n_records:,} records afterwards (sim.trace.records, "
          f"rows become TraceRecords; not in the times above): {read_us:.2f} us per record")
    loops = interleaved({"off": (netsim_loop, (args.periods, False)),
                         "on": (netsim_loop, (args.periods, True))}, args.repeat)
    for key, label in (("off", "trace off"), ("on", "trace on ")):
        print(f"(b) sampled loop, netsim ({label}): {loops[key]:12,.0f} periods/s "
              f"(~{5 * loops[key]:,.0f} task jobs and packets/s)")
    tasks = task_set(max(1, args.tasks // 10))
    # interleaved (bare, netsim, bare, ...), CPU time, medians: a load change hits both
    runs: dict[str, list[tuple[float, int, float]]] = {"bare": [], "ours": []}
    for _ in range(args.repeat):
        runs["bare"].append(bare_simpy_fp(10, tasks, args.horizon))
        runs["ours"].append(netsim_fp(10, tasks, args.horizon))
    bare_wall, bare_jobs, bare_resp = sorted(runs["bare"])[args.repeat // 2]
    ours_wall, ours_jobs, ours_resp = sorted(runs["ours"])[args.repeat // 2]
    same = bare_jobs == ours_jobs and abs(bare_resp - ours_resp) <= 1e-6 * max(bare_resp, 1)
    print(f"(c) {10 * len(tasks)} FP tasks on 10 nodes, {args.horizon:g} s, {args.repeat} "
          f"interleaved repetitions, median CPU time: bare SimPy {bare_wall:.3f} s, netsim "
          f"{ours_wall:.3f} s ({ours_jobs:,} jobs, same schedule: {'yes' if same else 'NO'}), "
          f"ratio netsim/bare = {ours_wall / bare_wall:.2f}x (target <= 2x)")

if __name__ == "__main__":
    main()
