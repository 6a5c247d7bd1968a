"""Where the stations of a radio network are: fixed, a function of time, or
read from a plant's state (a robot carrying a node).

The networks layer does not import plants: a :class:`StatePosition` names
a component of the simulation and reads its ``state`` (any object with a
``state`` array will do) when a position is needed, so the network can be
built, as experiment files build it, before the plant exists.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Mapping, Sequence, Union

from ..errors import ConfigurationError


@dataclass(frozen=True)
class StatePosition:
    """A position read from a component's state:
    ``(x_m, y_m) = offset_m + scale_m * (state[i], state[j])`` with
    ``(i, j) = state``.

    In a file: ``{plant: carts, state: [0, 2], scale_m: 0.001, offset_m: [0, 0]}``
    (the carts' states are in mm, so 0.001 m per unit; ``offset_m`` adds
    the equilibrium when the state is a deviation from it).
    """

    plant: str
    state: tuple[int, int]
    scale_m: float = 1.0
    offset_m: tuple[float, float] = (0.0, 0.0)
    # files give these as mappings: an unknown key is an error, not ignored
    __pydantic_config__ = {"extra": "forbid"}

    def __post_init__(self) -> None:
        if not isinstance(self.plant, str) or not self.plant:
            raise ConfigurationError(f"plant must be a component's name, got {self.plant!r}")
        if len(self.state) != 2 or not all(isinstance(i, int) and not isinstance(i, bool)
                                           and i >= 0 for i in self.state):
            raise ConfigurationError(f"state must be two indices >= 0 (x, y), got "
                                     f"{self.state!r}")
        if not (math.isfinite(self.scale_m) and self.scale_m != 0):
            raise ConfigurationError(f"scale_m must be finite and not 0, got {self.scale_m}")
        if len(self.offset_m) != 2 or not all(math.isfinite(v) for v in self.offset_m):
            raise ConfigurationError(f"offset_m must be (x_m, y_m), got {self.offset_m!r}")

    def _read(self, components: Mapping[str, Any]) -> tuple[Any, str | None]:
        """The component's state now, or None and why it cannot be read."""
        component = components.get(self.plant)
        if component is None:
            return None, f"no component {self.plant!r} in this setup"
        state = getattr(component, "state", None)
        if state is None:
            return None, f"{self.plant!r} has no state to read a position from"
        if max(self.state) >= len(state):
            return None, (f"state index {max(self.state)} is out of range: {self.plant!r} "
                          f"has {len(state)} states")
        return state, None

    def problem(self, components: Mapping[str, Any]) -> str | None:
        """Why this position cannot be read in a simulation whose components
        are ``components`` (None if it can)."""
        return self._read(components)[1]

    def at(self, components: Mapping[str, Any]) -> tuple[float, float]:
        """The position now, from the component's state (a
        :class:`~netsim.errors.ConfigurationError` if it cannot be read)."""
        state, problem = self._read(components)
        if problem:
            raise ConfigurationError(problem)
        i, j = self.state
        return (self.offset_m[0] + self.scale_m * float(state[i]),
                self.offset_m[1] + self.scale_m * float(state[j]))


#: Where a node is: fixed (x_m, y_m), a function of the time in seconds, or a
#: plant's state.
Position = Union[Sequence[float], Callable[[float], Sequence[float]], StatePosition]


class Positions:
    """Node positions in the plane, each fixed, a function of time or read from
    a component of ``components`` (a simulation's, by name)."""

    def __init__(self, network: str, positions: Mapping[str, Position],
                 components: Mapping[str, Any] | None = None) -> None:
        self.network = network
        self._components = components if components is not None else {}
        self._where: dict[str, Position] = {}
        for node, where in positions.items():
            if isinstance(where, Mapping):        # from code: a StatePosition's fields
                where = _state_position(network, node, where)
            if not callable(where) and not isinstance(where, StatePosition) and (
                    len(where) != 2 or not all(math.isfinite(v) for v in where)):
                raise ConfigurationError(f"network {network!r}: the position of {node!r} "
                                         f"must be (x_m, y_m), a function of time or "
                                         f"{{plant, state, scale_m, offset_m}}, got {where!r}")
            if not callable(where) and not isinstance(where, StatePosition):
                where = (float(where[0]), float(where[1]))   # a copy: fixed means fixed
            self._where[node] = where
        #: Whether every position is fixed (none a function of time or a state),
        #: so what depends on them alone may be computed once.
        self.fixed = all(isinstance(w, tuple) for w in self._where.values())

    @property
    def nodes(self) -> list[str]:
        return list(self._where)

    def state_positions(self) -> dict[str, StatePosition]:
        """The positions read from a component's state, by node."""
        return {n: w for n, w in self._where.items() if isinstance(w, StatePosition)}

    def at(self, node: str, t_s: float) -> tuple[float, float]:
        """Where ``node`` is at ``t_s`` (a state position: now, which is ``t_s``
        whenever the network asks)."""
        try:
            where = self._where[node]
        except KeyError:
            raise ConfigurationError(f"network {self.network!r}: node {node!r} has no "
                                     "position") from None
        if isinstance(where, StatePosition):
            try:
                return where.at(self._components)
            except ConfigurationError as exc:
                raise ConfigurationError(f"network {self.network!r}: positions[{node!r}]: "
                                         f"{exc}") from None
        x, y = where(t_s) if callable(where) else where
        return float(x), float(y)

    def distance_m(self, a: str, b: str, t_s: float) -> float:
        (xa, ya), (xb, yb) = self.at(a, t_s), self.at(b, t_s)
        return math.hypot(xa - xb, ya - yb)


def _state_position(network: str, node: str, fields: Mapping[str, Any]) -> StatePosition:
    try:
        return StatePosition(**{k: tuple(v) if k in ("state", "offset_m") else v
                                for k, v in fields.items()})
    except TypeError as exc:
        raise ConfigurationError(f"network {network!r}: positions[{node!r}]: {exc}") from None
