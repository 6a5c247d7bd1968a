"""Process noise: impulses added to a plant's state on a period."""
from __future__ import annotations

from typing import Any

import numpy as np

from ..core.kernel import Phase
from ..errors import ConfigurationError
from .base import Plant
from .noise import NoiseModel, as_noise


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
            raise ConfigurationError(f"{plant.name}: disturbance matrix G must be "
                             f"{plant.n_states}x{self.noise.dim}, got {self.G.shape}")
        self.source = f"{plant.name}/{name}"
        self._rng = plant.sim.rng(f"plant/{self.source}")
        plant.sim.every(period_s, Phase.PLANT, self._apply,
                        offset_s=period_s if offset_s is None else offset_s)

    def _apply(self, k: int) -> None:
        w = self.noise.sample(self._rng)
        self.plant.disturb(self.G @ w)
        self.plant.sim.record("disturbance", self.source, k=k, w=w.tolist())
