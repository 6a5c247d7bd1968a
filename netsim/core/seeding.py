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

    def stream(self, key: str) -> np.random.Generator:
        """The generator for ``key`` (the same object on repeated calls)."""
        gen = self._streams.get(key)
        if gen is None:
            seq = np.random.SeedSequence(entropy=self.root_seed, spawn_key=spawn_key(key))
            gen = np.random.Generator(np.random.PCG64(seq))
            self._streams[key] = gen
        return gen

    @property
    def keys(self) -> list[str]:
        """Keys of the streams handed out so far (for the run's log)."""
        return sorted(self._streams)
