"""Everything a sweep draws from its seed: the seed of each replicate, and
the joint design of the sampled parameters.

A run is (parameter point p, variant v, replicate r). Its seed is
``SeedSequence(sweep_seed, spawn_key=(r,)).generate_state(1)[0]``: a function
of the sweep seed and the replicate index only, never of the order of
execution or the number of workers. Variants and parameter points share the
seeds of a replicate (common random numbers), which is what makes the
comparisons paired. The samples come from another stream of the sweep seed,
reserved for sampling.
"""
from __future__ import annotations

from typing import Any

import numpy as np

from ..core.seeding import spawn_key
from .spec import SampleSpec

#: Names the sampling stream of the sweep seed: changing it changes every sample.
SAMPLING_KEY = "netsim.sweep/sampling"


def run_seed(sweep_seed: int, replicate: int) -> int:
    """The seed of every run of replicate ``replicate``."""
    return int(np.random.SeedSequence(sweep_seed, spawn_key=(replicate,)).generate_state(1)[0])


def sample(samples: dict[str, SampleSpec], seed: int, n: int, method: str
           ) -> dict[str, list[Any]]:
    """One joint design of ``n`` points over every sampled parameter, from a
    stream of the sweep seed reserved for sampling (not a replicate's)."""
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=spawn_key(SAMPLING_KEY)))
    d = len(samples)
    if method == "lhs":
        from scipy.stats import qmc
        try:
            u = qmc.LatinHypercube(d=d, rng=rng).random(n)
        except TypeError:      # scipy < 1.15
            u = qmc.LatinHypercube(d=d, seed=rng).random(n)
    else:
        u = rng.random((n, d))
    out = {}
    for j, (path, s) in enumerate(samples.items()):
        low, high = float(s.low), float(s.high)
        if s.integer:
            # each integer in [low, high] the centre of a cell of width 1, all of them
            # inside: rounding the draws there gives every one the same chance and
            # none outside the range (rounding [low, high] gave half a chance to the
            # ends, and values outside when they were not integers)
            first, last = s.integers()
            low, high = first - 0.5, last + 0.5
            if s.scale == "log":
                low = max(low, first / 2)       # (> 0: first >= 1 for a log scale)
        if s.scale == "log":
            col = np.exp(np.log(low) + u[:, j] * (np.log(high) - np.log(low)))
        else:
            col = low + u[:, j] * (high - low)
        out[path] = [int(min(max(round(x), first), last)) for x in col] if s.integer \
            else [float(x) for x in col]
    return out
