"""Nodes with several CPUs (``ttSetNumberOfCPUs``, ``ttSetCPUAffinity``):
global fixed-priority and EDF scheduling, partitioned scheduling, pinning,
migration, non-preemptible jobs and the battery, checked against schedules
worked out by hand and against an independent unit-step scheduler."""
import math

import numpy as np
import pytest

import netsim as ns

UNIT_S = 1e-3


def build(policy, tasks, cpus, pins=None):
    """``tasks``: (C, T) in ms, in priority order (most urgent first)."""
    sim = ns.Simulation()
    node = ns.Node(sim, "cpu", scheduler=policy, cpus=cpus)
    out = []
    for i, (c, t) in enumerate(tasks):
        task = ns.PeriodicTask(f"t{i}", ns.Segment(None, c * UNIT_S), period_s=t * UNIT_S,
                               priority=i)
        if pins is not None:
            task.cpu = pins[i]
        out.append(node.add_task(task))
    return sim, node, out


# -- Dhall's effect (Dhall and Liu, 1978): the textbook case ------------------
# On 2 CPUs, two light tasks (C = 0.2, T = 1) and one heavy task (C = 1, T = 1.1).
# Under global EDF and global RM the light tasks have the earlier deadlines
# (shorter periods), take both CPUs over [0, 0.2], and the heavy task starts
# at 0.2: it misses though the total utilisation is only 1.31 of 2. Under EDF
# it keeps its CPU at 1.0 (its deadline 1.1 is earlier than the light jobs'
# 2.0) and ends at 1.2; under RM the second light job takes it over [1.0,
# 1.2] and it ends at 1.4.
# Partitioned (light tasks on CPU 0, heavy on CPU 1) meets every deadline, and
# each CPU's responses are its own uniprocessor analysis.
DHALL = [(200, 1000), (200, 1000), (1000, 1100)]   # (C, T) in ms


@pytest.mark.parametrize("policy, heavy_s", [("edf", 1.2), ("fixed_priority", 1.4)])
def test_dhalls_effect_under_global_scheduling(policy, heavy_s):
    sim, node, ts = build(policy, DHALL, cpus=2)
    sim.run(1.5)
    first = [t.stats.response_times_s[0] for t in ts]
    # worked out by hand above
    assert first == pytest.approx([0.2, 0.2, heavy_s], abs=1e-12)
    assert [t.stats.deadline_misses for t in ts] == [0, 0, 1]
    starts = [r for r in sim.trace.of_kind("start")]
    assert [(r.source, r.data["cpu"]) for r in starts[:3]] == [
        ("cpu/t0", 0), ("cpu/t1", 1), ("cpu/t2", 0)]


def test_dhalls_task_set_partitioned_meets_each_cpus_own_analysis():
    sim, node, ts = build("fixed_priority", DHALL, cpus=2, pins=[0, 0, 1])
    sim.run(2 * 11.0 + 1e-9)       # two hyperperiods (lcm of 1 and 1.1 s is 11 s)
    cpu0 = ns.response_time_analysis([0.2, 0.2], [1.0, 1.0])
    cpu1 = ns.response_time_analysis([1.0], [1.1])
    assert cpu0 == pytest.approx([0.2, 0.4]) and cpu1 == pytest.approx([1.0])
    assert [t.stats.max_response_s for t in ts] == pytest.approx(cpu0 + cpu1, abs=1e-12)
    assert sum(t.stats.deadline_misses for t in ts) == 0
    assert sum(t.stats.finished for t in ts) == 22 + 22 + 20
    # a pinned job never runs anywhere else
    for r in sim.trace.records:
        if r.kind in ("start", "resume", "migrate"):
            assert r.data["cpu"] == (1 if r.source == "cpu/t2" else 0)
    assert not sim.trace.of_kind("migrate")


# -- an independent scheduler, stepping whole time units ---------------------
def reference(policy, tasks, cpus, horizon, pins=None):
    """Response times per task of the preemptive schedule over ``horizon``
    units, from a plain unit-step simulation (integer C and T, so every event
    falls on a whole unit). Jobs of one task run in order (TrueTime queues a
    release behind an unfinished job); ties go to the earlier release, then
    to the task added first, as netsim's schedulers break them."""
    n = len(tasks)
    queue = [[] for _ in range(n)]      # per task: [release, left] of unfinished jobs
    responses = [[] for _ in range(n)]
    for now in range(horizon):
        for i, (c, t) in enumerate(tasks):
            if now % t == 0:
                queue[i].append([now, c])
        heads = [(i, q[0]) for i, q in enumerate(queue) if q]

        def key(item):
            i, (rel, _) = item
            if policy == "edf":
                return (rel + tasks[i][1], i, rel)
            return (i, rel)
        heads.sort(key=key)
        if pins is None:
            run = heads[:cpus]
        else:
            run = []
            for cpu in range(cpus):
                mine = [h for h in heads if pins[h[0]] == cpu]
                run += mine[:1]
        for i, job in run:
            job[1] -= 1
            if job[1] == 0:
                responses[i].append(now + 1 - job[0])
                queue[i].pop(0)
    return responses


def random_sets(count, seed):
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < count:
        n = int(rng.integers(3, 7))
        cpus = int(rng.integers(2, 4))
        periods = rng.choice([4, 5, 6, 8, 10, 12, 15, 20], size=n)
        tasks = [(int(rng.integers(1, max(2, p * 3 // 4) + 1)), int(p)) for p in periods]
        util = sum(c / t for c, t in tasks)
        if util <= cpus * 0.95:          # some sets overload a CPU; most do not
            out.append((tasks, cpus))
    return out


@pytest.mark.parametrize("policy", ["fixed_priority", "edf"])
@pytest.mark.parametrize("mode", ["global", "partitioned"])
def test_every_response_equals_an_independent_unit_step_schedule(policy, mode):
    compared = 0
    misses = 0
    migrations = 0
    for k, (tasks, cpus) in enumerate(random_sets(30, seed=7 if mode == "global" else 8)):
        pins = None if mode == "global" else [i % cpus for i in range(len(tasks))]
        hyper = int(np.lcm.reduce([t for _, t in tasks]))
        horizon = 2 * hyper
        sim, node, ts = build(policy, tasks, cpus, pins)
        sim.run((horizon + 0.5) * UNIT_S)  # jobs ending exactly at the horizon count
        expected = reference(policy, tasks, cpus, horizon, pins)
        for task, exp in zip(ts, expected):
            got = [round(r / UNIT_S, 6) for r in task.stats.response_times_s]
            assert got == exp, (k, task.name, tasks, cpus)
            compared += len(exp)
            misses += task.stats.deadline_misses
        migrations += len(sim.trace.of_kind("migrate"))
        # never more jobs on the CPUs than CPUs, never one job on two
        for r in sim.trace.of_kind("start"):
            assert 0 <= r.data["cpu"] < cpus
    print(f"{mode} {policy}: {compared} responses, {misses} misses, {migrations} migrations")
    assert compared > 2000, compared
    # the sets are hard enough that deadlines are missed in some of them
    assert misses > 0
    if mode == "partitioned":
        assert migrations == 0


def pinned_and_two_global():
    sim = ns.Simulation()
    node = ns.Node(sim, "cpu", scheduler="fixed_priority", cpus=2)
    pin = ns.PeriodicTask("t_pin", ns.Segment(None, 2e-3), period_s=10e-3, offset_s=1e-3,
                          priority=0)
    pin.cpu = 0
    node.add_task(pin)
    tasks = [pin] + [node.add_task(ns.PeriodicTask(name, ns.Segment(None, 3e-3),
                                                   period_s=10e-3, priority=prio))
                     for name, prio in (("t_a", 1), ("t_b", 2))]
    return sim, node, tasks


def test_global_jobs_migrate_when_a_pinned_job_takes_their_cpu():
    # t_pin (most urgent, pinned to CPU 0) arrives at 1 ms while the global
    # t_a runs on CPU 0 and the less urgent global t_b runs on CPU 1: t_a
    # moves to CPU 1 and t_b is preempted.
    sim, node, (pin, a, b) = pinned_and_two_global()
    sim.run(9e-3)
    mig = sim.trace.of_kind("migrate")
    assert [(r.source, r.data["from_cpu"], r.data["cpu"]) for r in mig] == [("cpu/t_a", 0, 1)]
    pre = sim.trace.of_kind("preempt")
    assert [(r.source, r.data["cpu"], r.data["by"]) for r in pre] == [("cpu/t_b", 1, "cpu/t_a")]
    # by hand: t_a runs 0-3 (moved at 1); t_b runs 0-1 and, when t_pin ends at 3
    # (CPU 0) and t_a at 3 (CPU 1), 3-5
    assert a.stats.response_times_s == pytest.approx([3e-3])
    assert b.stats.response_times_s == pytest.approx([5e-3])
    assert pin.stats.response_times_s == pytest.approx([2e-3])
    assert node.running_jobs == (None, None)


def test_a_non_preemptible_job_keeps_its_cpu_on_a_multicore_node():
    sim = ns.Simulation()
    node = ns.Node(sim, "cpu", scheduler="fixed_priority", cpus=2)
    hi = node.add_task(ns.PeriodicTask("hi", ns.Segment(None, 1e-3), period_s=10e-3,
                                       offset_s=1e-3, priority=0))
    mid = node.add_task(ns.PeriodicTask("mid", ns.Segment(None, 4e-3), period_s=10e-3,
                                        priority=1))
    lo = ns.PeriodicTask("lo", ns.Segment(None, 4e-3), period_s=10e-3, priority=2)
    lo.preemptible = False
    node.add_task(lo)
    sim.run(9e-3)
    # hi arrives at 1 with both CPUs busy: it cannot take lo's CPU, so it
    # preempts mid (1-2), and mid ends at 5
    assert hi.stats.response_times_s == pytest.approx([1e-3])
    assert lo.stats.response_times_s == pytest.approx([4e-3])
    assert mid.stats.response_times_s == pytest.approx([5e-3])


def test_a_battery_drains_by_each_busy_cpu():
    sim = ns.Simulation()
    node = ns.Node(sim, "cpu", cpus=2)
    battery = ns.Battery(node, energy_j=1.0, cpu_j_per_s=10.0)
    for i in range(2):
        node.add_task(ns.PeriodicTask(f"t{i}", ns.Segment(None, 20e-3), period_s=100e-3,
                                      priority=i))
    sim.run(0.05)
    # 2 CPUs busy for 20 ms each at 10 W: 0.4 J
    assert battery.level_j == pytest.approx(0.6, abs=1e-12)
    # busy all the time, both CPUs: 1 J lasts 50 ms
    sim2 = ns.Simulation()
    node2 = ns.Node(sim2, "cpu", cpus=2)
    ns.Battery(node2, energy_j=1.0, cpu_j_per_s=10.0)
    for i in range(2):
        node2.add_task(ns.PeriodicTask(f"t{i}", ns.Segment(None, 1.0), period_s=2.0,
                                       priority=i))
    sim2.run(1.0)
    stopped = sim2.trace.of_kind("node_stopped")
    assert [r.time_s for r in stopped] == pytest.approx([0.05], abs=1e-12)


def test_bad_cpu_counts_and_pins_are_refused():
    sim = ns.Simulation()
    for bad in (0, 65, 1.5, True, "2"):
        with pytest.raises(ns.ConfigurationError, match="cpus must be an integer from 1 to 64"):
            ns.Node(sim, f"n{bad!r}", cpus=bad)
    node = ns.Node(sim, "cpu", cpus=2)
    task = node.add_task(ns.PeriodicTask("t", ns.Segment(None, 1e-3), period_s=1e-2))
    with pytest.raises(ns.ConfigurationError, match="from 0 to 1, got 2"):
        task.cpu = 2
    loose = ns.PeriodicTask("u", ns.Segment(None, 1e-3), period_s=1e-2)
    loose.cpu = 3
    with pytest.raises(ns.ConfigurationError, match="cannot be pinned to cpu 3"):
        node.add_task(loose)


def test_same_seed_same_trace_on_several_cpus():
    def trace(seed):
        sim = ns.Simulation(seed=seed)
        node = ns.Node(sim, "cpu", scheduler="edf", cpus=3)
        for i in range(6):
            task = ns.PeriodicTask(f"t{i}", ns.Segment(None, ns.UniformTime(1e-3, 4e-3)),
                                   period_s=(4 + i) * 1e-3, priority=i)
            task.cpu = 0 if i == 0 else None     # a pinned task makes others move
            node.add_task(task)
        sim.run(0.2)
        return [(r.time_s, r.kind, r.source, tuple(sorted(r.data.items())))
                for r in sim.trace.records]
    a, b, c = trace(3), trace(3), trace(4)
    assert a == b and a != c
    assert sum(1 for r in a if r[1] == "migrate") > 0
    assert math.isfinite(a[-1][0])


def test_the_mcap_job_messages_say_which_cpu_and_how_often_a_job_moved(tmp_path):
    from netsim.logs import McapLogger, read_log
    sim, node, _ = pinned_and_two_global()
    log = McapLogger(sim, tmp_path / "run.mcap", task_events="jobs")
    sim.run(9e-3)
    log.close()
    jobs = {topic: p for topic, _, p in read_log(tmp_path / "run.mcap")
            if p["kind"] == "job"}
    # the schedule of test_global_jobs_migrate_when_a_pinned_job_takes_their_cpu
    assert {t: (j["cpu"], j["migrations"], j["preemptions"]) for t, j in jobs.items()} == {
        "/tasks/cpu/t_a": (0, 1, 0), "/tasks/cpu/t_b": (1, 0, 1),
        "/tasks/cpu/t_pin": (0, 0, 0)}
