"""Nonlinear plants: dx/dt = f(t, x, u) integrated by ``scipy.integrate.solve_ivp``."""
from __future__ import annotations

from typing import Any, Callable

import numpy as np
from scipy.integrate import solve_ivp

from ..core.kernel import Simulation
from ..errors import SimulationError
from .base import Plant


class ODEPlant(Plant):
    """dx/dt = f(t, x, u), integrated with ``scipy.integrate.solve_ivp``.

    Subclass and override :meth:`derivative` (or pass ``f``); override
    :meth:`flow` where a closed form exists.

    Parameters
    ----------
    f : callable(t, x, u) -> dx/dt, optional
    method, rtol, atol :
        Passed to ``solve_ivp`` (defaults: ``"RK45"``, 1e-9, 1e-12).
    """

    def __init__(self, sim: Simulation, name: str, x0: Any, n_inputs: int,
                 f: Callable[[float, np.ndarray, np.ndarray], np.ndarray] | None = None,
                 u0: Any = None, method: str = "RK45", rtol: float = 1e-9,
                 atol: float = 1e-12) -> None:
        super().__init__(sim, name, x0, n_inputs, u0)
        self._f = f
        self.method = method
        self.rtol = rtol
        self.atol = atol

    def derivative(self, t: float, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        if self._f is None:
            raise NotImplementedError(f"{type(self).__name__}: give f or override derivative")
        return np.asarray(self._f(t, x, u), dtype=float)

    def flow(self, t0: float, x0: np.ndarray, u: np.ndarray, dt: float) -> np.ndarray:
        sol = solve_ivp(lambda t, x: self.derivative(t, x, u), (t0, t0 + dt), x0,
                        method=self.method, rtol=self.rtol, atol=self.atol)
        if not sol.success:
            raise SimulationError(f"{self.name}: integration failed on "
                               f"[{t0}, {t0 + dt}] s: {sol.message}")
        return sol.y[:, -1]
