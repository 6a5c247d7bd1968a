"""CAN: CSMA with arbitration on message priority (TrueTime's CSMA/AMP), and
its PHY: the frame format's overhead and bit stuffing."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable, Literal, Mapping

from ..core.kernel import Simulation
from ..core.messages import Packet
from ..errors import ConfigurationError, NetworkError
from .base import NodeDelays, network_registry
from .loss import LossModel
from .phy import FramePhy
from .queues import PriorityFifo
from .shared import SharedMedium

#: Bits of a data frame that bit stuffing applies to, without the data field:
#: SOF, identifier, RTR/SRR, IDE, reserved bits, DLC and CRC (ISO 11898-1).
STUFFED_HEADER_BITS = {False: 34, True: 54}
#: Bits after the CRC (delimiters, ACK, end of frame, intermission): never stuffed.
TRAILER_BITS = 13
_CRC15_POLY = 0x4599


def _worst_stuff_bits(phy: "CanPhy", packet: Packet) -> int:
    """Davis et al. (2007): one stuff bit per 4 bits after the first of the
    stuffed region, at worst."""
    return (STUFFED_HEADER_BITS[phy.extended_id] + packet.size_bits - 1) // 4


def _actual_stuff_bits(phy: "CanPhy", packet: Packet) -> int:
    """Stuff bits of the frame's real bit stream (identifier = priority, data =
    the payload's bytes)."""
    return count_stuff_bits(frame_bits_stream(packet, phy.extended_id))


#: How stuff bits are counted, by the name files use (``stuffing``).
STUFFING: dict[str, Callable[["CanPhy", Packet], int]] = {
    "none": lambda phy, packet: 0,
    "worst": _worst_stuff_bits,
    "actual": _actual_stuff_bits,
}


def crc15(bits: list[int]) -> int:
    """CAN's CRC-15 of a bit sequence (generator 0x4599, initial value 0)."""
    crc = 0
    for bit in bits:
        feedback = bit ^ ((crc >> 14) & 1)
        crc = (crc << 1) & 0x7FFF
        if feedback:
            crc ^= _CRC15_POLY
    return crc


def _bits(value: int, width: int) -> list[int]:
    return [(value >> i) & 1 for i in range(width - 1, -1, -1)]


def frame_bits_stream(packet: Packet, extended_id: bool) -> list[int]:
    """The stuffed region of a data frame, SOF to the end of the CRC."""
    data = packet.payload
    if not isinstance(data, (bytes, bytearray, memoryview)):
        raise NetworkError(packet.network, ("stuffing",), "actual bit stuffing needs a "
                           f"bytes payload, got {type(data).__name__}")
    data = bytes(data)
    if len(data) * 8 != packet.size_bits or len(data) > 8:
        raise NetworkError(packet.network, ("stuffing",), "a CAN payload is 0-8 bytes "
                           f"and size_bits is 8 per byte; got {len(data)} bytes and "
                           f"{packet.size_bits} bits")
    ident = packet.priority
    id_bits = 29 if extended_id else 11
    if not 0 <= ident < 2 ** id_bits:
        raise NetworkError(packet.network, ("extended_id",), f"identifier (priority) "
                           f"{ident} does not fit {id_bits} bits")
    if extended_id:    # base ID, SRR, IDE, extension, RTR, r1, r0
        head = [0] + _bits(ident >> 18, 11) + [1, 1] + _bits(ident & 0x3FFFF, 18) + [0, 0, 0]
    else:              # ID, RTR, IDE, r0
        head = [0] + _bits(ident, 11) + [0, 0, 0]
    body = head + _bits(len(data), 4) + [b for byte in data for b in _bits(byte, 8)]
    return body + _bits(crc15(body), 15)


def count_stuff_bits(bits: list[int]) -> int:
    """Stuff bits a sender inserts: one complement after every five equal bits
    (the stuff bit itself starts the next run)."""
    count, prev, run = 0, None, 0
    for bit in bits:
        run = run + 1 if bit == prev else 1
        prev = bit
        if run == 5:
            count += 1
            prev, run = 1 - bit, 1
    return count


@dataclass(frozen=True)
class CanPhy(FramePhy):
    """CAN frame timing: ``max(min_frame_bits, size + overhead + stuff bits)``
    over ``rate_bps``, stuff bits counted by ``stuffing`` (:data:`STUFFING`)."""

    stuffing: str = "none"
    extended_id: bool = False

    def __post_init__(self) -> None:
        super().__post_init__()
        if self.stuffing not in STUFFING:
            raise ConfigurationError(f"network {self.network!r}: stuffing must be one of "
                                     f"{', '.join(STUFFING)}, got {self.stuffing!r}")

    def frame_bits(self, packet: Packet) -> int:
        stuff = STUFFING[self.stuffing](self, packet)
        return max(self.min_frame_bits, packet.size_bits + self.overhead_bits + stuff)

    def size_only(self) -> bool:
        # the real bit stream's stuff bits depend on the identifier and the data
        return type(self).frame_bits is CanPhy.frame_bits and self.stuffing != "actual"


@network_registry.register("can")
class CANBus(SharedMedium):
    """CAN (CSMA/AMP): when the bus is free, the pending frame with the
    smallest priority number (its identifier) wins arbitration; transmission
    is not preempted.

    Arbitration runs in the ``MEDIUM`` phase, so all frames queued at one
    instant compete. The frame's overhead is the frame format's: 47 bits
    with standard (11-bit) identifiers, 67 with extended (29-bit) ones,
    which is also the default minimum frame.

    Parameters
    ----------
    overhead_bits, min_frame_bits : int, optional
        Default: the frame format's overhead (0 and 0 under ``truetime_timing``).
    stuffing : {"none", "worst", "actual"}
        Bit stuffing: none, the worst case of Davis et al. (2007), or the
        stuff bits of the real bit stream (identifier = the packet's
        priority, data = its ``bytes`` payload).
    extended_id : bool
        29-bit identifiers (CAN 2.0B).
    truetime_timing : bool
        Time frames as TrueTime does: ``max(size, min_frame_bits) / rate``,
        no overhead and no stuffing (the overhead belongs in the size).
    """

    def __init__(self, sim: Simulation, name: str, rate_bps: float = 1e6,
                 overhead_bits: int | None = None, min_frame_bits: int | None = None,
                 propagation_s: float = 0.0,
                 loss: LossModel | Mapping[str, Any] | None = None,
                 stuffing: Literal["none", "worst", "actual"] = "none",
                 extended_id: bool = False, truetime_timing: bool = False,
                 pre_delay_s: NodeDelays = 0.0, post_delay_s: NodeDelays = 0.0) -> None:
        if truetime_timing and (overhead_bits or stuffing != "none"):
            raise ConfigurationError(f"network {name!r}: truetime_timing adds no overhead "
                                     "and no stuffing; put the overhead in the message size")
        format_bits = 0 if truetime_timing else \
            STUFFED_HEADER_BITS[extended_id] + TRAILER_BITS
        phy = CanPhy(name, float(rate_bps),
                     format_bits if overhead_bits is None else overhead_bits,
                     format_bits if min_frame_bits is None else min_frame_bits,
                     propagation_s, stuffing, extended_id)
        super().__init__(sim, name, rate_bps, loss=loss, pre_delay_s=pre_delay_s,
                         post_delay_s=post_delay_s, phy=phy)
        self._queue = PriorityFifo()      # (priority, seq, packet)
        # the bus is claimed from an arbitration's request until the end of its
        # winner's frame (so one flag, not "pending" and "busy"): a frame queued
        # meanwhile waits for the arbitration the frame's end asks for
        self._claimed = False

    def transmit(self, packet: Packet) -> None:
        # arbitration takes the smallest (priority, seq)
        self._queue.push((packet.priority, packet.seq, packet))
        if not self._claimed:
            self._claimed = True
            self.in_medium_phase(self._arbitrate)

    def _arbitrate(self) -> None:
        # the queue is not empty: an arbitration is asked for only with a frame
        # queued, and only arbitrations take frames (one at a time: the claim)
        self.start_frame(self._queue.pop()[2])

    def medium_free(self) -> None:
        if self._queue.size:     # the next arbitration, the bus still claimed
            self.in_medium_phase(self._arbitrate)
        else:
            self._claimed = False
