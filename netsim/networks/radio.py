"""The radio channel and PHY of wireless networks: node positions, path loss,
received power against the receiver threshold, interference, and TrueTime's
SNR-based error model (BPSK, a coding threshold on the share of bit errors).

Positions (:mod:`.positions`) are data, callables of time
(``lambda t_s: (x_m, y_m)``) or a plant's state read by name, so moving
robots change their links without this layer importing plants.
"""
from __future__ import annotations

import math
from abc import ABC, abstractmethod
from dataclasses import dataclass, fields
from typing import Any, Mapping

from ..core.registry import Registry
from ..errors import ConfigurationError
from .positions import Position, Positions, StatePosition

__all__ = ["FreeSpaceLoss", "LogDistanceLoss", "PathLoss", "Position", "Positions",
           "PowerLawLoss", "StatePosition", "as_path_loss", "bit_error_probability",
           "dbm_to_mw", "frame_success_probability", "path_loss_registry"]

path_loss_registry: Registry["PathLoss"] = Registry("path loss")

_C_MPS = 299_792_458.0


def dbm_to_mw(dbm: float) -> float:
    return 10.0 ** (dbm / 10.0)


class PathLoss(ABC):
    """Attenuation between two points.

    Contract:

    1. ``loss_db(distance_m)`` is the attenuation in dB at that distance, a
       non-decreasing function of it (so a range exists for any threshold);
    2. invalid parameters raise :class:`~netsim.errors.ConfigurationError` on
       construction; a model is registered in :data:`path_loss_registry`
       under the name files use (``path_loss: {model: <name>, ...}``).
    """

    #: Parameters that must be positive and finite (checked on construction);
    #: every other number given must be finite (a NaN loss is sensed nowhere
    #: yet passes the threshold test of a reception).
    positive: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        for f in fields(self):  # type: ignore[arg-type]
            value = getattr(self, f.name)
            if value is None and f.name not in self.positive:
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ConfigurationError(f"{f.name} must be a number, got {value!r}")
            low = 0.0 if f.name in self.positive else -math.inf
            if not low < value < math.inf:
                raise ConfigurationError(
                    f"{f.name} must be " + ("positive and " if low == 0 else "")
                    + f"finite, got {value}")

    @abstractmethod
    def loss_db(self, distance_m: float) -> float:
        """Attenuation at ``distance_m``."""

    def range_m(self, budget_db: float) -> float:
        """The largest distance with ``loss_db <= budget_db`` (bisection)."""
        lo, hi = 0.0, 1.0
        while self.loss_db(hi) <= budget_db:
            lo, hi = hi, hi * 2
            if hi > 1e12:
                return math.inf
        for _ in range(200):
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if self.loss_db(mid) <= budget_db else (lo, mid)
        return lo


@path_loss_registry.register("truetime")
@dataclass(frozen=True)
class PowerLawLoss(PathLoss):
    """TrueTime's default: received power ``P / d**exponent`` (d in metres)."""

    exponent: float = 3.5
    positive = ("exponent",)

    def loss_db(self, distance_m: float) -> float:
        return 10.0 * self.exponent * math.log10(max(distance_m, 1e-9))


@path_loss_registry.register("free_space")
@dataclass(frozen=True)
class FreeSpaceLoss(PathLoss):
    """Friis: ``20 log10(4 pi d f / c)`` dB at frequency ``frequency_hz``."""

    frequency_hz: float = 2.4e9
    positive = ("frequency_hz",)

    def loss_db(self, distance_m: float) -> float:
        return 20.0 * math.log10(4 * math.pi * max(distance_m, 1e-9) * self.frequency_hz / _C_MPS)


@path_loss_registry.register("log_distance")
@dataclass(frozen=True)
class LogDistanceLoss(PathLoss):
    """``L(d0) + 10 n log10(d / d0)``, ``L(d0)`` the free-space loss at
    ``reference_m`` unless ``reference_loss_db`` is given."""

    exponent: float = 3.0
    reference_m: float = 1.0
    reference_loss_db: float | None = None
    frequency_hz: float = 2.4e9
    positive = ("exponent", "reference_m", "frequency_hz")

    def loss_db(self, distance_m: float) -> float:
        ref = self.reference_loss_db
        if ref is None:
            ref = FreeSpaceLoss(self.frequency_hz).loss_db(self.reference_m)
        return ref + 10.0 * self.exponent * math.log10(max(distance_m, 1e-9) / self.reference_m)


def as_path_loss(value: "PathLoss | Mapping[str, Any] | None") -> PathLoss:
    """A path-loss model from an instance, ``{"model": name, ...}`` or None (TrueTime's)."""
    if value is None:
        return PowerLawLoss()
    if isinstance(value, PathLoss):
        return value
    params = dict(value)
    return path_loss_registry.create(params.pop("model", "truetime"), **params)


def bit_error_probability(snr: float) -> float:
    """BPSK in white Gaussian noise: ``Q(sqrt(2 snr))``."""
    if snr == math.inf:
        return 0.0
    return 0.5 * math.erfc(math.sqrt(max(snr, 0.0)))


def frame_success_probability(snr: float, bits: int, coding_threshold: float) -> float:
    """TrueTime's error model: the chance that at most ``coding_threshold * bits``
    of the frame's bits are wrong, bit errors independent with the BPSK
    probability at ``snr``, the binomial approximated by a normal law."""
    p = bit_error_probability(snr)
    if p == 0.0 or bits == 0:
        return 1.0
    n = bits
    sd = math.sqrt(n * p * (1 - p))
    return 0.5 * math.erfc(-(coding_threshold * n - n * p) / (sd * math.sqrt(2)))
