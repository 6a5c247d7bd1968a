"""Execution-time models of task segments.

A segment's code runs when the segment starts on the CPU; the CPU is then busy
for the segment's execution time, which comes from one of these models.
"""
from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import ConfigurationError, SimulationError
from .draws import check_truncated_normal, truncated_normal
from .registry import Registry

exec_time_registry: Registry["ExecutionTime"] = Registry("execution-time model")


class ExecutionTime(ABC):
    """How long a segment keeps the CPU.

    Contract:

    1. ``sample(rng, wall_s)`` returns one CPU time in seconds, finite and
       >= 0, drawn only from ``rng`` (the task's stream);
    2. ``wall_s`` is the measured wall-clock time of the segment's Python
       code, and only models whose :attr:`needs_wall_time` is True get a real
       one (the others get 0 and ignore it);
    3. invalid parameters raise :class:`~netsim.errors.ConfigurationError`
       on construction; a concrete model is registered in
       :data:`exec_time_registry` under the name files use;
    4. :attr:`constant_s` is what every ``sample`` returns if that never
       changes (it draws nothing and ignores ``wall_s``), else None; tasks
       then take it without the call.
    """

    #: The value of every sample, for a model that always returns the same (item 4).
    constant_s: float | None = None

    @abstractmethod
    def sample(self, rng: np.random.Generator, wall_s: float) -> float:
        """Execution time of one run of the segment, in seconds."""

    @property
    def needs_wall_time(self) -> bool:
        """Whether the segment's code must be timed with a wall clock."""
        return False


@exec_time_registry.register("constant")
@dataclass(frozen=True)
class ConstantTime(ExecutionTime):
    """The same execution time every run."""

    time_s: float = 0.0

    def __post_init__(self) -> None:
        if not 0 <= self.time_s < math.inf:     # also refuses NaN
            raise ConfigurationError(f"execution time must be >= 0 and finite, got "
                                     f"{self.time_s} s")
        object.__setattr__(self, "constant_s", float(self.time_s))   # (frozen)

    def sample(self, rng: np.random.Generator, wall_s: float) -> float:
        return self.time_s


@exec_time_registry.register("uniform")
@dataclass(frozen=True)
class UniformTime(ExecutionTime):
    """Uniform on [low_s, high_s]."""

    low_s: float
    high_s: float

    def __post_init__(self) -> None:
        if not 0 <= self.low_s <= self.high_s < math.inf:
            raise ConfigurationError(f"need 0 <= low_s <= high_s, finite, got {self.low_s}, "
                                     f"{self.high_s}")

    def sample(self, rng: np.random.Generator, wall_s: float) -> float:
        return float(rng.uniform(self.low_s, self.high_s))


@exec_time_registry.register("gaussian")
@dataclass(frozen=True)
class GaussianTime(ExecutionTime):
    """Gaussian with mean and std, truncated below at ``min_s`` by redrawing
    (finite parameters, ``mean_s >= min_s``: :mod:`netsim.core.draws`)."""

    mean_s: float
    std_s: float
    min_s: float = 0.0

    def __post_init__(self) -> None:
        check_truncated_normal(self.mean_s, self.std_s, self.min_s)

    def sample(self, rng: np.random.Generator, wall_s: float) -> float:
        return truncated_normal(rng, self.mean_s, self.std_s, self.min_s)


@exec_time_registry.register("measured")
@dataclass(frozen=True)
class MeasuredTime(ExecutionTime):
    """The measured wall-clock time of the segment's code times ``scale``.

    With this model a slow solver really delays what the task does next.
    ``min_s`` is a floor (e.g. the target CPU's fixed cost).
    """

    scale: float = 1.0
    min_s: float = 0.0

    def __post_init__(self) -> None:
        if not (0 <= self.scale < math.inf and 0 <= self.min_s < math.inf):
            raise ConfigurationError(f"scale and min_s must be >= 0 and finite, got "
                                     f"{self.scale}, {self.min_s}")

    @property
    def needs_wall_time(self) -> bool:
        return True

    def sample(self, rng: np.random.Generator, wall_s: float) -> float:
        return max(self.min_s, self.scale * wall_s)


@dataclass(frozen=True)
class ReturnedTime(ExecutionTime):
    """The segment's code returns its own execution time, as a TrueTime code
    function does (seconds; negative, or ``FINISHED``, ends the job).

    Opt-in (:data:`RETURNED`), so that code which happens to return a number
    (``lambda job: event.notify_all()`` returns a count) keeps its model's
    time. The task reads the returned value; this model is never sampled,
    and it is not in :data:`exec_time_registry`: experiment files name the
    models of blocks whose code returns nothing.
    """

    def sample(self, rng: np.random.Generator, wall_s: float) -> float:
        raise SimulationError("a segment with RETURNED time must return its execution time "
                              "from its code")


#: Execution time of a segment whose code returns it (:class:`ReturnedTime`).
RETURNED = ReturnedTime()


def as_exec_time(value: ExecutionTime | float | int | None) -> ExecutionTime:
    """Accept a model, a constant number of seconds, or None (zero)."""
    if value is None:
        return ConstantTime(0.0)
    if isinstance(value, ExecutionTime):
        return value
    return ConstantTime(float(value))


def exec_time_from_spec(spec: "ExecutionTime | float | int | dict[str, Any] | None"
                        ) -> ExecutionTime:
    """An experiment file's execution time: seconds (a constant), or a mapping
    ``{model: <registry name>, <parameters>}`` (``{model: measured, scale: 10}``).
    Raises ConfigurationError (a ValueError) naming the known models or the bad parameter."""
    if not isinstance(spec, dict):
        return as_exec_time(spec)
    params = dict(spec)
    model = params.pop("model", None)
    if model not in exec_time_registry:
        raise ConfigurationError(f"unknown execution-time model {model!r}; known: "
                         + ", ".join(exec_time_registry.names()))
    try:
        return exec_time_registry.get(model)(**params)
    except TypeError as exc:     # files are checked before (netsim.experiments.components)
        raise ConfigurationError(f"{model}: {exc}") from None

