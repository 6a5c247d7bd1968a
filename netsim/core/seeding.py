"""Random streams: one root seed per run, one independent stream per component.

Each component asks for a stream by a stable string key (``"net/uwb/delay"``).
The key is hashed into a ``SeedSequence`` spawn key, so a component's draws
depend only on the root seed and its own key: adding or removing another
component never changes them.
"""
from __future__ import annotations

import hashlib

import numpy as np

from ..errors import ConfigurationError
from .draws import UniformIntegers


def spawn_key(key: str) -> tuple[int, ...]:
    """The ``SeedSequence`` spawn key of a component key (4 words of SHA-256)."""
    digest = hashlib.sha256(key.encode("utf-8")).digest()
    return tuple(int.from_bytes(digest[i:i + 4], "little") for i in range(0, 16, 4))


class SeedBank:
    """Hands out one ``numpy.random.Generator`` per key, derived from a root seed.

    Parameters
    ----------
    root_seed : int
        The run's seed; recorded in its log.
    """

    def __init__(self, root_seed: int) -> None:
        if root_seed < 0:
            raise ConfigurationError(f"seed must be a non-negative integer, got {root_seed}")
        self.root_seed = int(root_seed)
        self._streams: dict[str, np.random.Generator] = {}
        # keys whose stream a UniformIntegers draws from: handed out once, never again
        self._owned: set[str] = set()

    def stream(self, key: str) -> np.random.Generator:
        """The generator for ``key`` (the same object on repeated calls)."""
        if key in self._owned:
            raise ConfigurationError(
                f"random stream {key!r} is drawn by a UniformIntegers, which runs ahead of "
                "its draws: nothing else may draw from it (use a key of your own)")
        gen = self._streams.get(key)
        if gen is None:
            seq = np.random.SeedSequence(entropy=self.root_seed, spawn_key=spawn_key(key))
            gen = np.random.Generator(np.random.PCG64(seq))
            self._streams[key] = gen
        return gen

    def uniform_integers(self, key: str) -> UniformIntegers:
        """The stream of ``key`` as :class:`~netsim.core.draws.UniformIntegers`
        (the draws of ``Generator.integers(0, n)``), for one owner: a key asked
        for before, here or by :meth:`stream`, is refused, and so is any later
        ask, since the owner's draws run ahead of the generator's state."""
        if key in self._owned or key in self._streams:
            raise ConfigurationError(f"random stream {key!r} is handed out already; a "
                                     "UniformIntegers needs a stream of its own")
        draws = UniformIntegers(self.stream(key))
        self._owned.add(key)
        return draws

    @property
    def keys(self) -> list[str]:
        """Keys of the streams handed out so far (for the run's log)."""
        return sorted(self._streams)
