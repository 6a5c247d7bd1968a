"""A control loop closed over a shared network with interference (TrueTime's
``networked`` example, ``examples/networked``), on CSMA/CD by default.

Three TrueTime kernels share an 80 kbit/s network; every frame carries 80
bits, so a frame occupies the medium 1 ms. Nodes are created in TrueTime's
order, which gives their numbers (and CAN priorities): the interfering node
is node 1, the sensor/actuator node 2, the controller node 3.

- the sensor/actuator node (deadline monotonic) samples a DC servo
  G(s) = 1000 / (s (s + 1)) every 10 ms (0.5 ms), sends the sample to the
  controller (then 0.4 ms more); on every control signal it receives it
  runs 0.5 ms and then applies it;
- the controller node (deadline monotonic) runs a PD controller (K 1,
  Td 0.04 s, N 100, h 10 ms; 0.5 ms) on every sample and sends the control
  signal back; beside it a periodic dummy task (period 7 ms, from 0)
  executes ``cpu_load`` of each period, with the higher priority;
- the interfering node every 1 ms from 0.5 ms sends an 80-bit frame to
  itself with probability ``share``: on average ``share`` of the bandwidth
  (TrueTime's ``BWshare``).

TrueTime's manual (section "Networked Control System"): without disturbing
traffic the round-trip delay is constant and control is satisfactory; with
the disturbing node on, the delays vary and control degrades. The reference
is a 1 Hz square wave of amplitude 1 (the example's Simulink signal
generator is not readable here: this port's choice).

Modes are the medium: ``csma-cd`` (TrueTime's Ethernet: 1-persistent,
collisions, binary exponential backoff in units of the 80-bit minimum
frame) and ``can`` (CSMA/AMP, TrueTime's timing: no frame overhead, so the
same 1 ms frames; the interferer, node 1, wins every arbitration).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

import netsim as ns

from .base import Example, example_registry
from .truetime_pid import sample_angles, servo, square_reference

PERIOD_S = 0.010
RATE_BPS = 80_000
FRAME_BITS = 80
#: One frame's time on the medium: 80 bits at 80 kbit/s.
FRAME_S = FRAME_BITS / RATE_BPS
INTERFERENCE_PERIOD_S = 0.001
INTERFERENCE_OFFSET_S = 0.0005
DUMMY_PERIOD_S = 0.007
#: Execution times of the segments (TrueTime's code functions).
SENSE_S, AFTER_SEND_S, CONTROL_S, ACTUATE_S = 0.0005, 0.0004, 0.0005, 0.0005
#: How often the servo's angle is recorded for the cost.
RECORD_S = 0.001
#: The cost clips |r - y| here: the reference's step, the largest error a
#: working loop sees, so a run that loses control costs at most 4 rad^2 a second.
ERROR_CLIP_RAD = 2.0
#: Control counts as lost once |y| exceeds this (3 times the reference's amplitude).
LOST_RAD = 3.0
reference = square_reference(1.0)

#: mode -> the network, built on a simulation under the name ``"net"``.
MEDIA: dict[str, Callable[[ns.Simulation], ns.Network]] = {
    "csma-cd": lambda sim: ns.CSMACDBus(sim, "net", rate_bps=RATE_BPS,
                                        min_frame_bits=FRAME_BITS),
    "can": lambda sim: ns.CANBus(sim, "net", rate_bps=RATE_BPS, truetime_timing=True),
}


@dataclass
class NetworkedResult:
    """What one run measured.

    Attributes
    ----------
    sample_to_actuation_s : array
        Per sample that was applied: from the sensor's sample to the
        actuator's output (the loop's control delay).
    sample_age_s : array
        Per sample taken: its sample-to-actuation delay, or, if it was not
        applied by the end, its age then (a lower bound of its delay).
    sensor_to_controller_s, controller_to_actuator_s : array
        The network delays of the loop's frames (send to delivery).
    interferer_share : float
        Time the interferer's delivered frames held the medium / duration.
    interferer_offered : float
        Frames the interferer sent x frame time / duration (its draws).
    collisions : int
        Collisions on the medium (0 on CAN).
    cost : float
        Integral of min(|r - y|, :data:`ERROR_CLIP_RAD`)^2 (rad^2 s): the
        control cost, finite and comparable when control is lost.
    ise, iae : float
        Integral of (r - y)^2 and of |r - y| over the run (rad^2 s, rad s),
        from the angle recorded every ms.
    lost_at_s : float or None
        First time |y| > :data:`LOST_RAD`; None if control was kept.
    """

    mode: str
    share: float
    cpu_load: float
    duration_s: float
    sample_to_actuation_s: np.ndarray
    sample_age_s: np.ndarray
    sensor_to_controller_s: np.ndarray
    controller_to_actuator_s: np.ndarray
    interferer_share: float
    interferer_offered: float
    collisions: int
    cost: float
    ise: float
    iae: float
    lost_at_s: float | None

    def summary(self) -> str:
        d = self.sample_to_actuation_s * 1e3
        delays = (f"sample-to-actuation mean {d.mean():.3f} ms, max {d.max():.3f} ms"
                  if len(d) else "no sample applied")
        lost = "kept" if self.lost_at_s is None else f"lost at {self.lost_at_s:.3f} s"
        return (f"networked ({self.mode}, share {self.share:g}, cpu load {self.cpu_load:g}): "
                f"{len(d)} of {len(self.sample_age_s)} samples applied, {delays}; interferer "
                f"used {100 * self.interferer_share:.1f} % of the medium; {self.collisions} "
                f"collisions; cost {self.cost:.4f} rad^2 s (ISE {self.ise:.4g}, IAE "
                f"{self.iae:.4g}); control {lost}")


def build(mode: str, share: float = 0.0, cpu_load: float = 0.0, seed: int = 0):
    """The simulation, its network, what it records and the angle recorder."""
    if not 0.0 <= share <= 1.0 or not 0.0 <= cpu_load <= 1.0:
        raise ns.UsageError(f"networked: share and cpu load must be in [0, 1], got {share} "
                            f"and {cpu_load}")
    # the run reads only these records; the kernel's job records would triple the trace
    sim = ns.Simulation(seed=seed, trace=ns.Trace(kinds=("sent", "delivered")))
    net = MEDIA[mode](sim)
    plant = servo(sim, "servo")
    interferer = ns.Node(sim, "interference", scheduler="fixed_priority")
    sensor_actuator = ns.Node(sim, "sensor_actuator", scheduler="deadline_monotonic")
    controller = ns.Node(sim, "controller", scheduler="deadline_monotonic")
    log: dict = {"sampled": {}, "actuated": []}

    def sense(job: ns.Job) -> None:
        job.data["y"] = (job.index, float(plant.state[0]))
        log["sampled"][job.index] = job.now

    def send_sample(job: ns.Job) -> None:
        net.send(sensor_actuator, controller, "y", job.data["y"], size_bits=FRAME_BITS)

    def receive_u(job: ns.Job) -> None:
        job.data["u"] = job.message.payload

    def actuate(job: ns.Job) -> None:
        index, u = job.data["u"]
        log["actuated"].append((index, job.now))
        plant.set_input([u])

    sensor_actuator.add_task(ns.PeriodicTask("sensor_task", [
        ns.Segment(sense, SENSE_S), ns.Segment(send_sample, AFTER_SEND_S)], PERIOD_S))
    sensor_actuator.add_task(ns.EventTask("actuator_task", [
        ns.Segment(receive_u, ACTUATE_S), ns.Segment(actuate, 0.0)],
        triggers=["u"], deadline_s=10.0))
    pd = {"k": 1.0, "td": 0.04, "n": 100.0, "y_old": 0.0, "d": 0.0}
    ad = pd["td"] / (pd["n"] * PERIOD_S + pd["td"])
    bd = pd["n"] * pd["k"] * ad

    def control(job: ns.Job) -> None:
        index, y = job.message.payload
        r = reference(job.now)
        pd["d"] = ad * pd["d"] + bd * (pd["y_old"] - y)
        pd["y_old"] = y
        job.data["out"] = (index, pd["k"] * (r - y) + pd["d"])

    controller.add_task(ns.EventTask("controller_task", [
        ns.Segment(control, CONTROL_S),
        ns.Segment(lambda job: net.send(controller, sensor_actuator, "u", job.data["out"],
                                        size_bits=FRAME_BITS), 0.0)],
        triggers=["y"], deadline_s=PERIOD_S))
    if cpu_load > 0:
        controller.add_task(ns.PeriodicTask(
            "dummy_task", ns.Segment(None, DUMMY_PERIOD_S * cpu_load), DUMMY_PERIOD_S))
    if share > 0:
        rng = sim.rng("example/networked/interference")
        junk = interferer.mailbox("junk")

        def interfere(job: ns.Job) -> None:
            if rng.random() < share:
                net.send(interferer, interferer, "junk", None, size_bits=FRAME_BITS)
            junk.take()       # TrueTime's code reads its old messages away
        interferer.add_task(ns.PeriodicTask("interference_task", interfere,
                                            INTERFERENCE_PERIOD_S,
                                            offset_s=INTERFERENCE_OFFSET_S))
    times, angles = sample_angles(sim, [plant], RECORD_S)
    return sim, net, log, times, angles


def _loop_delays(sim: ns.Simulation, src: str) -> np.ndarray:
    return np.array([r.data["delay_s"] for r in sim.trace.of_kind("delivered")
                     if r.data["src"] == src])


@example_registry.register("networked")
class Networked(Example):
    """TrueTime's networked example (module docstring)."""

    modes = tuple(MEDIA)
    duration_s = 1.0
    options = {"share": 0.0, "cpu_load": 0.0}

    def run(self, mode: str, duration_s: float, seed: int = 0,  # type: ignore[override]
            share: float = 0.0, cpu_load: float = 0.0) -> NetworkedResult:
        sim, net, log, times, (angle,) = build(mode, share, cpu_load, seed)
        sim.run(duration_s)
        applied = dict(log["actuated"])
        delays = np.array([t - log["sampled"][i] for i, t in log["actuated"]])
        ages = np.array([applied.get(i, duration_s) - t for i, t in log["sampled"].items()])
        t, y = np.array(times), np.array(angle)
        err = np.abs(np.array([reference(ti) for ti in t]) - y)
        lost = t[np.abs(y) > LOST_RAD]
        sent = sum(1 for r in sim.trace.of_kind("sent") if r.data["src"] == "interference")
        delivered = sum(1 for r in sim.trace.of_kind("delivered")
                        if r.data["src"] == "interference")
        return NetworkedResult(
            mode, share, cpu_load, duration_s, delays, ages,
            _loop_delays(sim, "sensor_actuator"), _loop_delays(sim, "controller"),
            delivered * FRAME_S / duration_s, sent * FRAME_S / duration_s,
            getattr(net, "collisions", 0),
            float(np.sum(np.minimum(err, ERROR_CLIP_RAD) ** 2) * RECORD_S),
            float(np.sum(err ** 2) * RECORD_S), float(np.sum(err) * RECORD_S),
            float(lost[0]) if len(lost) else None)


def run(mode: str = "csma-cd", duration_s: float = 1.0, seed: int = 0, share: float = 0.0,
        cpu_load: float = 0.0) -> NetworkedResult:
    """Run the networked example on ``mode``'s medium with the interferer's
    bandwidth ``share`` and the dummy task's ``cpu_load``."""
    return Networked().run(mode, duration_s, seed, share=share, cpu_load=cpu_load)
