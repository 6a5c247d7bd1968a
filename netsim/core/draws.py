"""Draws that random models share: the Gaussian truncated below (a network
delay, an execution time), by rejection.

Rejection keeps the draws of existing seeds as they were. It must also end,
so the parameters follow one rule, checked when a model is built
(:func:`check_truncated_normal`): the mean, the standard deviation and the
bound are finite, the standard deviation and the bound are >= 0, and the mean
is not below the bound. Then at least half of the draws are kept (a draw takes
two tries on average) and :func:`truncated_normal`'s limit of
:data:`MAX_TRIES` tries, which stops a model built around the check, is never
reached in practice (the chance is below 2**-1000).
"""
from __future__ import annotations

import math

import numpy as np

from ..errors import ConfigurationError, SimulationError

#: Tries of one truncated draw before giving up.
MAX_TRIES = 1000


def check_truncated_normal(mean: float, std: float, low: float, what: str = "") -> None:
    """Raise :class:`~netsim.errors.ConfigurationError` unless ``N(mean, std)``
    truncated below at ``low`` satisfies the rule above."""
    prefix = f"{what}: " if what else ""
    named = {"mean_s": mean, "std_s": std, "min_s": low}
    bad = [k for k, v in named.items() if not math.isfinite(v)]
    if bad:
        raise ConfigurationError(prefix + " and ".join(bad) + " must be finite, got "
                                 + ", ".join(f"{k}={named[k]}" for k in bad))
    if std < 0 or low < 0:
        raise ConfigurationError(prefix + f"std_s and min_s must be >= 0, got std_s={std}, "
                                 f"min_s={low}")
    if mean < low:
        raise ConfigurationError(prefix + f"mean_s ({mean}) is below min_s ({low}): the "
                                 "truncation would discard most draws (the mean must be "
                                 ">= min_s)")


def truncated_normal(rng: np.random.Generator, mean: float, std: float, low: float) -> float:
    """One draw of ``N(mean, std)`` truncated below at ``low`` (redrawn until
    it is >= ``low`` and finite, at most :data:`MAX_TRIES` times)."""
    for _ in range(MAX_TRIES):
        value = mean + std * rng.standard_normal()
        if value >= low and math.isfinite(value):
            return value
    raise SimulationError(f"no draw of N({mean}, {std}) >= {low} in {MAX_TRIES} tries "
                          "(parameters outside netsim.core.draws's rule)")
