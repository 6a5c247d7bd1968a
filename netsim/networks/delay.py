"""Delay models: how long one packet takes on a point-to-point network.

Concrete models are data (frozen dataclasses) checked on construction; the
networks of :mod:`netsim.networks.point_to_point` draw from them.
"""
from __future__ import annotations

import csv
import math
from abc import ABC, abstractmethod
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..core.draws import check_truncated_normal, truncated_normal
from ..core.kernel import LONGEST_RUN_S
from ..errors import ConfigurationError


class DelayModel(ABC):
    """How long one packet takes.

    Contract:

    1. ``sample(rng)`` returns one delay in seconds, finite and >= 0, drawn
       only from ``rng`` (the network's own stream), so runs are reproducible;
    2. draws are independent: a model keeps no state between packets;
    3. invalid parameters raise :class:`~netsim.errors.ConfigurationError`
       on construction, never at the first draw;
    4. ``least_s`` is a lower bound of every draw (default 0), so that a
       consumer can refuse a set-up no packet can satisfy;
    5. :attr:`constant_s` is every draw's value if it never changes (the
       model draws nothing), else None; networks then take it without the
       call.
    """

    #: The value of every draw, for a model that always gives the same (item 5).
    constant_s: float | None = None

    @abstractmethod
    def sample(self, rng: np.random.Generator) -> float:
        """One packet's delay."""

    @property
    def least_s(self) -> float:
        """No draw is shorter than this."""
        return 0.0


@dataclass(frozen=True)
class ConstantDelay(DelayModel):
    """The same delay for every packet."""

    delay_s: float = 0.0

    def __post_init__(self) -> None:
        if not 0 <= self.delay_s <= LONGEST_RUN_S:     # also refuses NaN
            raise ConfigurationError(f"delay must be >= 0 and at most {LONGEST_RUN_S:.0f} s "
                                     f"(2**22 s, the longest run), got {self.delay_s} s")
        object.__setattr__(self, "constant_s", float(self.delay_s))   # (frozen)

    def sample(self, rng: np.random.Generator) -> float:
        return self.delay_s

    @property
    def least_s(self) -> float:
        return self.delay_s


@dataclass(frozen=True)
class GaussianDelay(DelayModel):
    """Gaussian delay truncated below at ``min_s`` (by redrawing).

    The parameters are finite, ``std_s`` and ``min_s`` are >= 0 and
    ``mean_s >= min_s``, so that redrawing ends (:mod:`netsim.core.draws`).
    The case study's UWB delay (thesis 3.1.1, 206.2 ms mean and 41.4 ms std)
    is one such model; its numbers live with the case study, not here.
    """

    mean_s: float
    std_s: float
    min_s: float = 0.0

    def __post_init__(self) -> None:
        check_truncated_normal(self.mean_s, self.std_s, self.min_s)
        for name, value in (("mean_s", self.mean_s), ("std_s", self.std_s)):
            if value > LONGEST_RUN_S:   # (past 1e299 s a draw is no time of the grid)
                raise ConfigurationError(f"{name} must be at most {LONGEST_RUN_S:.0f} s "
                                         f"(2**22 s, the longest run), got {value} s")

    def sample(self, rng: np.random.Generator) -> float:
        return truncated_normal(rng, self.mean_s, self.std_s, self.min_s)

    @property
    def least_s(self) -> float:
        return self.min_s


@dataclass(frozen=True)
class EmpiricalDelay(DelayModel):
    """Delays resampled (with replacement) from measured values (finite, >= 0)."""

    values_s: tuple[float, ...]

    def __post_init__(self) -> None:
        if len(self.values_s) == 0:
            raise ConfigurationError("an empirical delay needs at least one value")
        bad = next((i for i, v in enumerate(self.values_s) if not 0 <= v <= LONGEST_RUN_S),
                   None)
        if bad is not None:
            raise ConfigurationError(f"values_s: measured delays must be >= 0 and at most "
                                     f"{LONGEST_RUN_S:.0f} s (the longest run); "
                                     f"value {bad + 1} of {len(self.values_s)} is "
                                     f"{self.values_s[bad]}")
        object.__setattr__(self, "_array", np.asarray(self.values_s, dtype=float))

    def sample(self, rng: np.random.Generator) -> float:
        arr = self._array  # type: ignore[attr-defined]
        return float(arr[rng.integers(len(arr))])

    @property
    def least_s(self) -> float:
        return float(min(self.values_s))

    @classmethod
    def from_csv(cls, path: str | Path, column: str, scale_s: float = 1.0) -> "EmpiricalDelay":
        """Read ``column`` of a CSV file (lines starting with ``#`` are
        comments), times ``scale_s`` seconds per unit."""
        if not 0 < scale_s < math.inf:
            raise ConfigurationError(f"scale_s must be > 0 and finite, got {scale_s}")
        values = read_csv_column(path, column)
        try:
            return cls(tuple(v * scale_s for v in values))
        except ConfigurationError as exc:
            raise ConfigurationError(f"{path}: column {column!r}: {exc}") from None


def read_csv_column(path: str | Path, column: str) -> list[float]:
    """The numbers of one column of a CSV file (UTF-8) with ``#`` comment lines."""
    path = Path(path)
    try:
        with path.open(newline="", encoding="utf-8") as fh:
            kept = [(n, ln) for n, ln in enumerate(fh, 1)
                    if ln.strip() and not ln.lstrip().startswith("#")]
    except UnicodeDecodeError as exc:
        raise ConfigurationError(f"{path}: not a UTF-8 text file (byte {exc.start})") from None
    numbers = [n for n, _ in kept]      # the file's line of each line read
    try:
        reader = csv.DictReader([ln for _, ln in kept])
        if reader.fieldnames is None or column not in reader.fieldnames:
            raise ConfigurationError(f"{path}: no column {column!r}; columns: "
                                     f"{reader.fieldnames}")
        if reader.fieldnames.count(column) > 1:     # DictReader keeps the last, silently
            raise ConfigurationError(f"{path}: column {column!r} is named "
                                     f"{reader.fieldnames.count(column)} times in the header")
        rows = list(reader)
    except csv.Error as exc:      # a NUL byte, an unterminated quote: not a CSV file
        raise ConfigurationError(f"{path}: not a CSV file: {exc}") from None
    values = []
    for k, row in enumerate(rows, start=1):
        try:
            value = float(row[column])
        except (TypeError, ValueError):
            value = math.nan
        if not math.isfinite(value):
            line = numbers[k] if k < len(numbers) else numbers[-1]
            raise ConfigurationError(f"{path}: line {line}: column {column!r} is "
                                     f"not a finite number: {row[column]!r}")
        values.append(value)
    return values
