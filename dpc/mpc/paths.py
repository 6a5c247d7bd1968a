"""Goals in time for path tracking (thesis 6.5): a sequence of waypoints,
each a goal position per agent that holds from its time on
(:class:`Waypoints`), and the goal trajectory of the whole team that tube DPC
tracks (:class:`GoalPath`): states and inputs that the nominal model itself
can follow, so that a goal that moves, or stretches the spring, keeps every
agent's problem recursively feasible."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from netsim import ConfigurationError

from .model import AgentLayout, DistributedModel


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


class GoalPath:
    """A goal trajectory of the whole team that the nominal model follows:
    g(k+1) = A g(k) + B ug(k) exactly (A, B the team's (3.12), coupling
    included), with

        ug(k) = u_eq(k) + K (g(k) - x_eq(k)),

    where (x_eq(k), u_eq(k)) is the equilibrium at the waypoints' goal
    positions at k tau (ramped if the waypoints have ``max_rate_mm_s``) and
    K a stabilising gain of the team. g(0) = x_eq(0).

    Why a trajectory and not the goal itself: tube DPC's terminal constraint
    is xhat_i(k+N) = g_i(k+N). Because g is a trajectory of the model, the
    shifted plan extended by ug_i(k+N) ends at g_i(k+N+1) whatever the
    neighbours do (their references end on their g as well), so the
    candidate solution stays feasible as the goal moves, and a goal that
    stretches the spring is held by the force u_eq that balances it: 6.5's
    "configurations far from the equilibria". The stage costs penalise
    xhat - g and uhat - ug.

    Parameters
    ----------
    model : DistributedModel
    waypoints : Waypoints
    K : array (m, n)
        The team's feedback gain.

    Raises
    ------
    ConfigurationError
        If a waypoint is not an equilibrium of the model at rest (no input
        holds the agents there).
    """

    def __init__(self, model: DistributedModel, waypoints: Waypoints, K: np.ndarray) -> None:
        self.model, self.waypoints = model, waypoints
        self.K = np.asarray(K, float)
        self._g: list[np.ndarray] = [self.equilibrium(0)[0]]
        self._u: list[np.ndarray] = []

    def equilibrium(self, k: int) -> tuple[np.ndarray, np.ndarray]:
        """(x_eq, u_eq) of the team at the goal positions of step k: at rest,
        x_eq = A x_eq + B u_eq."""
        m = self.model
        t = k * m.tau_s
        x = np.concatenate([self.waypoints.goal(t, i) for i in range(m.n_agents)])
        r = x - m.A @ x
        u, *_ = np.linalg.lstsq(m.B, r, rcond=None)
        miss = float(np.max(np.abs(m.B @ u - r)))
        if miss > 1e-6 * max(1.0, float(np.max(np.abs(x)))):
            raise ConfigurationError(
                f"goals at {t:.2f} s: {np.round(x, 1).tolist()} is not an equilibrium of the "
                f"model (no input holds it at rest; off by {miss:.3g})")
        return x, u

    def _extend(self, k: int) -> None:
        while len(self._g) <= k:
            j = len(self._g) - 1
            x_eq, u_eq = self.equilibrium(j)
            u = u_eq + self.K @ (self._g[j] - x_eq)
            self._u.append(u)
            self._g.append(self.model.A @ self._g[j] + self.model.B @ u)

    def team(self, k0: int, k1: int) -> tuple[np.ndarray, np.ndarray]:
        """g(k0..k1) (k1 - k0 + 1, n) and ug(k0..k1) (k1 - k0 + 1, m)."""
        self._extend(k1 + 1)
        return np.array(self._g[k0:k1 + 1]), np.array(self._u[k0:k1 + 1])

    def window(self, k: int, i: int, N: int) -> tuple[np.ndarray, np.ndarray]:
        """Agent i's g_i(k..k+N) (N + 1, n_i) and ug_i(k..k+N) (N + 1, m_i):
        the goals of one horizon and the tail input of the shifted plan."""
        g, u = self.team(k, k + N)
        m = self.model
        ui = slice(sum(m.input_sizes[:i]), sum(m.input_sizes[:i + 1]))
        return g[:, m.state_slice(i)], u[:, ui]
