"""Shared media: one frame at a time on one medium (the base of CAN and TDMA)."""
from __future__ import annotations

import math
from typing import Any, Mapping

from ..core.kernel import Phase, Simulation
from ..core.messages import Packet
from ..errors import ConfigurationError
from .base import Network
from .loss import LossModel


class SharedMedium(Network):
    """A medium that carries one frame at a time at ``rate_bps``.

    A frame of a packet of ``size_bits`` occupies the medium for
    ``max(min_frame_bits, size_bits + overhead_bits) / rate_bps`` seconds and
    is delivered ``propagation_s`` after its last bit. Lost frames still use
    the medium.
    """

    def __init__(self, sim: Simulation, name: str, rate_bps: float,
                 overhead_bits: int = 0, min_frame_bits: int = 0,
                 propagation_s: float = 0.0,
                 loss: LossModel | Mapping[str, Any] | None = None) -> None:
        if not 0 < rate_bps < math.inf:
            raise ConfigurationError(f"network {name!r}: rate must be positive and finite, "
                                     f"got {rate_bps}")
        if not 0 <= propagation_s < math.inf:
            raise ConfigurationError(f"network {name!r}: propagation_s must be >= 0 and "
                                     f"finite, got {propagation_s}")
        for field, bits in (("overhead_bits", overhead_bits), ("min_frame_bits", min_frame_bits)):
            if bits < 0:
                raise ConfigurationError(f"network {name!r}: {field} must be >= 0, got {bits}")
        super().__init__(sim, name, loss)
        self.rate_bps = float(rate_bps)
        self.overhead_bits = overhead_bits
        self.min_frame_bits = min_frame_bits
        self.propagation_s = propagation_s

    def frame_time_s(self, packet: Packet) -> float:
        """Time the packet's frame occupies the medium."""
        bits = max(self.min_frame_bits, packet.size_bits + self.overhead_bits)
        return bits / self.rate_bps

    def start_frame(self, packet: Packet, duration_s: float) -> None:
        self.sim.record("tx_start", self._source, seq=packet.seq, src=packet.src,
                        duration_s=duration_s)
        self.sim.call_in(duration_s, Phase.DELIVER, self.end_frame, packet)

    def end_frame(self, packet: Packet) -> None:
        self.sim.record("tx_end", self._source, seq=packet.seq, src=packet.src)
        if self.is_lost(packet):
            self.drop(packet, "loss")
        elif self.propagation_s > 0:
            self.sim.call_in(self.propagation_s, Phase.DELIVER, self.deliver, packet)
        else:
            self.deliver(packet)
        self.medium_free()

    def medium_free(self) -> None:
        """Hook: the medium has become free."""
