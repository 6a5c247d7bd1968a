"""CAN: CSMA with arbitration on message priority (TrueTime's CSMA/AMP)."""
from __future__ import annotations

from typing import Any, Mapping

from ..core.kernel import Phase, Simulation
from ..core.messages import Packet
from .base import network_registry
from .loss import LossModel
from .shared import SharedMedium


@network_registry.register("can")
class CANBus(SharedMedium):
    """CAN (CSMA/AMP): when the bus is free, the pending frame with the
    smallest priority number wins arbitration; transmission is not preempted.

    Arbitration runs in the ``MEDIUM`` phase, so all frames queued at one
    instant compete. ``overhead_bits`` defaults to 47 (a standard 11-bit-ID
    data frame without stuffing); ``min_frame_bits`` to 47.
    """

    def __init__(self, sim: Simulation, name: str, rate_bps: float = 1e6,
                 overhead_bits: int = 47, min_frame_bits: int = 47,
                 propagation_s: float = 0.0,
                 loss: LossModel | Mapping[str, Any] | None = None) -> None:
        super().__init__(sim, name, rate_bps, overhead_bits, min_frame_bits,
                         propagation_s, loss)
        self._queue: list[Packet] = []
        self._busy = False
        self._arbitration_pending = False

    def transmit(self, packet: Packet) -> None:
        self._queue.append(packet)
        self._request_arbitration()

    def _request_arbitration(self) -> None:
        if not self._busy and not self._arbitration_pending and self._queue:
            self._arbitration_pending = True
            self.sim.call_in(0.0, Phase.MEDIUM, self._arbitrate)

    def _arbitrate(self) -> None:
        self._arbitration_pending = False
        if self._busy or not self._queue:
            return
        winner = min(self._queue, key=lambda p: (p.priority, p.seq))
        self._queue.remove(winner)
        self._busy = True
        self.start_frame(winner, self.frame_time_s(winner))

    def medium_free(self) -> None:
        self._busy = False
        self._request_arbitration()
