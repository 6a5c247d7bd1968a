"""TrueTime's PID of its servo examples (``pidcalc``), the DC servo they
control and the square-wave reference, shared by the ports of ``servo``,
``threeservos`` and ``monitor``.

The controller is Astrom and Hagglund's, with set-point weighting ``beta``
on the proportional part and a filtered derivative on the measurement:
``P = K (beta r - y)``, ``D = ad D + bd (y_old - y)``, ``u = P + I + D``,
then ``I += K h / Ti (r - y)``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

import netsim as ns

#: DC servo G(s) = 1000 / (s (s + 1)): state (angle rad, speed rad/s).
SERVO_A = np.array([[0.0, 1.0], [0.0, -1.0]])
SERVO_B = np.array([[0.0], [1000.0]])


@dataclass
class TrueTimePID:
    """One PID's parameters and state (TrueTime's task ``data``)."""

    h_s: float
    k: float = 0.96
    ti_s: float = 0.12
    td_s: float = 0.049
    beta: float = 0.5
    n: float = 10.0
    state: dict[str, float] = field(default_factory=lambda: {"i": 0.0, "d": 0.0,
                                                             "y_old": 0.0, "u": 0.0})

    def calc(self, r: float, y: float) -> float:
        """One control step: returns (and keeps) the new control signal."""
        s = self.state
        ad = self.td_s / (self.n * self.h_s + self.td_s)
        bd = self.n * self.k * ad
        p = self.k * (self.beta * r - y)
        s["d"] = ad * s["d"] + bd * (s["y_old"] - y)
        s["u"] = p + s["i"] + s["d"]
        s["i"] += self.k * self.h_s / self.ti_s * (r - y)
        s["y_old"] = y
        return s["u"]


def square_reference(frequency_hz: float = 1.5, amplitude: float = 1.0):
    """A square wave starting high, as a function of time."""
    period_s = 1.0 / frequency_hz

    def reference(t_s: float) -> float:
        return amplitude if (t_s % period_s) < period_s / 2 else -amplitude
    return reference


def servo(sim: ns.Simulation, name: str) -> ns.LTIPlant:
    """A DC servo at rest."""
    return ns.LTIPlant(sim, name, SERVO_A, SERVO_B, x0=[0.0, 0.0])


def sample_angles(sim: ns.Simulation, plants: list[ns.LTIPlant], period_s: float
                  ) -> tuple[list[float], list[list[float]]]:
    """Record the plants' angles every ``period_s`` (after everything else
    at each instant); returns the lists that fill up as the run goes."""
    times: list[float] = []
    angles: list[list[float]] = [[] for _ in plants]

    def sample(k: int) -> None:
        times.append(sim.now)
        for out, plant in zip(angles, plants):
            out.append(float(plant.state[0]))
    sim.every(period_s, ns.Phase.MONITOR, sample)
    return times, angles


def max_abs_error(times_s: np.ndarray, angle: np.ndarray, reference, after_s: float = 0.0
                  ) -> float:
    """Largest |r - y| from ``after_s`` on (inf if the output blew up, nan
    if no sample is that late)."""
    keep = times_s >= after_s
    if not keep.any():
        return math.nan
    r = np.array([reference(t) for t in times_s[keep]])
    err = np.abs(r - angle[keep])
    return float(err.max()) if np.all(np.isfinite(err)) else math.inf
