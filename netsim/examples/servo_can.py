"""A networked DC servo over CAN with an interfering node (after TrueTime's
"distributed" example).

Four nodes share one CAN bus at 125 kbit/s: a sensor samples the servo angle
every 10 ms; a controller node runs a PD controller on each measurement, beside
a higher-priority CPU hog; an actuator applies the voltage; an interfering node
sends high-priority frames at random (exponential) intervals and loads the bus.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import netsim as ns

#: DC servo G(s) = 1000 / (s (s + 1)); state (angle rad, speed rad/s).
SERVO_A = np.array([[0.0, 1.0], [0.0, -1.0]])
SERVO_B = np.array([[0.0], [1000.0]])
PERIOD_S = 0.010


def reference(t_s: float) -> float:
    """Square wave of amplitude 1 rad and period 1 s."""
    return 1.0 if (t_s % 1.0) < 0.5 else -1.0


@dataclass
class ServoResult:
    """What one run of the example measured."""

    sim: ns.Simulation
    times_s: np.ndarray
    angle: np.ndarray
    reference: np.ndarray
    iae: float
    sensor_delays_s: np.ndarray
    bus_utilisation: float
    deadline_misses: int

    def summary(self) -> str:
        d = self.sensor_delays_s * 1e3
        return (f"servo over CAN: {len(self.times_s)} samples, IAE {self.iae:.4f} rad*s, "
                f"sensor->controller delay mean {d.mean():.3f} ms max {d.max():.3f} ms, "
                f"bus utilisation {100 * self.bus_utilisation:.1f} %, "
                f"controller deadline misses {self.deadline_misses}")


def build(seed: int = 0, interference: bool = True) -> tuple[ns.Simulation, dict]:
    """Set the example up; returns the simulation and its parts."""
    sim = ns.Simulation(seed=seed)
    bus = ns.CANBus(sim, "can", rate_bps=125_000)
    plant = ns.LTIPlant(sim, "servo", SERVO_A, SERVO_B, x0=[0.0, 0.0])
    sensor_node = ns.Node(sim, "sensor")
    ctrl_node = ns.Node(sim, "controller", scheduler="fixed_priority")
    act_node = ns.Node(sim, "actuator")
    ns.Actuator(act_node, plant, port="u")
    pd = ns.PID(kp=1.0, td_s=0.04, n=10.0, h_s=PERIOD_S, reference=reference,
                u_min=-10.0, u_max=10.0, port="y")
    control = ns.ControlTask(ctrl_node, pd, act_node, network=bus, dst_port="u",
                             priority=2, exec_time=0.0005, deadline_s=PERIOD_S,
                             size_bits=32)
    ns.Sensor(sensor_node, plant, ctrl_node, network=bus, port="y", period_s=PERIOD_S,
              output=[0], priority=3, size_bits=32)
    parts = {"bus": bus, "plant": plant, "control": control}
    if interference:
        # A CPU hog above the controller on its node ...
        ctrl_node.add_task(ns.PeriodicTask("hog", ns.Segment(None, 0.002), period_s=0.007,
                                           priority=1))
        # ... and a node flooding the bus with urgent frames.
        noise_node = ns.Node(sim, "interferer")
        sink = ns.Node(sim, "sink")
        rng = sim.rng("example/interferer")

        def burst(job: ns.Job) -> None:
            bus.send(noise_node, sink, "junk", None, size_bits=64, priority=1)
            sim.call_in(rng.exponential(0.002), ns.Phase.RELEASE, job.task.trigger)

        task = noise_node.add_task(ns.EventTask("flood", burst))
        sim.call_at(0.0, ns.Phase.RELEASE, task.trigger)
    return sim, parts


def run(duration_s: float = 2.0, seed: int = 0, interference: bool = True) -> ServoResult:
    """Run the example for ``duration_s`` and measure it."""
    sim, parts = build(seed, interference)
    sim.run(duration_s)
    samples = sim.trace.of_kind("sample")
    t = np.array([r.time_s for r in samples])
    y = np.array([r.data["y"][0] for r in samples])
    r = np.array([reference(ti) for ti in t])
    iae = float(np.sum(np.abs(r - y)) * PERIOD_S)
    delays = np.array([rec.data["delay_s"] for rec in sim.trace.of_kind("delivered")
                       if rec.data["src"] == "sensor"])
    busy = sum(rec.data["duration_s"] for rec in sim.trace.of_kind("tx_start"))
    misses = parts["control"].task.stats.deadline_misses
    return ServoResult(sim, t, y, r, iae, delays, busy / duration_s, misses)


if __name__ == "__main__":
    for flag in (False, True):
        print(run(interference=flag).summary())
