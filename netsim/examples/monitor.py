"""Priority inversion and priority inheritance (after TrueTime's monitor
examples).

Three periodic tasks (period 20 ms) on a fixed-priority CPU; the high- and
the low-priority one share a resource:

- ``low`` (priority 3, from 0 ms): 3 ms inside the resource, then 1 ms;
- ``high`` (priority 1, from 0 ms, deadline 6 ms): 1 ms inside, then 1 ms;
- ``medium`` (priority 2, from 1 ms): 5 ms, no resource.

``low`` takes the resource at 0, ``high`` preempts it and blocks on it.
With ``inheritance`` (a :class:`~netsim.Monitor`, ``ttEnterMonitor``) ``low``
runs at ``high``'s priority until it leaves: ``high`` is blocked for ``low``'s
critical section, 3 ms, the bound the analysis gives (``pip_blocking``), and
responds in 5 ms. With ``no-inheritance`` (a binary semaphore, ``ttTake``,
which has no owner and no inheritance) ``medium`` preempts ``low`` and
prolongs the blocking by its 5 ms: ``high`` waits 8 ms and misses its
deadline in every period.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

import netsim as ns

from .base import Example, example_registry

PERIOD_S = 0.020
#: task -> (priority, offset, critical section, time after it), in the order
#: they are created: low first, so that at 0 it is released (and takes the
#: resource) before high
TASKS = {"low": (3, 0.0, 0.003, 0.001), "high": (1, 0.0, 0.001, 0.001),
         "medium": (2, 0.001, 0.0, 0.005)}
HIGH_DEADLINE_S = 0.006


@dataclass
class MonitorResult:
    """What one run measured."""

    mode: str
    blocking_s: np.ndarray          # per job of high: time it waited for the resource
    high: ns.TaskStats
    analysis_blocking_s: float      # pip_blocking's bound for high
    analysis_response_s: float      # response-time analysis with that blocking

    def summary(self) -> str:
        b = self.blocking_s * 1e3
        r = np.array(self.high.response_times_s) * 1e3
        return (f"monitor ({self.mode}): high blocked {b.max():.3f} ms at worst "
                f"(analysis with inheritance {1e3 * self.analysis_blocking_s:.3f} ms), "
                f"responds in {r.max():.3f} ms (analysis {1e3 * self.analysis_response_s:.3f}"
                f" ms), {self.high.deadline_misses} deadline misses")


def _with_monitor(node: ns.Node) -> tuple[Callable, Callable]:
    monitor = ns.Monitor(node, "resource")
    return monitor.enter, monitor.exit


def _with_semaphore(node: ns.Node) -> tuple[Callable, Callable]:
    sem = ns.Semaphore(node, "resource", value=1, max_value=1)
    return sem.take, lambda job: sem.give()


MODES: dict[str, Callable[[ns.Node], tuple[Callable, Callable]]] = {
    "inheritance": _with_monitor, "no-inheritance": _with_semaphore}


def analysis() -> tuple[float, float]:
    """high's blocking bound and worst-case response (priority inheritance)."""
    sections = [{"resource": TASKS[name][2]} if TASKS[name][2] else {}
                for name in ("high", "medium", "low")]
    blocking = ns.pip_blocking(sections)
    c = [TASKS[name][2] + TASKS[name][3] for name in ("high", "medium", "low")]
    response = ns.response_time_analysis(c, [PERIOD_S] * 3, blocking_s=blocking)
    return blocking[0], response[0]


@example_registry.register("monitor")
class MonitorExample(Example):
    """Priority inversion with and without inheritance (module docstring)."""

    modes = tuple(MODES)
    duration_s = 0.2
    min_duration_s = 0.05

    def run(self, mode: str, duration_s: float, seed: int = 0) -> MonitorResult:
        sim = ns.Simulation(seed=seed)
        node = ns.Node(sim, "cpu", scheduler="fixed_priority")
        enter, leave = MODES[mode](node)
        tasks = {}
        for name, (priority, offset_s, inside_s, after_s) in TASKS.items():
            segments = [ns.Segment(None, after_s)]
            if inside_s:
                segments = [ns.Segment(enter, 0.0), ns.Segment(None, inside_s),
                            ns.Segment(leave, 0.0)] + segments
            deadline = HIGH_DEADLINE_S if name == "high" else None
            tasks[name] = node.add_task(ns.PeriodicTask(name, segments, PERIOD_S, offset_s,
                                                        priority, deadline))
        sim.run(duration_s)
        blocked = [r.time_s for r in sim.trace.of_kind("block") if r.source == "cpu/high"]
        woken = [r.time_s for r in sim.trace.of_kind("wake") if r.source == "cpu/high"]
        blocking = np.array(woken) - np.array(blocked[:len(woken)])
        return MonitorResult(mode, blocking, tasks["high"].stats, *analysis())


def run(mode: str = "inheritance", duration_s: float = 0.2, seed: int = 0) -> MonitorResult:
    """Run the monitor example in ``mode``."""
    return MonitorExample().run(mode, duration_s, seed)
