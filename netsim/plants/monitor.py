"""The true state of a run: a plant's state traced on a grid
(:func:`record_states`), and kept in memory at every instant it was read
(:class:`StateHistory`), so that what a controller claims about the state
at a sample's instant can be checked against the truth there."""
from __future__ import annotations

from typing import Any, Callable, Iterable, Sequence

import numpy as np

from ..core.kernel import Phase
from ..core.trace import TraceRecord, to_ns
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


class StateHistory:
    """The true state at every instant a sensor or a state monitor read the
    plant, kept in memory (no trace record: logs stay as they were).

    It listens to the trace: on each record of ``kinds`` (default: a
    sensor's ``sample`` and :func:`record_states`' ``state``) it stores
    ``read()`` under the record's instant, in integer nanoseconds. Those
    are the instants a measurement's ``sample_time_s`` can carry, so the
    truth at a measurement's instant is known whatever the sampling grid
    (a sensor delayed by its node's CPU samples off its period).

    It never integrates the plant itself: it reads only when the plant is
    already at the current time (someone read or changed it at this
    instant), so the run is the same with or without it. A sample of
    another plant at an instant where this one was not read is skipped, and
    :meth:`at` then answers None for it.

    Parameters
    ----------
    plant : Plant
    read : callable, optional
        What to keep (default: a copy of the plant's state), called at the
        instant; e.g. the state split per body, or derived quantities.
    kinds : iterable of str
        The record kinds that trigger a capture.
    derive : callable, optional
        What :meth:`at` answers, from what was kept: ``derive(kept)``,
        computed when an instant is first asked for, not at every capture
        (a run keeps the truth at every sample and asks for it at the plans'
        instants only: 299 of 600 on a 6.4 replica run).
    """

    def __init__(self, plant: Plant, read: Callable[[], Any] | None = None,
                 kinds: Iterable[str] = ("sample", "state"),
                 derive: Callable[[Any], Any] | None = None) -> None:
        self.plant = plant
        self._read = read if read is not None else (lambda: plant.state)
        self._kinds = frozenset(kinds)
        self._by_ns: dict[int, Any] = {}
        self._derive = derive
        self._derived: dict[int, Any] = {}
        plant.sim.trace.subscribe(self._on_record, self._kinds)

    def _on_record(self, record: TraceRecord) -> None:
        if record.kind not in self._kinds:
            return
        ns = to_ns(record.time_s)
        # the plant must already be at this instant: reading it here must not
        # split its integration (that would change the run)
        if ns not in self._by_ns and self.plant.t == self.plant.sim.now:
            self._by_ns[ns] = self._read()

    def at(self, time_s: float) -> Any | None:
        """What was kept at ``time_s`` (to the nanosecond), or None; with
        ``derive``, ``derive`` of it (computed once per instant)."""
        ns = to_ns(time_s)
        if self._derive is None:
            return self._by_ns.get(ns)
        derived = self._derived.get(ns)
        if derived is None:
            kept = self._by_ns.get(ns)
            if kept is None:
                return None
            derived = self._derived[ns] = self._derive(kept)
        return derived

    def __len__(self) -> int:
        return len(self._by_ns)
