"""TrueTime's examples as ``netsim example NAME``: the documented outcomes,
as numbers worked out independently (utilisations, response-time analysis,
frame times, blocking bounds) in the comments."""
import math

import numpy as np
import pytest

import netsim as ns
from netsim.cli import main
from netsim.examples import example_registry, monitor, networked, servo, threeservos

PERIODS_S = (0.006, 0.005, 0.004)


@pytest.fixture(scope="module")
def three():
    return {mode: threeservos.run(mode, duration_s=1.0) for mode in threeservos.MODES}


def test_threeservos_dm_task1_gets_the_tenth_left_and_diverges(three):
    res = three["dm"]
    # DM: task 3 (4 ms) and task 2 (5 ms) first; RTA: R3 = 2, R2 = 2 + 2 = 4 ms
    assert ns.response_time_analysis([0.002, 0.002], [0.004, 0.005]) == pytest.approx(
        [0.002, 0.004])
    assert max(res.stats[2].response_times_s) == pytest.approx(0.002)
    assert max(res.stats[1].response_times_s) == pytest.approx(0.004)
    assert res.stats[1].deadline_misses == res.stats[2].deadline_misses == 0
    # task 1 gets 1 - 2/5 - 2/4 = 10 % of the CPU (give or take the job running at 1 s)
    assert res.cpu_share[0] == pytest.approx(0.1, abs=0.002)
    # and misses every deadline that has come: 166 releases at 0..990 ms have
    # a deadline <= 996 ms; the last one's (1002 ms) is after the end
    assert res.stats[0].released == 167 and res.stats[0].deadline_misses == 166
    # its servo diverges, the others follow the square wave
    assert res.max_error[0] > 1e3
    assert res.max_error[1] < 2.1 and res.max_error[2] < 2.1


def test_threeservos_edf_everyone_misses_but_stays_stable(three):
    res = three["edf"]
    # U = 2/6 + 2/5 + 2/4 = 1.23 > 1: every task misses after a transient ...
    assert all(st.deadline_misses > 100 for st in res.stats)
    # ... and the CPU is always busy (the shares add up to 1)
    assert sum(res.cpu_share) == pytest.approx(1.0, abs=0.003)
    # but every loop stays bounded: the 2 rad reference steps and a little overshoot
    assert all(e < 2.2 for e in res.max_error)


def test_threeservos_edf_kill_ends_late_jobs_at_their_deadline(three):
    res = three["edf-kill"]
    for st, period_s in zip(res.stats, PERIODS_S):
        assert st.killed == st.deadline_misses
        # what finishes, finishes in time: every kept job met its deadline
        assert max(st.response_times_s) <= period_s + 1e-12
    # the overload (U = 1.23) makes tasks 2 and 3 lose jobs; task 1 wins every
    # tie of equal deadlines (it was released first), so it may lose none
    assert res.stats[1].killed > 0 and res.stats[2].killed > 0
    assert sum(st.killed for st in res.stats) > 100
    assert all(e < 2.2 for e in res.max_error)


def test_threeservos_edf_skip_skips_after_a_late_job(three):
    res = three["edf-skip"]
    assert res.skips[1] > 0 and res.skips[2] > 0
    for st, skips in zip(res.stats, res.skips):
        # each late job skips the next one (one late job at the end may not yet have)
        assert abs(st.deadline_misses - skips) <= 1
    assert all(e < 2.2 for e in res.max_error)


def test_threeservos_on_three_cpus_each_task_alone_on_its_own(three):
    res = three["multicore"]
    # one task per CPU: every job runs at once for its 2 ms, nothing waits
    for st, period_s in zip(res.stats, PERIODS_S):
        assert min(st.response_times_s) == pytest.approx(0.002, abs=1e-12)
        assert max(st.response_times_s) == pytest.approx(0.002, abs=1e-12)
        assert st.deadline_misses == 0
    # releases at 0, T, ... < 1 s: 167, 200 and 250 jobs, each 2 ms of one CPU
    assert [st.released for st in res.stats] == [167, 200, 250]
    assert res.cpu_share == pytest.approx([167 * 0.002, 200 * 0.002, 250 * 0.002], abs=1e-9)
    # no CPU contention: the loops do at least as well as the best single-CPU mode
    assert all(e < 2.2 for e in res.max_error)


@pytest.mark.parametrize("mode", ["cbs", "tbs"])
def test_threeservos_servers_protect_tasks_1_and_2_and_give_task_3_its_share(three, mode):
    res = three[mode]
    # 2/6 + 2/5 + 0.25 = 0.983 <= 1: EDF meets every deadline of tasks 1 and 2
    assert res.stats[0].deadline_misses == res.stats[1].deadline_misses == 0
    assert res.stats[0].finished == 167 and res.stats[1].finished == 200
    # task 3 gets at least the server's 25 % and at most what is left, 1 - 0.733
    left = 1 - 2 / 6 - 2 / 5
    assert 0.25 - 0.002 <= res.cpu_share[2] <= left + 1e-9
    assert res.max_error[0] < 2.2 and res.max_error[1] < 2.2
    if mode == "tbs":
        # TBS deadlines max(r, d) + 2 ms / 0.25 are met too (the same U <= 1)
        assert res.stats[2].deadline_misses == 0


@pytest.mark.parametrize("mode", servo.MODES)
def test_servo_samples_to_output_in_2_ms(mode):
    res = servo.run(mode, duration_s=1.0)
    # periods at 0, 6, ..., 996 ms: 167 outputs, each 2 ms after its sample
    # (timer mode: 0.2 ms in the handler + 1.8 ms in the task)
    assert len(res.sample_to_output_s) == 167
    assert res.sample_to_output_s == pytest.approx(np.full(167, 0.002), abs=1e-12)
    assert res.max_error < 0.1


def test_servo_implementations_give_the_same_loop():
    runs = [servo.run(mode, duration_s=0.5) for mode in servo.MODES]
    for other in runs[1:]:
        assert np.allclose(runs[0].angle, other.angle, atol=1e-9)


def test_monitor_inheritance_bounds_blocking_as_the_analysis_says():
    with_pi = monitor.run("inheritance")
    without = monitor.run("no-inheritance")
    # pip_blocking: high can wait for low's 3 ms critical section, once;
    # RTA: R_high = C + B = 2 + 3 = 5 ms
    assert with_pi.analysis_blocking_s == pytest.approx(0.003)
    assert with_pi.analysis_response_s == pytest.approx(0.005)
    # 10 periods of 20 ms in 0.2 s; each time high blocks on the resource at 0
    assert len(with_pi.blocking_s) == 10
    assert with_pi.blocking_s == pytest.approx(np.full(10, 0.003))
    assert max(with_pi.high.response_times_s) == pytest.approx(0.005)
    assert with_pi.high.deadline_misses == 0
    # without inheritance medium (5 ms, from 1 ms) preempts low inside: 3 + 5 = 8 ms
    assert without.blocking_s == pytest.approx(np.full(10, 0.008))
    assert max(without.high.response_times_s) == pytest.approx(0.010)
    assert without.high.deadline_misses == 10


def test_networked_delay_is_frames_plus_computation():
    """80-bit frames at 80 kbit/s take 1 ms. Quiet, on either medium: sampling
    0.5 ms, a frame, the PD's 0.5 ms, a frame, the actuator's 0.5 ms: 3.5 ms.
    With the dummy task (3.5 ms every 7 ms, higher priority) the controller
    responds within its RTA, 4 ms, so a sample is applied within 7 ms."""
    (_, r_ctrl) = ns.response_time_analysis([0.0035, 0.0005], [0.007, 0.010])
    assert r_ctrl == pytest.approx(0.004)
    for mode in ("csma-cd", "can"):
        quiet = networked.run(mode)
        assert quiet.sample_age_s == pytest.approx(np.full(100, 0.0035))
        loaded = networked.run(mode, cpu_load=0.5)
        assert len(loaded.sample_to_actuation_s) == 100
        assert loaded.sample_to_actuation_s.max() <= 0.0035 - 0.0005 + r_ctrl + 1e-9
        assert loaded.sample_to_actuation_s.max() > 0.0035 + 0.001
        assert quiet.cost < loaded.cost < 2 * quiet.cost


def test_examples_are_registered_and_deterministic():
    assert example_registry.names() == ["monitor", "networked", "servo", "servo-can",
                                        "threeservos"]
    a = threeservos.run("edf", duration_s=0.3, seed=3)
    b = threeservos.run("edf", duration_s=0.3, seed=3)
    assert np.array_equal(a.angles, b.angles)
    assert not math.isnan(a.max_error[0])


def test_cli_runs_an_example_in_a_mode(capsys):
    # outputs 2 ms after samples every 6 ms: k * 6 + 2 < 500 ms for k = 0 .. 82
    assert main(["example", "servo", "--mode", "timer", "--duration", "0.5"]) == 0
    assert "servo (timer): 83 periods, sample-to-output delay 2.000-2.000 ms" in (
        capsys.readouterr().out)
    # too short to measure (an error 0.3 s into each half period), or never ending
    for duration in ("0.1", "inf", "1e-9"):
        assert main(["example", "servo", "--duration", duration]) == 2
        assert "runs from 0.5 s to 1000 s" in capsys.readouterr().err
    assert main(["example", "threeservos", "--mode", "nope"]) == 2
    assert main(["example", "nope"]) == 2
