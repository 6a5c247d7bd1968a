"""The physical layer of a wired medium: how many bits a frame has and how long
it occupies the medium (ns-3's PHY; the channel and the MAC are
:mod:`netsim.networks.shared` and each protocol's module).

TrueTime's convention is the default: a frame is ``max(size, minimum frame
size)`` bits and takes ``bits / rate`` seconds. A protocol that adds its own
overhead (CAN's 47 bits, bit stuffing) is another PHY, chosen as data.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

from ..core.messages import Packet
from ..core.kernel import LONGEST_RUN_S
from ..errors import ConfigurationError


def check_rate(network: str, rate_bps: float) -> None:
    """A data rate must be positive and finite (NaN refused)."""
    if not 0 < rate_bps < math.inf:
        raise ConfigurationError(f"network {network!r}: rate must be positive and finite, "
                                 f"got {rate_bps}")


def check_positive(network: str, field: str, value: float) -> None:
    """A duration that divides (a slot) must be > 0 and finite (NaN refused)."""
    if not 0 < value < math.inf:
        raise ConfigurationError(f"network {network!r}: {field} must be > 0 and finite, "
                                 f"got {value}")


def check_nonnegative(network: str, field: str, value: float) -> None:
    """A count of bits or a duration must be >= 0 and finite (NaN refused)."""
    if not 0 <= value < math.inf:
        raise ConfigurationError(f"network {network!r}: {field} must be >= 0 and finite, "
                                 f"got {value}")


def check_delay(network: str, field: str, value: float) -> None:
    """A delay must be >= 0 and at most the longest run (NaN refused): a
    longer one is past every run's end, and past 1e299 s no nanosecond of
    the kernel's grid is its time."""
    if not 0 <= value <= LONGEST_RUN_S:
        raise ConfigurationError(f"network {network!r}: {field} must be >= 0 and at most "
                                 f"{LONGEST_RUN_S:.0f} s (2**22 s, the longest run), got "
                                 f"{value}")


#: The largest backoff exponent k: a MAC draws its backoff from 0 .. 2**k - 1
#: as a 64-bit integer (802.15.4's macMaxBE is at most 8, Ethernet's 10).
MAX_BACKOFF_EXPONENT = 62


def check_backoff_exponent(network: str, field: str, value: int) -> None:
    """A backoff exponent (or a window of 2**k - 1 slots) within
    :data:`MAX_BACKOFF_EXPONENT`."""
    if value > MAX_BACKOFF_EXPONENT:
        raise ConfigurationError(f"network {network!r}: {field} must be at most "
                                 f"{MAX_BACKOFF_EXPONENT} (backoffs are drawn from 0 .. "
                                 f"2**{field} - 1 as 64-bit integers), got {value}")


@dataclass(frozen=True)
class FramePhy:
    """Frame timing on a wired medium.

    Contract:

    1. ``frame_bits(packet)`` is the number of bits the packet's frame puts on
       the medium, at least ``min_frame_bits``;
    2. ``airtime_s(packet)`` is ``frame_bits(packet) / rate_bps``;
    3. :meth:`timing` gives both, kept per ``size_bits`` when
       :meth:`size_only` (the one place a medium's per-frame timing is
       memoised: under saturation every frame would recompute the same);
    4. invalid parameters raise :class:`~netsim.errors.ConfigurationError` on
       construction, naming the network.

    Parameters
    ----------
    network : str
        The network's name (for messages).
    rate_bps : float
    overhead_bits : int
        Added to every packet's ``size_bits`` (0: TrueTime's convention, the
        overhead is part of the size or of the minimum frame).
    min_frame_bits : int
        Shorter frames are padded to this.
    propagation_s : float
        From a frame's last bit to its delivery.
    """

    network: str
    rate_bps: float
    overhead_bits: int = 0
    min_frame_bits: int = 0
    propagation_s: float = 0.0
    #: ``size_bits -> (frame bits, airtime)``, filled on first use, when
    #: :meth:`size_only` (else None): item 3's memo, which a medium may index
    #: itself (a dict lookup where :meth:`timing` is a Python call)
    by_size: "dict[int, tuple[int, float]] | None" = field(
        default=None, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        check_rate(self.network, self.rate_bps)
        check_delay(self.network, "propagation_s", self.propagation_s)
        for name in ("overhead_bits", "min_frame_bits"):
            check_nonnegative(self.network, name, getattr(self, name))
        # frozen: the memo is set once here (its contents change, not the field)
        object.__setattr__(self, "by_size", _SizeMemo(self) if self.size_only() else None)

    def timing(self, packet: Packet) -> tuple[int, float]:
        """``(frame_bits(packet), airtime_s(packet))``, kept per size when the
        frame's bits depend on its size alone (item 3)."""
        memo = self.by_size
        if memo is None:
            return self.frame_bits(packet), self.airtime_s(packet)
        return memo[packet.size_bits]

    def frame_bits(self, packet: Packet) -> int:
        """Bits of the packet's frame on the medium."""
        return max(self.min_frame_bits, packet.size_bits + self.overhead_bits)

    def airtime_s(self, packet: Packet) -> float:
        """Seconds the frame occupies the medium."""
        return self.frame_bits(packet) / self.rate_bps

    def size_only(self) -> bool:
        """Whether a frame's bits depend on its ``size_bits`` alone (so a
        medium may keep its airtime per size); a subclass that overrides
        :meth:`frame_bits` must say so itself."""
        return type(self).frame_bits is FramePhy.frame_bits


class _Sized:
    """A stand-in packet of ``size_bits`` alone: all that a size-only PHY's
    ``frame_bits`` reads (:meth:`FramePhy.size_only`)."""

    __slots__ = ("size_bits",)

    def __init__(self, size_bits: int) -> None:
        self.size_bits = size_bits


class _SizeMemo(dict):
    """:attr:`FramePhy.by_size`: a size's timing is computed by the PHY on
    its first lookup and kept (a hit is a C-level dict lookup)."""

    def __init__(self, phy: FramePhy) -> None:
        super().__init__()
        self._phy = phy

    def __missing__(self, size_bits: int) -> tuple[int, float]:
        sized = _Sized(size_bits)
        both = self[size_bits] = (self._phy.frame_bits(sized),    # type: ignore[arg-type]
                                  self._phy.airtime_s(sized))      # type: ignore[arg-type]
        return both
