"""Segment code that steers its own job (TrueTime's code functions): returned
execution times, FINISHED, set_next_segment, sleep and sleep_until, kill;
task attributes changed while running (ttSetPeriod, ttSetPriority,
ttSetDeadline, ttSetWCET, ttSetAbsDeadline)."""
import math

import pytest

import netsim as ns


def one_node(scheduler="fixed_priority", **kw):
    sim = ns.Simulation()
    return sim, ns.Node(sim, "cpu", scheduler=scheduler, **kw)


def finish_times(sim, source):
    return [r.time_s for r in sim.trace.of_kind("finish") if r.source == source]


def test_code_returns_its_execution_time_and_finished_ends_the_job():
    sim, node = one_node()
    ran = []

    def first(job):
        ran.append("first")
        return 0.003 if job.index == 0 else ns.FINISHED

    def second(job):
        ran.append("second")
        return -1        # TrueTime's "finished": no time

    t = node.add_task(ns.PeriodicTask("t", [ns.Segment(first, ns.RETURNED),
                                            ns.Segment(second, ns.RETURNED)], period_s=0.01))
    sim.run(0.015)
    # job 0: 3 ms returned, then the second segment ends it;
    # job 1: FINISHED in its first segment, the second never runs
    assert t.stats.response_times_s == [pytest.approx(0.003), 0.0]
    assert ran == ["first", "second", "first"]
    # outside RETURNED segments a returned number is not a time: the model's 1 ms
    sim, node = one_node()
    t = node.add_task(ns.PeriodicTask("t", ns.Segment(lambda j: 7, 0.001), period_s=1.0))
    sim.run(0.5)
    assert t.stats.response_times_s == [pytest.approx(0.001)]
    # a RETURNED segment whose code returns nothing is an error, not a silent 0
    sim, node = one_node()
    node.add_task(ns.PeriodicTask("t", ns.Segment(lambda j: None, ns.RETURNED), period_s=1.0))
    with pytest.raises(ns.SimulationError, match="not an execution time"):
        sim.run(0.5)


def test_set_next_segment_loops_and_branches():
    sim, node = one_node()

    def body(job):
        job.data["n"] = job.data.get("n", 0) + 1
        if job.data["n"] < 4:
            job.set_next_segment(0)      # loop: 4 passes of 2 ms
        else:
            job.set_next_segment(2)      # branch over segment 1

    skipped = []
    t = node.add_task(ns.PeriodicTask("loop", [ns.Segment(body, 0.002),
                                               ns.Segment(lambda j: skipped.append(1), 0.1),
                                               ns.Segment(None, 0.001)], period_s=1.0))
    sim.run(0.5)
    assert t.stats.response_times_s == [pytest.approx(4 * 0.002 + 0.001)]
    assert skipped == []
    with pytest.raises(ValueError, match="no segment 5"):
        ns.Job(t, 0, 0, 0.0, None).set_next_segment(5)      # 3 segments: 0..3 only


def test_sleeping_job_gives_up_the_cpu():
    """A (priority 1) sleeps 5 ms at its start, then runs 1 ms; B (priority 2,
    3 ms) runs while A sleeps: B ends at 3 ms, A at 5 + 1 = 6 ms."""
    sim, node = one_node()
    a = node.add_task(ns.PeriodicTask("a", [ns.Segment(lambda j: j.sleep(0.005), 0.001)],
                                      period_s=1.0, priority=1))
    b = node.add_task(ns.PeriodicTask("b", ns.Segment(None, 0.003), period_s=1.0, priority=2))
    sim.run(0.5)
    assert a.stats.response_times_s == [pytest.approx(0.006)]
    assert b.stats.response_times_s == [pytest.approx(0.003)]
    assert [r.kind for r in sim.trace if r.source == "cpu/a"] == \
        ["release", "start", "block", "wake", "resume", "finish"]


def test_sleep_until_loop_is_a_periodic_task():
    """TrueTime's servo implementation 3: one job that samples, computes 2 ms,
    outputs, sleeps until the next period and loops; outputs come 2 ms after
    each sampling instant k * 6 ms."""
    sim, node = one_node()
    h = 0.006
    samples, outputs = [], []

    def sample(job):
        samples.append(job.now)

    def output(job):
        outputs.append(job.now)
        job.data["t"] = job.data.get("t", 0.0) + h
        job.sleep_until(job.data["t"])

    task = node.add_task(ns.EventTask("pid", [ns.Segment(sample, 0.002), ns.Segment(output),
                                              ns.Segment(lambda j: j.set_next_segment(0))]))
    sim.call_at(0.0, ns.Phase.RELEASE, task.trigger)
    sim.run(0.1)
    assert samples == pytest.approx([k * h for k in range(17)])
    assert outputs == pytest.approx([k * h + 0.002 for k in range(17)])
    assert task.stats.released == 1 and task.stats.finished == 0


def test_truetime_style_code_function():
    sim, node = one_node()
    out = []

    def code(segment, job):
        if segment == 1:
            job.data["u"] = 2 * job.index
            return 0.002
        out.append((job.now, job.data["u"]))
        return -1

    node.add_task(ns.PeriodicTask("p", ns.segments_of(code, 2), period_s=0.01))
    sim.run(0.025)
    assert out == [(pytest.approx(0.002), 0), (pytest.approx(0.012), 2),
                   (pytest.approx(0.022), 4)]


def test_kill_ends_the_job_and_the_next_queued_job_starts():
    sim, node = one_node()
    t = node.add_task(ns.PeriodicTask("t", ns.Segment(None, 0.015), period_s=0.010))
    sim.call_at(0.012, ns.Phase.RELEASE, t.kill_job)
    sim.run(0.05)
    # job 0 killed at 12 ms (it would have ended at 15); job 1, queued since 10 ms,
    # starts at 12 and ends at 27 ms: response 17, release latency 2, start latency 2
    assert t.stats.killed == 1
    assert finish_times(sim, "cpu/t")[0] == pytest.approx(0.027)
    assert t.stats.response_times_s[0] == pytest.approx(0.017)
    assert t.stats.release_latencies_s[0] == pytest.approx(0.002)
    assert t.stats.start_latencies_s[0] == pytest.approx(0.002)
    assert t.stats.exec_times_s[0] == pytest.approx(0.015)


def test_set_period_while_running_follows_truetime():
    """ttSetPeriod: releases at 0, h1; set at h1 + tau -> h1 + h2, h1 + 2 h2, ..."""
    sim, node = one_node()
    t = node.add_task(ns.PeriodicTask("t", ns.Segment(None, 0.001), period_s=0.010))

    def change(job):
        if job.index == 1:
            job.task.period_s = 0.004          # from inside its own code, at 10 ms

    t.segments = (ns.Segment(change, 0.001),)
    sim.run(0.03)
    rel = [r.time_s for r in sim.trace.of_kind("release")]
    assert rel == pytest.approx([0.0, 0.010, 0.014, 0.018, 0.022, 0.026])
    # a shorter period that has already elapsed since the last release: release now
    sim, node = one_node()
    t = node.add_task(ns.PeriodicTask("t", ns.Segment(None, 0.001), period_s=0.010))
    sim.call_at(0.017, ns.Phase.MONITOR, setattr, t, "period_s", 0.005)
    sim.run(0.03)
    rel = [r.time_s for r in sim.trace.of_kind("release")]
    assert rel == pytest.approx([0.0, 0.010, 0.017, 0.022, 0.027])
    # before the first release: the offset holds, the new period follows
    sim, node = one_node()
    t = node.add_task(ns.PeriodicTask("t", ns.Segment(None, 0.001), period_s=0.010,
                                      offset_s=0.005))
    t.period_s = 0.002
    sim.run(0.0105)
    assert [r.time_s for r in sim.trace.of_kind("release")] == \
        pytest.approx([0.005, 0.007, 0.009])


def test_set_priority_preempts_at_once():
    """A (priority 1) and B (priority 2), 4 ms each, released at 0; at 2 ms B's
    priority becomes 0: B runs 2..6 ms, A resumes and ends at 8 ms."""
    sim, node = one_node()
    a = node.add_task(ns.PeriodicTask("a", ns.Segment(None, 0.004), period_s=1.0, priority=1))
    b = node.add_task(ns.PeriodicTask("b", ns.Segment(None, 0.004), period_s=1.0, priority=2))
    sim.call_at(0.002, ns.Phase.RELEASE, setattr, b, "priority", 0)
    sim.run(0.5)
    assert b.stats.response_times_s == [pytest.approx(0.006)]
    assert a.stats.response_times_s == [pytest.approx(0.008)]


def test_deadline_and_wcet_changes_apply_to_the_next_job():
    sim, node = one_node("edf")
    t = node.add_task(ns.PeriodicTask("t", ns.Segment(None, 0.004), period_s=0.010,
                                      deadline_s=0.010, wcet_s=0.005))
    sim.call_at(0.002, ns.Phase.RELEASE, setattr, t, "deadline_s", 0.003)
    sim.call_at(0.002, ns.Phase.RELEASE, setattr, t, "wcet_s", 0.001)
    sim.run(0.025)
    # job 0 keeps D = 10 ms and its 5 ms budget; jobs 1, 2 get D = 3 ms (missed at
    # 13 and 23 ms) and a 1 ms budget (overrun at 11 and 21 ms)
    assert [r.time_s for r in sim.trace.of_kind("deadline_miss")] == \
        pytest.approx([0.013, 0.023])
    assert [r.time_s for r in sim.trace.of_kind("wcet_overrun")] == \
        pytest.approx([0.011, 0.021])


def test_set_abs_deadline_reorders_edf():
    """EDF: A (D 10 ms) runs; B (D 8 ms) released at 1 ms preempts; at 2 ms A's
    job gets deadline 5 ms and takes the CPU back."""
    sim, node = one_node("edf")
    a = node.add_task(ns.PeriodicTask("a", ns.Segment(None, 0.004), period_s=1.0,
                                      deadline_s=0.010))
    b = node.add_task(ns.PeriodicTask("b", ns.Segment(None, 0.003), period_s=1.0,
                                      offset_s=0.001, deadline_s=0.008))
    sim.call_at(0.002, ns.Phase.RELEASE, lambda: a.current_job.set_abs_deadline(0.005))
    sim.run(0.5)
    # A: 0-1, 2-5 -> 5 ms (meets its new deadline exactly); B: 1-2, 5-7 -> 6 ms
    assert a.stats.response_times_s == [pytest.approx(0.005)]
    assert b.stats.response_times_s == [pytest.approx(0.006)]
    assert a.stats.deadline_misses == 0


def test_cpu_speed_and_context_switches():
    # twice as fast: a 4 ms segment takes 2 ms; halved at 1 ms: 1 ms at speed 2 did
    # 2 ms of work, the other 2 ms at speed 0.5 take 4 ms -> ends at 5 ms
    sim, node = one_node(speed=2.0)
    t = node.add_task(ns.PeriodicTask("t", ns.Segment(None, 0.004), period_s=1.0))
    sim.call_at(0.001, ns.Phase.RELEASE, node.set_speed, 0.5)
    sim.run(0.5)
    assert t.stats.response_times_s == [pytest.approx(0.005)]
    # a 0.1 ms switch at the start and at the end of each job: 2 + 0.2 ms, and the
    # segment's code runs after the switch in
    sim, node = one_node(context_switch_s=0.0001)
    starts = []
    t = node.add_task(ns.PeriodicTask("t", ns.Segment(lambda j: starts.append(j.now), 0.002),
                                      period_s=0.01))
    sim.run(0.015)
    assert starts == pytest.approx([0.0001, 0.0101])
    assert t.stats.response_times_s == pytest.approx([0.0022, 0.0022])
    assert t.stats.exec_times_s == pytest.approx([0.0022, 0.0022])
    assert math.isinf(ns.PeriodicTask("x", ns.Segment(None), period_s=1.0).wcet_s)


def test_task_logs_reach_the_mcap_job_messages(tmp_path):
    from netsim.logs import McapLogger, read_log
    sim, node = one_node()
    t = node.add_task(ns.PeriodicTask("t", ns.Segment(None, 0.015), period_s=0.010))
    log = McapLogger(sim, tmp_path / "run.mcap", task_events="jobs")
    sim.call_at(0.005, ns.Phase.RELEASE, t.kill_job)
    sim.run(0.04)
    log.close()
    jobs = [p for _, _, p in read_log(tmp_path / "run.mcap") if p["kind"] == "job"]
    # job 0 killed at 5 ms (a kill event, no job message); job 1 (arrived at 10)
    # starts at 10, ends at 25; job 2 (arrived at 20) waits for it: release and
    # start latency 5 ms, ends at 40 - not within the run
    kills = [p for _, _, p in read_log(tmp_path / "run.mcap") if p["kind"] == "kill"]
    assert [k["job"] for k in kills] == [0]
    assert [(j["job"], j["release_latency_s"], j["exec_s"]) for j in jobs] == \
        [(1, 0.0, pytest.approx(0.015))]
    assert t.stats.start_latencies_s == [0.0]
