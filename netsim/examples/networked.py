"""A control loop closed over a network with interference (TrueTime's
``networked`` example), on CAN until netsim has CSMA/CD.

Three nodes share a 125 kbit/s CAN bus; frames carry 64 bits (CAN's
largest payload; TrueTime's example sends 80 over Ethernet):

- node 1 samples a DC servo every 10 ms and sends the sample to node 2;
  it also applies every control signal it receives (the actuator);
- node 2 (deadline monotonic) runs a PD controller (K 1, Td 0.04 s, N 100,
  0.5 ms) on every sample and sends the control signal to node 1; beside it
  a periodic dummy task (period 7 ms) takes ``cpu_load`` of its CPU;
- node 3 every 1 ms (from 0.5 ms) sends a frame to itself with probability
  ``bus_share``, competing for the bus.

Frames go by the sender's node number (TrueTime's default), so the
interfering node loses arbitration to the loop's frames, but a frame on the
bus is never preempted. Modes: ``quiet`` (no dummy task, no interference)
and ``loaded`` (dummy 50 % of node 2, interference on 50 % of the slots).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

import netsim as ns

from .base import Example, example_registry
from .truetime_pid import sample_angles, servo, square_reference

PERIOD_S = 0.010
RATE_BPS = 125_000
FRAME_BITS = 64
reference = square_reference(1.0)
#: mode -> (dummy task's share of node 2's CPU, interference's share of the 1 ms slots)
MODES = {"quiet": (0.0, 0.0), "loaded": (0.5, 0.5)}


@dataclass
class NetworkedResult:
    """What one run measured."""

    mode: str
    sample_to_actuation_s: np.ndarray
    iae: float
    bus_utilisation: float

    def summary(self) -> str:
        d = self.sample_to_actuation_s * 1e3
        return (f"networked ({self.mode}): {len(d)} samples, sample-to-actuation "
                f"{d.min():.3f}-{d.max():.3f} ms, IAE {self.iae:.4f} rad*s, bus "
                f"{100 * self.bus_utilisation:.1f} % busy")


def build(mode: str, seed: int = 0):
    """The simulation, its plant and what it records."""
    cpu_load, bus_share = MODES[mode]
    sim = ns.Simulation(seed=seed)
    bus = ns.CANBus(sim, "can", rate_bps=RATE_BPS)
    plant = servo(sim, "servo")
    node1 = ns.Node(sim, "sensor_actuator", scheduler="deadline_monotonic")
    node2 = ns.Node(sim, "controller", scheduler="deadline_monotonic")
    node3 = ns.Node(sim, "interference")
    log = {"sampled": {}, "actuated": []}

    def sense(job: ns.Job) -> None:
        y = float(plant.state[0])
        log["sampled"][job.index] = job.now
        bus.send(node1, node2, "y", (job.index, y), size_bits=FRAME_BITS)

    def actuate(job: ns.Job) -> None:
        index, u = job.message.payload
        log["actuated"].append((index, job.now))
        plant.set_input([u])

    node1.add_task(ns.PeriodicTask("sensor_task", sense, PERIOD_S))
    node1.add_task(ns.EventTask("actuator_task", actuate, triggers=["u"], deadline_s=10.0))
    pd = {"k": 1.0, "td": 0.04, "n": 100.0, "y_old": 0.0, "d": 0.0}
    ad = pd["td"] / (pd["n"] * PERIOD_S + pd["td"])
    bd = pd["n"] * pd["k"] * ad

    def control(job: ns.Job) -> None:
        index, y = job.message.payload
        r = reference(job.now)
        pd["d"] = ad * pd["d"] + bd * (pd["y_old"] - y)
        pd["y_old"] = y
        job.data["out"] = (index, pd["k"] * (r - y) + pd["d"])

    node2.add_task(ns.EventTask("controller_task", [
        ns.Segment(control, 0.0005),
        ns.Segment(lambda job: bus.send(node2, node1, "u", job.data["out"],
                                        size_bits=FRAME_BITS), 0.0)],
        triggers=["y"], deadline_s=PERIOD_S))
    if cpu_load > 0:
        node2.add_task(ns.PeriodicTask("dummy_task", ns.Segment(None, 0.007 * cpu_load),
                                       0.007))
    if bus_share > 0:
        rng = sim.rng("example/networked/interference")

        def interfere(job: ns.Job) -> None:
            if rng.random() < bus_share:
                bus.send(node3, node3, "junk", None, size_bits=FRAME_BITS)
        node3.add_task(ns.PeriodicTask("interference_task", interfere, 0.001, offset_s=0.0005))
    times, angles = sample_angles(sim, [plant], 0.001)
    return sim, log, times, angles


@example_registry.register("networked")
class Networked(Example):
    """TrueTime's networked example on CAN (module docstring)."""

    modes = tuple(MODES)
    duration_s = 1.0

    def run(self, mode: str, duration_s: float, seed: int = 0) -> NetworkedResult:
        sim, log, times, (angle,) = build(mode, seed)
        sim.run(duration_s)
        delays = np.array([t - log["sampled"][i] for i, t in log["actuated"]])
        t, y = np.array(times), np.array(angle)
        iae = float(np.sum(np.abs(np.array([reference(ti) for ti in t]) - y)) * 0.001)
        busy = sum(r.data["duration_s"] for r in sim.trace.of_kind("tx_start"))
        return NetworkedResult(mode, delays, iae, busy / duration_s)


def run(mode: str = "quiet", duration_s: float = 1.0, seed: int = 0) -> NetworkedResult:
    """Run the networked example in ``mode``."""
    return Networked().run(mode, duration_s, seed)
