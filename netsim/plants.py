"""Continuous plants integrated between events, exact at event times.

A :class:`Plant` owns its state and the input it holds (zero-order hold). The
state is advanced lazily: whenever someone reads it (a sensor), changes the
input (an actuator) or disturbs it, the plant first integrates from its last
update to now with the input held since then. So it is exact at every event
time, and costs nothing between events.

Subclasses implement :meth:`Plant.flow` (the solution over one interval with
constant input): :class:`LTIPlant` by matrix exponentials, :class:`ODEPlant`
by ``scipy.integrate.solve_ivp`` or a closed form it overrides.
"""
from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, Callable, Sequence

import numpy as np
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from .kernel import Phase, Simulation
from .noise import NoiseModel, as_noise, as_vector
from .registry import Registry

plant_registry: Registry["Plant"] = Registry("plant")

Index = int | slice | Sequence[int] | np.ndarray


class Plant(ABC):
    """Base plant: state ``x`` (n,), held input ``u`` (m,).

    Parameters
    ----------
    sim : Simulation
    name : str
    x0 : array (n,)
    n_inputs : int
    u0 : array (m,), optional
        Input held until the first actuation (zeros).
    """

    def __init__(self, sim: Simulation, name: str, x0: Any, n_inputs: int,
                 u0: Any = None) -> None:
        self.sim = sim
        self.name = name
        self.x = np.array(x0, dtype=float).reshape(-1)
        self.n_states = self.x.size
        self.n_inputs = int(n_inputs)
        self.u = (np.zeros(self.n_inputs) if u0 is None
                  else as_vector(u0, self.n_inputs, f"{name}: u0"))
        self.t = sim.now
        sim.add(name, self)

    @abstractmethod
    def flow(self, t0: float, x0: np.ndarray, u: np.ndarray, dt: float) -> np.ndarray:
        """State at ``t0 + dt`` from ``x0`` at ``t0`` with ``u`` held constant."""

    def derivative(self, t: float, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """dx/dt (optional for plants that only have a closed-form flow)."""
        raise NotImplementedError(f"{type(self).__name__} defines no derivative")

    # -- lazy integration --------------------------------------------------
    def advance(self) -> None:
        """Integrate the state up to the current simulated time."""
        now = self.sim.env._now
        dt = now - self.t
        if dt > 0.0:
            self.x = self.flow(self.t, self.x, self.u, dt)
            self.t = now

    @property
    def state(self) -> np.ndarray:
        """The state now (a copy)."""
        self.advance()
        return self.x.copy()

    def set_input(self, u: Any, channels: Index | None = None) -> None:
        """Hold a new input from now on (all channels, or the given ones)."""
        self.advance()
        u = np.asarray(u, dtype=float)
        if channels is None:
            self.u = as_vector(u, self.n_inputs, f"{self.name}: input")
        else:
            new = self.u.copy()
            new[channels] = u
            self.u = new

    def disturb(self, dx: Any) -> None:
        """Add ``dx`` to the state now (an impulsive disturbance)."""
        self.advance()
        self.x = self.x + np.asarray(dx, dtype=float)


@plant_registry.register("lti")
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
            raise ValueError(f"{name}: A must be square, got {self.A.shape}")
        if self.B.ndim == 1:
            self.B = self.B.reshape(n, -1)
        if self.B.shape[0] != n:
            raise ValueError(f"{name}: B must have {n} rows, got {self.B.shape}")
        super().__init__(sim, name, x0, self.B.shape[1], u0)
        if self.n_states != n:
            raise ValueError(f"{name}: x0 has {self.n_states} entries, A is {n}x{n}")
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


@plant_registry.register("ode")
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
            raise RuntimeError(f"{self.name}: integration failed on "
                               f"[{t0}, {t0 + dt}] s: {sol.message}")
        return sol.y[:, -1]


class PeriodicDisturbance:
    """Process noise: adds ``G w`` to a plant's state every ``period_s``.

    Draws come from the stream ``plant/<plant>/<name>``; the impulse lands in
    the ``PLANT`` phase, before any sample at the same instant, so a sample at
    ``k * period_s`` sees the disturbance of the step that ends there.

    Parameters
    ----------
    plant : Plant
    noise : NoiseModel or dict
    period_s : float
    G : array (n, d), optional
        How the noise enters the state (identity when d == n).
    offset_s : float
        Time of the first impulse (default: one period).
    """

    def __init__(self, plant: Plant, noise: NoiseModel | dict, period_s: float,
                 G: Any = None, offset_s: float | None = None,
                 name: str = "disturbance") -> None:
        self.plant = plant
        self.noise = as_noise(noise)
        assert self.noise is not None
        self.G = np.eye(plant.n_states) if G is None else np.asarray(G, dtype=float)
        if self.G.shape != (plant.n_states, self.noise.dim):
            raise ValueError(f"{plant.name}: disturbance matrix G must be "
                             f"{plant.n_states}x{self.noise.dim}, got {self.G.shape}")
        self.source = f"{plant.name}/{name}"
        self._rng = plant.sim.rng(f"plant/{self.source}")
        plant.sim.every(period_s, Phase.PLANT, self._apply,
                        offset_s=period_s if offset_s is None else offset_s)

    def _apply(self, k: int) -> None:
        w = self.noise.sample(self._rng)
        self.plant.disturb(self.G @ w)
        self.plant.sim.record("disturbance", self.source, k=k, w=w.tolist())


@plant_registry.register("discrete_lti")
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


def record_states(plant: Plant, period_s: float, offset_s: float = 0.0,
                  parts: dict[str, tuple[Sequence[int], Sequence[int]]] | None = None) -> None:
    """Trace the plant's state and held input every ``period_s`` (kind
    ``state``, in the ``MONITOR`` phase, so after everything else at that
    instant): the true-state series of logs, metrics and figures.

    ``parts`` splits a plant made of several bodies: one record per part,
    under the part's name, with the state and input entries it lists
    (``{"robot1": ([0, 1, 2, 3], [0, 1]), ...}``).
    """
    sim = plant.sim
    if parts is None:
        def sample(k: int) -> None:
            sim.record("state", plant.name, x=plant.state.tolist(), u=plant.u.tolist())
    else:
        index = [(name, np.asarray(xi, int), np.asarray(ui, int))
                 for name, (xi, ui) in parts.items()]

        def sample(k: int) -> None:
            x, u = plant.state, plant.u
            for name, xi, ui in index:
                sim.record("state", name, x=x[xi].tolist(), u=u[ui].tolist())

    sim.every(period_s, Phase.MONITOR, sample, offset_s=offset_s)
