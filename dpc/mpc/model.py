"""The system a distributed MPC is designed for: M agents of a linear
discrete-time model x+ = A x + B u, partitioned by agents (thesis (3.10)),
and what the coordinates of one agent are.

The case study builds one (:func:`dpc.casestudy.model.carts_model`); the
design, the QP and the agents read nothing else of the plant.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from netsim import ConfigurationError

Blocks = list[list[np.ndarray]]


def partition(M: np.ndarray, row_sizes: Sequence[int], col_sizes: Sequence[int]) -> Blocks:
    """Blocks M_ij of a matrix partitioned by agents (3.10)."""
    rows = np.cumsum([0, *row_sizes])
    cols = np.cumsum([0, *col_sizes])
    if rows[-1] != M.shape[0] or cols[-1] != M.shape[1]:
        raise ConfigurationError(f"block sizes {list(row_sizes)} x {list(col_sizes)} "
                                 f"do not fit {M.shape}")
    return [
        [M[rows[i] : rows[i + 1], cols[j] : cols[j + 1]] for j in range(len(col_sizes))]
        for i in range(len(row_sizes))
    ]


@dataclass(frozen=True)
class AgentLayout:
    """The coordinates of one agent's state and input.

    Chapter 5 measures positions (with delay and noise) and knows velocities
    (5.1); (5.3)'s P selects the positions from the state. The labels and
    units only name rows and columns in the design report.

    Attributes
    ----------
    state_labels : tuple of str
        One per state, with its unit (``"x [mm]"``).
    input_labels : tuple of str
        One per input (``"Fx"``), all in ``input_unit``.
    input_unit : str
    positions : tuple of int
        Indices of the measured positions in the state.
    velocities : tuple of int
        Indices of the known velocities, one per position.
    position_unit : str
    """

    state_labels: tuple[str, ...]
    input_labels: tuple[str, ...]
    input_unit: str
    positions: tuple[int, ...]
    velocities: tuple[int, ...]
    position_unit: str

    def __post_init__(self) -> None:
        n = self.n_states
        if len(self.positions) != len(self.velocities):
            raise ConfigurationError("an agent needs one known velocity per measured position")
        if not all(0 <= k < n for k in (*self.positions, *self.velocities)):
            raise ConfigurationError(f"position or velocity index outside the {n} states")

    @property
    def n_states(self) -> int:
        return len(self.state_labels)

    @property
    def n_inputs(self) -> int:
        return len(self.input_labels)

    def position_select(self) -> np.ndarray:
        """P (n, p) of (5.3): the positions of a state are P^T x."""
        P = np.zeros((self.n_states, len(self.positions)))
        for col, row in enumerate(self.positions):
            P[row, col] = 1.0
        return P

    def assemble(self, position: np.ndarray, velocity: np.ndarray) -> np.ndarray:
        """The state with these positions and velocities (other states zero)."""
        x = np.zeros(self.n_states)
        x[list(self.positions)] = position
        x[list(self.velocities)] = velocity
        return x


@dataclass(frozen=True, eq=False)
class DistributedModel:
    """x+ = A x + B u of M agents with the same layout, agent i's state and
    input being consecutive blocks of x and u.

    Attributes
    ----------
    A, B : arrays
        The discrete-time model (3.12) the design and the QP use.
    state_sizes, input_sizes : tuple of int
        Per agent.
    tau_s : float
        The sampling time of the discrete model (the control period).
    layout : AgentLayout
        Every agent's coordinates.
    A_cont, B_cont : arrays, optional
        The continuous-time model it was discretised from (3.9), if any.
    """

    A: np.ndarray
    B: np.ndarray
    state_sizes: tuple[int, ...]
    input_sizes: tuple[int, ...]
    tau_s: float
    layout: AgentLayout
    A_cont: np.ndarray | None = None
    B_cont: np.ndarray | None = None

    def __post_init__(self) -> None:
        n, m = sum(self.state_sizes), sum(self.input_sizes)
        if self.A.shape != (n, n) or self.B.shape != (n, m):
            raise ConfigurationError(f"A {self.A.shape} and B {self.B.shape} do not fit the "
                                     f"agents' sizes {self.state_sizes}, {self.input_sizes}")
        if len(self.state_sizes) != len(self.input_sizes):
            raise ConfigurationError("one state size and one input size per agent")
        if set(self.state_sizes) != {self.layout.n_states} or \
                set(self.input_sizes) != {self.layout.n_inputs}:
            raise ConfigurationError("every agent must have the layout's state and input sizes")
        if self.tau_s <= 0:
            raise ConfigurationError(f"tau_s must be positive, got {self.tau_s}")

    @property
    def n_agents(self) -> int:
        return len(self.state_sizes)

    def state_slice(self, i: int) -> slice:
        """Agent i's entries of the whole state."""
        start = sum(self.state_sizes[:i])
        return slice(start, start + self.state_sizes[i])

    def input_slice(self, i: int) -> slice:
        """Agent i's entries of the whole input."""
        start = sum(self.input_sizes[:i])
        return slice(start, start + self.input_sizes[i])

    def blocks(self) -> tuple[Blocks, Blocks]:
        """(A_ij, B_ij) of (3.10)."""
        xs, us = self.state_sizes, self.input_sizes
        return partition(self.A, xs, xs), partition(self.B, xs, us)

    def cache_parts(self) -> tuple[bytes | str, ...]:
        """What identifies the model exactly, for cache keys (arrays as bytes:
        a repr would round them)."""
        arrays = [self.A, self.B, self.A_cont, self.B_cont]
        return (*(b"" if a is None else np.ascontiguousarray(a, float).tobytes()
                  for a in arrays),
                repr((self.state_sizes, self.input_sizes, float(self.tau_s).hex(), self.layout)))
