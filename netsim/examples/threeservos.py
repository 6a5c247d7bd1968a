"""Three PID loops on one CPU (TrueTime's ``threeservos`` example).

Three DC servos G(s) = 1000 / (s (s + 1)), each under a PID task (K 0.96,
Ti 0.12 s, Td 0.049 s, beta 0.5, N 10) with periods 6, 5 and 4 ms and 2 ms
of execution per job, share one CPU: a utilisation of 2/6 + 2/5 + 2/4 =
1.23, an overload. The modes are TrueTime's init arguments:

``dm``
    deadline monotonic: task 3 and 2 meet their deadlines, task 1 gets the
    10 % they leave and its servo diverges;
``edf``
    EDF: every task misses after a transient, but every loop stays stable;
``edf-kill``
    EDF with a deadline-overrun handler that kills the late job;
``edf-skip``
    EDF, and a job that ended late makes its task skip the next one;
``cbs``
    EDF with task 3 inside a constant bandwidth server of 1 ms per 4 ms;
``tbs``
    EDF with task 3 inside a 25 % total bandwidth server (WCET 2 ms);
``multicore``
    three CPUs, each task pinned to its own (``ttSetNumberOfCPUs(3)`` and
    ``ttSetCPUAffinity``, as a variant of TrueTime's init file does): no
    task waits, every job takes its 2 ms and every deadline is met.

With a server, tasks 1 and 2 (73.3 %) and the server (25 %) fit, so tasks 1
and 2 meet every deadline and task 3 gets its share (a little more: what
is left, 26.7 %).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

import netsim as ns

from .base import Example, example_registry
from .truetime_pid import TrueTimePID, max_abs_error, sample_angles, servo, square_reference

PERIODS_S = (0.006, 0.005, 0.004)
EXEC_S = 0.002
reference = square_reference(1.5)


@dataclass
class ThreeServosResult:
    """What one run measured, per task (index 0 is task 1)."""

    mode: str
    times_s: np.ndarray
    angles: np.ndarray            # (3, samples)
    stats: list[ns.TaskStats]
    skips: list[int]              # jobs skipped because the previous one ended late
    cpu_share: list[float]        # CPU time used / duration
    max_error: list[float]        # largest |r - y| after the first 0.2 s

    def summary(self) -> str:
        rows = [f"threeservos ({self.mode}):"]
        for i, st in enumerate(self.stats):
            rows.append(f"  pid_task{i + 1}: {st.finished} jobs done, {st.deadline_misses} "
                        f"deadline misses, {st.killed} killed, {self.skips[i]} skipped, "
                        f"CPU {100 * self.cpu_share[i]:.1f} %, max |r - y| "
                        f"{self.max_error[i]:.3g} rad")
        return "\n".join(rows)


def _pid_segments(plant: ns.LTIPlant, pid: TrueTimePID, skips: bool) -> list[ns.Segment]:
    """pid_code (or pid_code_skips): read and compute, 2 ms, then output."""
    def compute(job: ns.Job):
        if skips and job.state.get("late"):
            job.state["late"] = False
            job.state["skips"] = job.state.get("skips", 0) + 1
            return ns.FINISHED
        pid.calc(reference(job.now), float(plant.state[0]))
        return None

    def output(job: ns.Job):
        plant.set_input([pid.state["u"]])
        if skips and job.now > job.deadline_abs_s:
            job.state["late"] = True
        return ns.FINISHED
    return [ns.Segment(compute, EXEC_S), ns.Segment(output, 0.0)]


def _kill_late_jobs(node: ns.Node, tasks: list[ns.Task]) -> None:
    handler = node.add_task(ns.Handler("dl_miss_handler", lambda job: job.message.kill(),
                                       priority=1))
    for task in tasks:
        task.deadline_handler = handler


def _cbs(node: ns.Node, tasks: list[ns.Task]) -> None:
    ns.ConstantBandwidthServer(node, "cbs", 0.001, 0.004).attach(tasks[2])


def _tbs(node: ns.Node, tasks: list[ns.Task]) -> None:
    tasks[2].wcet_s = EXEC_S
    ns.TotalBandwidthServer(node, "tbs", 0.25).attach(tasks[2])


def _nothing(node: ns.Node, tasks: list[ns.Task]) -> None:
    """No handler and no server."""


def _one_cpu_each(node: ns.Node, tasks: list[ns.Task]) -> None:
    for cpu, task in enumerate(tasks):
        task.cpu = cpu


#: mode -> (scheduler, skip-if-late code, what else the mode sets up, CPUs)
MODES: dict[str, tuple[str, bool, Callable[[ns.Node, list[ns.Task]], None], int]] = {
    "dm": ("deadline_monotonic", False, _nothing, 1),
    "edf": ("edf", False, _nothing, 1),
    "edf-kill": ("edf", False, _kill_late_jobs, 1),
    "edf-skip": ("edf", True, _nothing, 1),
    "cbs": ("edf", False, _cbs, 1),
    "tbs": ("edf", False, _tbs, 1),
    "multicore": ("deadline_monotonic", False, _one_cpu_each, 3),
}


def build(mode: str, seed: int = 0) -> tuple[ns.Simulation, list[ns.Task], list, list]:
    """The simulation of ``mode``, its three tasks and the angle recorders."""
    scheduler, skips, extra, cpus = MODES[mode]
    sim = ns.Simulation(seed=seed)
    node = ns.Node(sim, "cpu", scheduler=scheduler, cpus=cpus)
    plants = [servo(sim, f"servo{i + 1}") for i in range(3)]
    tasks = []
    for i, (plant, period_s) in enumerate(zip(plants, PERIODS_S)):
        pid = TrueTimePID(h_s=period_s)
        task = node.add_task(ns.PeriodicTask(f"pid_task{i + 1}",
                                             _pid_segments(plant, pid, skips), period_s))
        tasks.append(task)
    extra(node, tasks)
    times, angles = sample_angles(sim, plants, 0.001)
    return sim, tasks, times, angles


@example_registry.register("threeservos")
class ThreeServos(Example):
    """TrueTime's threeservos (module docstring)."""

    modes = tuple(MODES)
    duration_s = 1.0

    def run(self, mode: str, duration_s: float, seed: int = 0) -> ThreeServosResult:
        sim, tasks, times, angles = build(mode, seed)
        sim.run(duration_s)
        t = np.array(times)
        y = np.array(angles)
        share = [sum(task.stats.exec_times_s) / duration_s for task in tasks]
        errors = [max_abs_error(t, y[i], reference, after_s=0.2) for i in range(3)]
        skips = [task.state.get("skips", 0) for task in tasks]
        return ThreeServosResult(mode, t, y, [task.stats for task in tasks], skips, share,
                                 errors)


def run(mode: str = "dm", duration_s: float = 1.0, seed: int = 0) -> ThreeServosResult:
    """Run threeservos in ``mode``."""
    return ThreeServos().run(mode, duration_s, seed)
