"""Draws that random models share: the Gaussian truncated below (a network
delay, an execution time), by rejection; a MAC's uniform backoff integers,
as NumPy draws them but cheaper (:class:`UniformIntegers`).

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


_MASK32 = 0xFFFFFFFF
_MASK64 = 0xFFFFFFFFFFFFFFFF
#: Raw 64-bit outputs a :class:`UniformIntegers` takes from its bit generator at a time.
_BLOCK = 256


class UniformIntegers:
    """The draws ``int(generator.integers(0, n))`` of a PCG64 ``generator``,
    the same numbers in the same order, six to twelve times cheaper.

    ``int(Generator.integers(0, n))`` cost 1.8 to 3.6 us a scalar draw here
    (its argument checks and the NumPy scalar it returns), this class's
    :meth:`below` 0.29 us; a MAC draws a backoff a frame (802.11, 802.15.4),
    or one a collision (CSMA/CD). This class
    takes the bit generator's raw 64-bit outputs a block at a time and
    repeats NumPy's algorithm for a scalar ``integers(0, n)`` of the default
    ``int64`` dtype in Python (numpy/random/src/distributions/distributions.c,
    ``random_bounded_uint64``):

    1. ``n == 1``: 0, and nothing is drawn;
    2. ``n - 1 < 2**32 - 1``: Lemire's multiply-and-reject on 32-bit draws;
       ``n == 2**32``: one 32-bit draw as it is;
    3. larger ``n``: Lemire's method on 64-bit draws;
    4. a 32-bit draw is PCG64's ``next_uint32``: the low half of a 64-bit
       output first, its high half at the next 32-bit draw, which a 64-bit
       draw between the two does not consume.

    ``tests/test_draws.py`` checks the numbers against ``Generator.integers``
    on random sequences of bounds over every path, so a NumPy release that
    changes the algorithm fails there, not in a run.

    Contract: the class takes the generator over. Its bit generator runs up
    to a block ahead of the draws made, so nothing else may draw from it:
    ``Simulation.uniform_integers(key)`` hands a stream out this way once
    and refuses the key to ``rng`` ever after (a network's backoff stream,
    ``"net/<name>/backoff"``).
    """

    __slots__ = ("_bits", "_pending")

    def __init__(self, generator: np.random.Generator) -> None:
        bits = generator.bit_generator
        state = bits.state
        if state["bit_generator"] != "PCG64":
            raise ConfigurationError("UniformIntegers repeats PCG64's 32-bit draws; got a "
                                     f"{state['bit_generator']} generator")
        self._bits = bits
        # the 32-bit halves to come, the next one last (list.pop); a half that the
        # generator holds already (has_uint32) is the first
        self._pending: list[int] = []
        if state["has_uint32"]:
            self._pending.append(int(state["uinteger"]))
            bits.state = {**state, "has_uint32": 0, "uinteger": 0}

    def _refill(self) -> None:
        # little-endian halves of each output: low, high (next_uint32's order)
        halves = self._bits.random_raw(_BLOCK).astype("<u8").view("<u4")[::-1].tolist()
        self._pending[:0] = halves      # after any half still pending

    def _next32(self) -> int:
        pending = self._pending
        if not pending:
            self._refill()
        return pending.pop()

    def _next64(self) -> int:
        pending = self._pending
        # a lone high half waits for the next 32-bit draw; whole outputs come after it
        held = pending.pop() if len(pending) % 2 else None
        if not pending:
            self._refill()
        value = pending.pop() | pending.pop() << 32
        if held is not None:
            pending.append(held)
        return value

    def below(self, n: int) -> int:
        """A draw of ``0 .. n - 1`` (``1 <= n <= 2**63``): what
        ``int(generator.integers(0, n))`` would give."""
        if n <= _MASK32:                # (item 2; n == 1 is item 1)
            if n <= 1:
                if n == 1:
                    return 0
                raise ValueError(f"below: n must be within 1 .. 2**63, got {n}")
            pending = self._pending     # (_next32, inline: once a frame)
            if not pending:
                self._refill()
            m = pending.pop() * n
            if (m & _MASK32) < n:
                threshold = (_MASK32 - (n - 1)) % n
                while (m & _MASK32) < threshold:
                    m = self._next32() * n
            return m >> 32
        if n == _MASK32 + 1:
            return self._next32()
        if not 1 <= n <= 1 << 63:
            raise ValueError(f"below: n must be within 1 .. 2**63, got {n}")
        m = self._next64() * n          # (item 3)
        if (m & _MASK64) < n:
            threshold = (_MASK64 - (n - 1)) % n
            while (m & _MASK64) < threshold:
                m = self._next64() * n
        return m >> 64
