"""The sweep file model (pydantic): what a sweep file may say.

A sweep file names a base experiment, variants of it (other controllers, on
the same seeds: paired), parameters by dotted path (grid values, ranges,
random or Latin-hypercube samples) and a number of replicates. Checking the
values against the experiments is :mod:`netsim.sweeps.checks`; reading a
file is :func:`netsim.sweeps.loading.load_sweep`.
"""
from __future__ import annotations

import math

from typing import Any, Literal

import numpy as np
from pydantic import Field, model_validator

from ..experiments import Integer, Real, Strict

#: The most runs a sweep file may ask for: a bound that keeps a typo (an
#: exponent, a huge range) from hanging the expansion or filling the disk.
MAX_RUNS = 1_000_000


class RangeSpec(Strict):
    """``num`` evenly spaced values from ``start`` to ``stop`` (both included)."""

    start: Real
    stop: Real
    num: Integer = Field(ge=1, le=MAX_RUNS)
    scale: Literal["linear", "log"] = "linear"

    @model_validator(mode="after")
    def _log_positive(self) -> "RangeSpec":
        if self.scale == "log" and (self.start <= 0 or self.stop <= 0):
            raise ValueError("a log range needs start > 0 and stop > 0")
        return self

    def values(self) -> list[float]:
        """The values, rounded to 12 significant digits."""
        if self.scale == "log":
            v = np.geomspace(self.start, self.stop, self.num)
        else:
            v = np.linspace(self.start, self.stop, self.num)
        return [float(f"{x:.12g}") for x in v]     # 0.15, not 0.15000000000000002


class SampleSpec(Strict):
    """``n`` values drawn in [low, high]: independently (``uniform``) or as a
    Latin hypercube (``lhs``). All sampled parameters of a sweep are drawn
    jointly (one design over all of them), so they share ``n`` and ``method``."""

    low: Real
    high: Real
    n: Integer = Field(ge=1, le=MAX_RUNS)
    method: Literal["uniform", "lhs"] = "lhs"
    scale: Literal["linear", "log"] = "linear"
    integer: bool = False

    @model_validator(mode="after")
    def _bounds(self) -> "SampleSpec":
        if not self.high > self.low:
            raise ValueError("high must be greater than low")
        if self.scale == "log" and self.low <= 0:
            raise ValueError("a log-scale sample needs low > 0")
        if self.integer and math.ceil(self.low) > math.floor(self.high):
            # rounding drew 100 from [100.2, 100.4]: every value outside the range
            raise ValueError(f"integer: true, but [{self.low:g}, {self.high:g}] holds no "
                             "integer")
        return self

    def integers(self) -> tuple[int, int]:
        """The least and greatest integer in [low, high] (``integer: true``)."""
        return math.ceil(self.low), math.floor(self.high)


class ParameterSpec(Strict):
    """One varied field: exactly one of ``values``, ``range``, ``sample``.
    Grid parameters (values, range) form a Cartesian product, except those
    sharing a ``group``, which vary together (zipped: as many values each)."""

    values: list[Any] | None = Field(None, min_length=1)
    range: RangeSpec | None = None
    sample: SampleSpec | None = None
    group: str | None = Field(None, pattern=r"^\w+$")

    @model_validator(mode="after")
    def _one_kind(self) -> "ParameterSpec":
        given = [k for k in ("values", "range", "sample") if getattr(self, k) is not None]
        if len(given) != 1:
            raise ValueError("give exactly one of values, range, sample"
                             + (f" (got {', '.join(given)})" if given else ""))
        if self.sample is not None and self.group is not None:
            raise ValueError("sampled parameters are drawn jointly already; group is for "
                             "values and ranges")
        return self

    def grid(self) -> list[Any]:
        """The values of a grid parameter (``values`` or ``range``)."""
        return list(self.values) if self.values is not None else self.range.values()


class VariantSpec(Strict):
    """A variant: another experiment file instead of the base, and overrides
    by dotted path (``set: {setup.controller: robust_dpc}``)."""

    experiment: str | None = None
    set: dict[str, Any] = Field(default_factory=dict)


class SweepFile(Strict):
    """The top level of a sweep file."""

    name: str
    description: str | None = None
    base: str
    seed: Integer = Field(ge=0, lt=2**63)
    replicates: Integer = Field(ge=1, le=MAX_RUNS)
    retries: Integer = Field(1, ge=0, le=100)
    timeout_s: Real | None = Field(None, gt=0)
    imports: list[str] = Field(default_factory=list)
    set: dict[str, Any] = Field(default_factory=dict)
    variants: dict[str, VariantSpec | None] = Field(default_factory=dict)
    parameters: dict[str, ParameterSpec] = Field(default_factory=dict)
    metrics: list[str] = Field(default_factory=list)
    wall_clock_metrics: list[str] = Field(default_factory=list)

    @model_validator(mode="after")
    def _bounded(self) -> "SweepFile":
        """Refuse more than :data:`MAX_RUNS` runs before anything is expanded:
        grid parameters multiply (a group counts once), samples add one
        design of ``n`` points, variants and replicates multiply."""
        total = self.replicates * max(1, len(self.variants))
        groups: dict[str, int] = {}
        for spec in self.parameters.values():
            if spec.sample is not None:
                size = spec.sample.n
            elif spec.values is not None:
                size = len(spec.values)
            else:
                size = spec.range.num
            if spec.group is not None:
                groups[spec.group] = size
            elif spec.sample is None:
                total *= size
        total *= int(np.prod(list(groups.values()), dtype=object)) if groups else 1
        samples = [spec.sample.n for spec in self.parameters.values() if spec.sample is not None]
        total *= samples[0] if samples else 1
        if total > MAX_RUNS:
            raise ValueError(f"{total} runs: more than the {MAX_RUNS} a sweep file may ask for")
        return self
