"""The true-state series of a run: a plant's state traced on a grid."""
from __future__ import annotations

from typing import Sequence

import numpy as np

from ..core.kernel import Phase
from .base import Plant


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
