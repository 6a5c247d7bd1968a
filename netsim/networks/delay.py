"""Delay models: how long one packet takes on a point-to-point network.

Concrete models are data (frozen dataclasses) checked on construction; the
networks of :mod:`netsim.networks.point_to_point` draw from them.
"""
from __future__ import annotations

import csv
from abc import ABC, abstractmethod
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import ConfigurationError


class DelayModel(ABC):
    """How long one packet takes.

    Contract:

    1. ``sample(rng)`` returns one delay in seconds, finite and >= 0, drawn
       only from ``rng`` (the network's own stream), so runs are reproducible;
    2. draws are independent: a model keeps no state between packets;
    3. invalid parameters raise :class:`~netsim.errors.ConfigurationError`
       on construction, never at the first draw.
    """

    @abstractmethod
    def sample(self, rng: np.random.Generator) -> float:
        """One packet's delay."""


@dataclass(frozen=True)
class ConstantDelay(DelayModel):
    """The same delay for every packet."""

    delay_s: float = 0.0

    def __post_init__(self) -> None:
        if self.delay_s < 0:
            raise ConfigurationError(f"delay must be >= 0, got {self.delay_s} s")

    def sample(self, rng: np.random.Generator) -> float:
        return self.delay_s


@dataclass(frozen=True)
class GaussianDelay(DelayModel):
    """Gaussian delay truncated below at ``min_s`` (by redrawing).

    The case study's UWB delay (thesis 3.1.1, 206.2 ms mean and 41.4 ms std)
    is one such model; its numbers live with the case study, not here.
    """

    mean_s: float
    std_s: float
    min_s: float = 0.0

    def __post_init__(self) -> None:
        if self.std_s < 0 or self.min_s < 0:
            raise ConfigurationError("std_s and min_s must be >= 0")
        if self.std_s == 0 and self.mean_s < self.min_s:
            raise ConfigurationError("a zero-std delay below min_s can never be drawn")

    def sample(self, rng: np.random.Generator) -> float:
        while True:
            d = self.mean_s + self.std_s * rng.standard_normal()
            if d >= self.min_s:
                return d


@dataclass(frozen=True)
class EmpiricalDelay(DelayModel):
    """Delays resampled (with replacement) from measured values."""

    values_s: tuple[float, ...]

    def __post_init__(self) -> None:
        if len(self.values_s) == 0:
            raise ConfigurationError("an empirical delay needs at least one value")
        if min(self.values_s) < 0:
            raise ConfigurationError("measured delays must be >= 0")
        object.__setattr__(self, "_array", np.asarray(self.values_s, dtype=float))

    def sample(self, rng: np.random.Generator) -> float:
        arr = self._array  # type: ignore[attr-defined]
        return float(arr[rng.integers(len(arr))])

    @classmethod
    def from_csv(cls, path: str | Path, column: str, scale_s: float = 1.0) -> "EmpiricalDelay":
        """Read ``column`` of a CSV file (lines starting with ``#`` are
        comments), times ``scale_s`` seconds per unit."""
        return cls(tuple(v * scale_s for v in read_csv_column(path, column)))


def read_csv_column(path: str | Path, column: str) -> list[float]:
    """The numbers of one column of a CSV file with ``#`` comment lines."""
    path = Path(path)
    with path.open(newline="") as fh:
        lines = [ln for ln in fh if ln.strip() and not ln.lstrip().startswith("#")]
    reader = csv.DictReader(lines)
    if reader.fieldnames is None or column not in reader.fieldnames:
        raise ConfigurationError(f"{path}: no column {column!r}; columns: {reader.fieldnames}")
    values = []
    for lineno, row in enumerate(reader, start=2):
        try:
            values.append(float(row[column]))
        except (TypeError, ValueError):
            raise ConfigurationError(f"{path}: data row {lineno}: column {column!r} is "
                             f"not a number: {row[column]!r}") from None
    return values
