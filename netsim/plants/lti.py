"""Linear time-invariant plants: continuous (exact by matrix exponentials) and
discrete (a sampled-data model used as the plant itself)."""
from __future__ import annotations

from typing import Any

import numpy as np
from scipy.linalg import expm

from ..core.kernel import Phase, Simulation
from ..errors import ConfigurationError
from .base import Plant


class LTIPlant(Plant):
    """dx/dt = A x + B u, integrated exactly with matrix exponentials.

    ``[[A, B], [0, 0]] * dt`` is exponentiated as one block, which is valid for
    singular A; the result is cached per interval length (rounded to 1 ps), so
    periodic loops compute it a handful of times.
    """

    def __init__(self, sim: Simulation, name: str, A: Any, B: Any, x0: Any,
                 u0: Any = None) -> None:
        self.A = np.atleast_2d(np.asarray(A, dtype=float))
        self.B = np.asarray(B, dtype=float)
        n = self.A.shape[0]
        if self.A.shape != (n, n):
            raise ConfigurationError(f"{name}: A must be square, got {self.A.shape}")
        if self.B.ndim == 1:
            self.B = self.B.reshape(n, -1)
        if self.B.shape[0] != n:
            raise ConfigurationError(f"{name}: B must have {n} rows, got {self.B.shape}")
        super().__init__(sim, name, x0, self.B.shape[1], u0)
        if self.n_states != n:
            raise ConfigurationError(f"{name}: x0 has {self.n_states} entries, A is {n}x{n}")
        self._cache: dict[int, tuple[np.ndarray, np.ndarray]] = {}

    def discretize(self, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """(Phi, Gamma) = (e^{A dt}, integral_0^dt e^{A s} ds B).

        Cached by ``dt`` rounded to 1 ps: event times computed as sums of
        floats differ in the last bits, and a picosecond changes the state by
        about 1e-12 of its rate, far below any tolerance that matters.
        """
        key = int(round(dt * 1e12))
        hit = self._cache.get(key)
        if hit is not None:
            return hit
        n, m = self.n_states, self.n_inputs
        M = np.zeros((n + m, n + m))
        M[:n, :n] = self.A
        M[:n, n:] = self.B
        E = expm(M * (key * 1e-12))
        out = (E[:n, :n], E[:n, n:])
        if len(self._cache) > 4096:
            self._cache.clear()
        self._cache[key] = out
        return out

    def flow(self, t0: float, x0: np.ndarray, u: np.ndarray, dt: float) -> np.ndarray:
        Phi, Gamma = self.discretize(dt)
        return Phi @ x0 + Gamma @ u

    def derivative(self, t: float, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        return self.A @ x + self.B @ u


class DiscreteLTIPlant(Plant):
    """x(k+1) = A x(k) + B u(k) at t = (k+1) period_s: a sampled-data model
    used as the plant itself (the state jumps at the sampling instants, in the
    ``PLANT`` phase, with the input held since the previous instant).

    Between instants the state is constant; a sample at k period_s sees
    x(k), and an input applied at k period_s acts on x(k+1).
    """

    def __init__(self, sim: Simulation, name: str, A: Any, B: Any, x0: Any, period_s: float,
                 u0: Any = None) -> None:
        self.A = np.atleast_2d(np.asarray(A, dtype=float))
        self.B = np.atleast_2d(np.asarray(B, dtype=float))
        super().__init__(sim, name, x0, self.B.shape[1], u0)
        self.period_s = period_s
        self.steps = 0
        sim.every(period_s, Phase.PLANT, self._step, offset_s=period_s)

    def flow(self, t0: float, x0: np.ndarray, u: np.ndarray, dt: float) -> np.ndarray:
        return x0

    def _step(self, k: int) -> None:
        self.advance()
        self.x = self.A @ self.x + self.B @ self.u
        self.steps += 1
