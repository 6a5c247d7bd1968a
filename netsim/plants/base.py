"""The plant contract: continuous plants integrated between events, exact at
event times.

A :class:`Plant` owns its state and the input it holds (zero-order hold). The
state is advanced lazily: whenever someone reads it (a sensor), changes the
input (an actuator) or disturbs it, the plant first integrates from its last
update to now with the input held since then. So it is exact at every event
time, and costs nothing between events.
"""
from __future__ import annotations

from abc import ABC, abstractmethod
from typing import Any, Sequence

import numpy as np

from ..core.kernel import Simulation
from .noise import as_vector

Index = int | slice | Sequence[int] | np.ndarray


class Plant(ABC):
    """Base plant: state ``x`` (n,), held input ``u`` (m,).

    Contract of a plant (a subclass):

    1. :meth:`flow` returns the state at ``t0 + dt`` from ``x0`` at ``t0``
       with ``u`` held constant, for any ``dt > 0``, without side effects
       (it may cache by ``dt``); this is all a subclass must give;
    2. :meth:`derivative` is optional (plants with only a closed-form flow
       leave it out);
    3. the base integrates lazily: :meth:`advance` moves ``x`` to the current
       time before every read (:attr:`state`), input change
       (:meth:`set_input`) and :meth:`disturb`, so the state is exact at every
       event and costs nothing between events;
    4. a plant registers itself with the simulation under ``name`` (so
       sensors, actuators and logs can find it) and raises
       :class:`~netsim.errors.ConfigurationError` for inconsistent shapes on
       construction; one that cannot integrate raises
       :class:`~netsim.errors.SimulationError`.

    Plants are built by code (a setup plug-in), from their matrices or
    functions; a plug-in whose files name plants resolves those names through
    a registry of its own (as the case study's plug-in does).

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
        now = self.sim.now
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
