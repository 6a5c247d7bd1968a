"""PID control of a DC servo, written the ways TrueTime's ``servo`` example
writes it.

One PID task (K 0.96, Ti 0.12 s, Td 0.049 s, beta 0.5, N 10, period 6 ms)
controls G(s) = 1000 / (s (s + 1)) towards a 1.5 Hz square wave. Each
implementation reads the angle at the start of a period and outputs the
control signal 2 ms later:

``periodic``
    a periodic task: compute (2 ms), then output (TrueTime's implementation 1);
``sleep``
    one job that never ends: compute, output, then ``sleep_until`` the next
    period and loop back with ``set_next_segment`` (implementation 3);
``timer``
    a periodic timer's handler samples (0.2 ms), posts the sample to a
    mailbox and releases an event task that fetches it and computes (1.8 ms)
    before it outputs (implementation 4).

TrueTime's implementation 2 calls a Simulink block from the code; here any
Python controller is called the same way, so it is the ``periodic`` one.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

import netsim as ns

from .base import Example, example_registry
from .truetime_pid import TrueTimePID, max_abs_error, sample_angles, servo, square_reference

PERIOD_S = 0.006
reference = square_reference(1.5)


@dataclass
class ServoResult:
    """What one run measured."""

    mode: str
    times_s: np.ndarray
    angle: np.ndarray
    sample_to_output_s: np.ndarray      # per period: output time - sample time
    max_error: float                    # largest |r - y| 0.3 s into each half period

    def summary(self) -> str:
        d = self.sample_to_output_s * 1e3
        return (f"servo ({self.mode}): {len(d)} periods, sample-to-output delay "
                f"{d.min():.3f}-{d.max():.3f} ms, |r - y| settles to "
                f"{self.max_error:.2g} rad")


class _Loop:
    """The loop's plant, controller and the instants it samples and outputs."""

    def __init__(self, sim: ns.Simulation) -> None:
        self.plant = servo(sim, "servo")
        self.pid = TrueTimePID(h_s=PERIOD_S)
        self.samples_s: list[float] = []
        self.outputs_s: list[float] = []

    def read(self, job: ns.Job) -> float:
        self.samples_s.append(job.now)
        return float(self.plant.state[0])

    def compute(self, job: ns.Job, y: float) -> None:
        self.pid.calc(reference(job.now), y)

    def output(self, job: ns.Job) -> None:
        self.outputs_s.append(job.now)
        self.plant.set_input([self.pid.state["u"]])


def _periodic(node: ns.Node, loop: _Loop) -> None:
    node.add_task(ns.PeriodicTask("pid_task", [
        ns.Segment(lambda job: loop.compute(job, loop.read(job)), 0.002),
        ns.Segment(loop.output, 0.0)], PERIOD_S))


def _sleep(node: ns.Node, loop: _Loop) -> None:
    def output_and_sleep(job: ns.Job) -> None:
        loop.output(job)
        job.data["t"] = job.data.get("t", 0.0) + PERIOD_S
        job.set_next_segment(0)                 # loop back to the first segment
        job.sleep_until(job.data["t"])          # until the next period
    task = node.add_task(ns.EventTask("pid_task", [
        ns.Segment(lambda job: loop.compute(job, loop.read(job)), 0.002),
        ns.Segment(output_and_sleep, 0.0)], deadline_s=PERIOD_S))
    node.sim.call_at(0.0, ns.Phase.RELEASE, task.trigger)


def _timer(node: ns.Node, loop: _Loop) -> None:
    samples = node.mailbox("Samples", ns.Fifo, capacity=10)
    pid_task = node.add_task(ns.EventTask("pid_task", [
        ns.Segment(lambda job: loop.compute(job, samples.fetch()), 0.0018),
        ns.Segment(loop.output, 0.0)], deadline_s=PERIOD_S))
    sampler = node.add_task(ns.Handler("timer_handler", [
        ns.Segment(lambda job: samples.try_post(loop.read(job)), 0.0002),
        ns.Segment(lambda job: pid_task.trigger(), 0.0)], priority=1))
    ns.create_periodic_timer(node, "mytimer", PERIOD_S, sampler)


#: mode -> how the controller is set up on the node
MODES: dict[str, Callable[[ns.Node, _Loop], None]] = {
    "periodic": _periodic, "sleep": _sleep, "timer": _timer}


@example_registry.register("servo")
class Servo(Example):
    """TrueTime's servo (module docstring)."""

    modes = tuple(MODES)
    duration_s = 1.0

    def run(self, mode: str, duration_s: float, seed: int = 0) -> ServoResult:
        sim = ns.Simulation(seed=seed)
        node = ns.Node(sim, "cpu", scheduler="fixed_priority")
        loop = _Loop(sim)
        MODES[mode](node, loop)
        times, (angle,) = sample_angles(sim, [loop.plant], 0.001)
        sim.run(duration_s)
        n = len(loop.outputs_s)
        delays = np.array(loop.outputs_s) - np.array(loop.samples_s[:n])
        t, y = np.array(times), np.array(angle)
        half_s = 0.5 / 1.5
        settled = (t % half_s) > 0.3
        err = max_abs_error(t[settled], y[settled], reference)
        return ServoResult(mode, t, y, delays, err)


def run(mode: str = "periodic", duration_s: float = 1.0, seed: int = 0) -> ServoResult:
    """Run servo in ``mode``."""
    return Servo().run(mode, duration_s, seed)
