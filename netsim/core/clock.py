"""Node clocks with offset and drift (TrueTime's per-kernel clock)."""
from __future__ import annotations

from dataclasses import dataclass

from ..errors import ConfigurationError


@dataclass(frozen=True)
class Clock:
    """A local clock: ``local = offset_s + (1 + drift) * t`` for simulated time t.

    Parameters
    ----------
    offset_s : float
        Local time at simulated time zero.
    drift : float
        Relative rate error (``1e-4`` = 100 ppm fast).
    """

    offset_s: float = 0.0
    drift: float = 0.0

    def __post_init__(self) -> None:
        if self.drift <= -1.0:
            raise ConfigurationError(f"clock drift must exceed -1, got {self.drift}")

    def local(self, time_s: float) -> float:
        """Local clock reading at simulated time ``time_s``."""
        return self.offset_s + (1.0 + self.drift) * time_s

    def simulated(self, local_s: float) -> float:
        """Simulated time at which the clock reads ``local_s``."""
        return (local_s - self.offset_s) / (1.0 + self.drift)
