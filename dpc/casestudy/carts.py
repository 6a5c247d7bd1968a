"""Carts in the plane coupled by springs and dampers along a graph (thesis 3.3).

The thesis has two carts and one spring; its future work asks for more, so the
model takes any graph. Per cart the state is ordered as in (3.9):
``[x, x_dot, y, y_dot]`` (mm, mm/s), and the input is ``[F_x, F_y]`` (mN).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from netsim import ConfigurationError, ODEPlant, Simulation, SimulationError

from ..mpc.model import AgentLayout, Blocks, partition
from .params import CaseStudy, SpringParams

STATES_PER_CART = 4
INPUTS_PER_CART = 2
#: A cart's coordinates for DPC: state [x, x_dot, y, y_dot] (3.9), input
#: [F_x, F_y]; UWB measures the positions, the velocities are known (5.1).
CART_LAYOUT = AgentLayout(state_labels=("x [mm]", "vx [mm/s]", "y [mm]", "vy [mm/s]"),
                          input_labels=("Fx", "Fy"), input_unit="mN", positions=(0, 2),
                          velocities=(1, 3), position_unit="mm")


class CoincidentCarts(SimulationError, FloatingPointError):
    """Two carts joined by a spring are at the same point: the spring has no
    direction and the integration cannot go on."""


@dataclass(frozen=True)
class Spring:
    """A spring and damper between carts ``i`` and ``j`` (0-based)."""

    i: int
    j: int
    params: SpringParams = SpringParams()


@dataclass(frozen=True)
class SpringGraph:
    """Carts (masses) and the springs that connect them.

    Attributes
    ----------
    masses_kg : tuple of float
    springs : tuple of Spring
    rest_positions : tuple of (x, y), optional
        Where the carts rest (mm), every spring at its rest length there;
        None: the chain at 45 degrees (:meth:`chain_equilibrium`).
    """

    masses_kg: tuple[float, ...]
    springs: tuple[Spring, ...]
    rest_positions: tuple[tuple[float, float], ...] | None = None

    def __post_init__(self) -> None:
        n = len(self.masses_kg)
        if n < 1 or min(self.masses_kg) <= 0:
            raise ConfigurationError("need at least one cart, all masses positive")
        for s in self.springs:
            if not (0 <= s.i < n and 0 <= s.j < n and s.i != s.j):
                raise ConfigurationError(f"spring ({s.i}, {s.j}) does not join two of "
                                         f"the {n} carts")

    @property
    def n_carts(self) -> int:
        return len(self.masses_kg)

    @property
    def n_states(self) -> int:
        return STATES_PER_CART * self.n_carts

    @property
    def n_inputs(self) -> int:
        return INPUTS_PER_CART * self.n_carts

    def neighbours(self, i: int) -> list[int]:
        """Carts sharing a spring with cart ``i`` (its dynamic neighbours, 4.3)."""
        out = {s.j for s in self.springs if s.i == i} | {s.i for s in self.springs if s.j == i}
        return sorted(out)

    @classmethod
    def chain(cls, case: CaseStudy | None = None) -> "SpringGraph":
        """Carts 0-1-2-... in a chain with the case study's spring (two carts:
        the thesis's system)."""
        case = case or CaseStudy()
        springs = tuple(Spring(i, i + 1, case.spring) for i in range(case.n_agents - 1))
        return cls(tuple(case.masses_kg), springs)

    @classmethod
    def of(cls, case: CaseStudy | None = None) -> "SpringGraph":
        """The carts and springs of ``case.graph`` (:class:`~.params.GraphSpec`),
        with the case's masses and spring. Raises
        :class:`~netsim.errors.ConfigurationError` for a graph that does not fit
        the masses (the experiment files' model says which field)."""
        case = case or CaseStudy()
        g, M, sp = case.graph, case.n_agents, case.spring
        masses = tuple(case.masses_kg)
        if g.kind == "chain":
            return cls.chain(case)
        if g.kind == "ring":
            if M < 3:
                raise ConfigurationError(f"a ring needs at least 3 carts, got {M}")
            radius = sp.l0_mm / (2 * math.sin(math.pi / M))
            ang = [math.pi / 2 + 2 * math.pi * i / M for i in range(M)]
            pos = [(radius * math.cos(a), radius * math.sin(a) - radius) for a in ang]
            springs = tuple(Spring(i, (i + 1) % M, sp) for i in range(M))
            return cls(masses, springs, tuple(pos))
        if g.kind == "grid":
            rows = g.rows or 0
            if rows < 1 or M % rows:
                raise ConfigurationError(f"a grid of {rows} rows cannot hold {M} carts")
            cols = M // rows
            pos = tuple((c * sp.l0_mm, -r * sp.l0_mm) for r in range(rows) for c in range(cols))
            springs = tuple(Spring(r * cols + c, r * cols + c + 1, sp)
                            for r in range(rows) for c in range(cols - 1)) + tuple(
                Spring(r * cols + c, (r + 1) * cols + c, sp)
                for r in range(rows - 1) for c in range(cols))
            return cls(masses, springs, pos)
        if g.kind == "edges":
            if g.positions is None or len(g.positions) != M:
                raise ConfigurationError(f"springs on explicit edges need the {M} carts' rest "
                                         "positions")
            p = np.asarray(g.positions, float)
            springs = tuple(
                Spring(i, j, SpringParams(sp.k_el, sp.h, float(np.hypot(*(p[j] - p[i])))))
                for i, j in g.edges)
            return cls(masses, springs, tuple(map(tuple, p.tolist())))
        raise ConfigurationError(f"unknown graph kind {g.kind!r}")

    def equilibrium(self) -> np.ndarray:
        """Rest positions (n, 2), mm: :attr:`rest_positions`, or the chain at 45 degrees."""
        if self.rest_positions is not None:
            return np.asarray(self.rest_positions, float)
        return self.chain_equilibrium()

    def chain_equilibrium(self, angle_rad: float = math.pi / 4) -> np.ndarray:
        """Positions (n, 2) of a chain at rest: cart 0 at the origin, each next
        one a rest length further along ``angle_rad`` (3.3: 45 degrees)."""
        pos = np.zeros((self.n_carts, 2))
        direction = np.array([math.cos(angle_rad), math.sin(angle_rad)])
        for s in self.springs:
            pos[s.j] = pos[s.i] + s.params.l0_mm * direction
        return pos


def positions_velocities(graph: SpringGraph, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Split a state (4n,) into positions (n, 2) and velocities (n, 2)."""
    s = x.reshape(graph.n_carts, STATES_PER_CART)
    return s[:, [0, 2]], s[:, [1, 3]]


def pack_state(positions: np.ndarray, velocities: np.ndarray) -> np.ndarray:
    """Inverse of :func:`positions_velocities`."""
    n = positions.shape[0]
    s = np.empty((n, STATES_PER_CART))
    s[:, [0, 2]] = positions
    s[:, [1, 3]] = velocities
    return s.reshape(-1)


def spring_forces(graph: SpringGraph, positions: np.ndarray, velocities: np.ndarray) -> np.ndarray:
    """Forces (n, 2) in mN that the springs and dampers put on each cart (3.7).

    For a spring from i to j with d = p_j - p_i, l = |d|, n = d / l:
    F_i = (k (l - l0) + h n . (v_j - v_i)) n, and F_j = -F_i.
    """
    forces = np.zeros_like(positions, dtype=float)
    for s in graph.springs:
        d = positions[s.j] - positions[s.i]
        length = math.hypot(d[0], d[1])
        if length == 0.0:
            raise CoincidentCarts(f"carts {s.i} and {s.j} coincide: spring direction undefined")
        n = d / length
        dv = velocities[s.j] - velocities[s.i]
        f = (s.params.k_el * (length - s.params.l0_mm) + s.params.h * (n @ dv)) * n
        forces[s.i] += f
        forces[s.j] -= f
    return forces


def derivative(graph: SpringGraph, x: np.ndarray, u: np.ndarray) -> np.ndarray:
    """dx/dt of the nonlinear carts (3.7)."""
    p, v = positions_velocities(graph, x)
    acc = (spring_forces(graph, p, v) + u.reshape(-1, 2)) / np.asarray(graph.masses_kg)[:, None]
    return pack_state(v, acc)


def linearize(
    graph: SpringGraph, positions: np.ndarray, velocities: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Continuous-time (A^c, B^c) of (3.9): the Jacobian of (3.7) at a state.

    Derived for any graph and any point, including springs not at rest length
    (pre-tension) and moving carts: with d, l, n as in :func:`spring_forces`,
    P = I - n n^T and dv = v_j - v_i,

    dF_i/dd  = k (n n^T + (1 - l0/l) P) + (h / l) ((n . dv) P + n dv^T P),
    dF_i/ddv = h n n^T.

    At the thesis's equilibrium (45 degrees, at rest) it reduces to (3.8).
    """
    n_c = graph.n_carts
    if velocities is None:
        velocities = np.zeros_like(positions, dtype=float)
    # Jacobians of forces (n,2) w.r.t. positions and velocities (n,2) -> blocks
    dF_dp = np.zeros((n_c, n_c, 2, 2))
    dF_dv = np.zeros((n_c, n_c, 2, 2))
    for s in graph.springs:
        d = positions[s.j] - positions[s.i]
        length = float(np.hypot(*d))
        nv = d / length
        nn = np.outer(nv, nv)
        proj = np.eye(2) - nn
        dv = velocities[s.j] - velocities[s.i]
        k, h, l0 = s.params.k_el, s.params.h, s.params.l0_mm
        J_d = k * (nn + (1 - l0 / length) * proj) + (h / length) * (
            (nv @ dv) * proj + np.outer(nv, dv @ proj)
        )
        J_dv = h * nn
        # F_i depends on d = p_j - p_i: +J wrt p_j, -J wrt p_i; F_j = -F_i.
        for a, sign_a in ((s.i, 1.0), (s.j, -1.0)):
            for b, sign_b in ((s.j, 1.0), (s.i, -1.0)):
                dF_dp[a, b] += sign_a * sign_b * J_d
                dF_dv[a, b] += sign_a * sign_b * J_dv
    A = np.zeros((graph.n_states, graph.n_states))
    B = np.zeros((graph.n_states, graph.n_inputs))
    pos_idx, vel_idx = [0, 2], [1, 3]
    for a in range(n_c):
        ra = STATES_PER_CART * a
        m = graph.masses_kg[a]
        A[ra + 0, ra + 1] = 1.0
        A[ra + 2, ra + 3] = 1.0
        B[ra + 1, 2 * a] = 1.0 / m
        B[ra + 3, 2 * a + 1] = 1.0 / m
        for b in range(n_c):
            rb = STATES_PER_CART * b
            for r in range(2):
                for c in range(2):
                    A[ra + vel_idx[r], rb + pos_idx[c]] = dF_dp[a, b, r, c] / m
                    A[ra + vel_idx[r], rb + vel_idx[c]] = dF_dv[a, b, r, c] / m
    return A, B


def cart_blocks(graph: SpringGraph, A: np.ndarray, B: np.ndarray) -> tuple[Blocks, Blocks]:
    """(A_ij, B_ij) of (3.10): 4-state, 2-input blocks per cart."""
    xs = [STATES_PER_CART] * graph.n_carts
    us = [INPUTS_PER_CART] * graph.n_carts
    return partition(A, xs, xs), partition(B, xs, us)


class SpringCarts(ODEPlant):
    """The nonlinear carts (3.7) as a ``netsim`` plant.

    The state is absolute (positions in the arena); :attr:`equilibrium` is
    the rest state the linear model (3.8) is taken at, so deviations are
    ``state - equilibrium``.

    Parameters
    ----------
    sim : Simulation
    graph : SpringGraph
    x0_deviation : array (4n,)
        Initial state as a deviation from the equilibrium (as chapter 6 gives it).
    equilibrium_positions : array (n, 2), optional
        Rest positions (default: the chain at 45 degrees, 3.3).
    """

    def __init__(
        self,
        sim: Simulation,
        graph: SpringGraph,
        x0_deviation: Any = None,
        equilibrium_positions: np.ndarray | None = None,
        name: str = "carts",
        rtol: float = 1e-9,
        atol: float = 1e-9,
    ) -> None:
        self.graph = graph
        eq_pos = (
            graph.equilibrium()
            if equilibrium_positions is None
            else np.asarray(equilibrium_positions, float)
        )
        self.equilibrium = pack_state(eq_pos, np.zeros_like(eq_pos))
        dev = np.zeros(graph.n_states) if x0_deviation is None else np.asarray(x0_deviation, float)
        super().__init__(sim, name, self.equilibrium + dev, graph.n_inputs, rtol=rtol, atol=atol)

    def derivative(self, t: float, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        return derivative(self.graph, x, u)

    @property
    def deviation(self) -> np.ndarray:
        """State minus equilibrium, now."""
        return self.state - self.equilibrium
