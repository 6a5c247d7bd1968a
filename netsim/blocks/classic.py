"""Classic controllers: a static gain and a discrete PID (TrueTime's servo
examples' controller)."""
from __future__ import annotations

import math
from typing import Any, Callable

import numpy as np

from .controller import Controller, Inputs, controller_registry


@controller_registry.register("static_gain")
class StaticGain(Controller):
    """u = u_ref - K (y - y_ref), on the measurement of ``port``."""

    def __init__(self, K: Any, y_ref: Any = 0.0, u_ref: Any = 0.0, port: str = "meas") -> None:
        self.measurement_port = port
        self.K = np.atleast_2d(np.asarray(K, dtype=float))
        self.y_ref = np.asarray(y_ref, dtype=float)
        self.u_ref = np.asarray(u_ref, dtype=float)

    def compute(self, t_s: float, inputs: Inputs) -> np.ndarray:
        return self.u_ref - self.K @ (inputs.measurement().value - self.y_ref)


@controller_registry.register("pid")
class PID(Controller):
    """Discrete PID on one output (Astrom and Hagglund's form, as in
    TrueTime's servo examples): derivative on the measurement with filter
    ``N``, backward-difference derivative, forward-Euler integral.

    Parameters
    ----------
    kp, ti_s, td_s, n : float
        Gain, integral time (inf: none), derivative time, filter factor.
    h_s : float
        Sampling period the coefficients are computed for.
    reference : float or callable(t_s) -> float
    index : int
        Which entry of the measurement is controlled.
    u_min, u_max : float
        Saturation (the integral stops growing while saturated).
    port : str
        The measurement port.
    """

    def __init__(self, kp: float, h_s: float, ti_s: float = math.inf, td_s: float = 0.0,
                 n: float = 10.0, reference: float | Callable[[float], float] = 0.0,
                 index: int = 0, u_min: float = -math.inf, u_max: float = math.inf,
                 port: str = "meas") -> None:
        self.measurement_port = port
        self.kp, self.h_s, self.ti_s, self.td_s, self.n = kp, h_s, ti_s, td_s, n
        self.reference = reference
        self.index = index
        self.u_min, self.u_max = u_min, u_max
        self.ad = td_s / (td_s + n * h_s) if td_s > 0 else 0.0
        self.bd = kp * n * self.ad
        self.reset()

    def reset(self) -> None:
        self.i_term = 0.0
        self.d_term = 0.0
        self.y_old: float | None = None

    def compute(self, t_s: float, inputs: Inputs) -> np.ndarray:
        r = self.reference(t_s) if callable(self.reference) else float(self.reference)
        y = float(inputs.measurement().value[self.index])
        if self.y_old is None:
            self.y_old = y
        p = self.kp * (r - y)
        self.d_term = self.ad * self.d_term + self.bd * (self.y_old - y)
        v = p + self.i_term + self.d_term
        u = min(max(v, self.u_min), self.u_max)
        if self.ti_s != math.inf and u == v:
            self.i_term += self.kp * self.h_s / self.ti_s * (r - y)
        self.y_old = y
        return np.array([u])
