"""``netsim example servo-can``: the servo over CAN of ``docs/api.md``
(:mod:`.servo_can`, kept as the docs show it) in the example registry."""
from __future__ import annotations

from .base import Example, example_registry
from .servo_can import ServoResult, run


@example_registry.register("servo-can")
class ServoCan(Example):
    """The servo over CAN; ``quiet`` leaves the hog and the interfering node out."""

    modes = ("interference", "quiet")
    duration_s = 2.0

    def run(self, mode: str, duration_s: float, seed: int = 0) -> ServoResult:
        return run(duration_s=duration_s, seed=seed, interference=mode == "interference")
