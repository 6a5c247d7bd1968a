"""Goals in time for path tracking (thesis 6.5): a sequence of waypoints,
each a goal position per agent that holds from its time on."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from netsim import ConfigurationError

from .model import AgentLayout


@dataclass(frozen=True)
class Waypoints:
    """Goals x_goal^[i] (deviation coordinates) switched at given times.

    Parameters
    ----------
    times_s : sequence of float
        Increasing switching times; the first goal holds from ``times_s[0]``.
    positions : sequence of (M, p) arrays
        Goal positions of each agent at each waypoint (the positions of
        ``layout``); goal velocities are zero.
    max_rate_mm_s : float, optional
        If set, a goal moves towards the next waypoint at this speed instead of
        jumping: 6.5's shifted terminal constraint then stays reachable (a jump
        larger than the terminal set can absorb in N steps makes the i-DPC
        problems infeasible until the references catch up).
    layout : AgentLayout
        Where the positions sit in an agent's state (:meth:`goal`).
    """

    times_s: tuple[float, ...]
    positions: tuple[np.ndarray, ...]
    max_rate_mm_s: float | None = None
    layout: AgentLayout = field(kw_only=True)

    def __post_init__(self) -> None:
        if len(self.times_s) != len(self.positions) or not self.times_s:
            raise ConfigurationError("waypoints need as many times as goals, at least one")
        if any(b <= a for a, b in zip(self.times_s, self.times_s[1:])):
            raise ConfigurationError("waypoint times must increase")

    @classmethod
    def of(cls, times_s: Sequence[float], positions: Sequence[Sequence[Sequence[float]]],
           max_rate_mm_s: float | None = None, *, layout: AgentLayout) -> "Waypoints":
        return cls(tuple(float(t) for t in times_s),
                   tuple(np.asarray(p, float) for p in positions), max_rate_mm_s, layout=layout)

    def index_at(self, t_s: float) -> int:
        return max(0, int(np.searchsorted(self.times_s, t_s + 1e-9, side="right")) - 1)

    def position(self, t_s: float, agent: int) -> np.ndarray:
        """Goal position of ``agent`` at ``t_s`` (ramped if ``max_rate_mm_s``)."""
        i = self.index_at(t_s)
        target = self.positions[i][agent]
        if self.max_rate_mm_s is None or i == 0:
            return target.copy()
        start = self._ramp_start(i, agent)
        step = target - start
        dist = float(np.linalg.norm(step))
        travelled = self.max_rate_mm_s * (t_s - self.times_s[i])
        if dist == 0.0 or travelled >= dist:
            return target.copy()
        return start + step * (travelled / dist)

    def _ramp_start(self, i: int, agent: int) -> np.ndarray:
        """Where the goal of waypoint i starts moving from: the previous goal as
        it stood at time t_i."""
        prev = Waypoints(self.times_s[:i], self.positions[:i], self.max_rate_mm_s,
                         layout=self.layout)
        return prev.position(self.times_s[i], agent)

    def goal(self, t_s: float, agent: int) -> np.ndarray:
        """Goal state of ``agent`` at time ``t_s``: its goal position, at rest."""
        p = self.position(t_s, agent)
        return self.layout.assemble(p, np.zeros_like(p))
