"""TDMA: a cyclic schedule of slots, each owned by one node."""
from __future__ import annotations

import math
from typing import Any, Mapping, Sequence

from ..core.kernel import Phase, Simulation
from ..core.messages import Packet
from ..errors import ConfigurationError
from .base import NodeDelays, network_registry
from .loss import LossModel
from .shared import SharedMedium


@network_registry.register("tdma")
class TDMABus(SharedMedium):
    """TDMA: a cyclic schedule of slots of ``slot_s`` seconds, each owned by
    one node; a node's frames leave, first in first out, only inside its own
    slots, and only if they end within the slot.

    Parameters
    ----------
    schedule : sequence of str
        Node name owning each slot of the cycle (a node may own several).
    slot_s : float
        Slot length; the cycle is ``len(schedule) * slot_s``, starting at 0.
    """

    def __init__(self, sim: Simulation, name: str, rate_bps: float, slot_s: float,
                 schedule: Sequence[str], overhead_bits: int = 0,
                 min_frame_bits: int = 0, propagation_s: float = 0.0,
                 loss: LossModel | Mapping[str, Any] | None = None,
                 pre_delay_s: NodeDelays = 0.0, post_delay_s: NodeDelays = 0.0) -> None:
        if not 0 < slot_s < math.inf:
            raise ConfigurationError(f"network {name!r}: slot_s must be positive and finite, "
                                     f"got {slot_s}")
        if not schedule:
            raise ConfigurationError(f"network {name!r}: empty TDMA schedule")
        super().__init__(sim, name, rate_bps, overhead_bits, min_frame_bits,
                         propagation_s, loss, pre_delay_s, post_delay_s)
        self.slot_s = float(slot_s)
        self.schedule = tuple(schedule)
        self.cycle_s = len(self.schedule) * self.slot_s
        self._free_at: dict[str, float] = {}

    def node_names(self) -> dict[str, Sequence[str]]:
        return {"schedule": self.schedule}

    def slots_of(self, node: str) -> list[int]:
        """Indices of the slots ``node`` owns."""
        return [i for i, owner in enumerate(self.schedule) if owner == node]

    def next_start(self, node: str, earliest_s: float, duration_s: float) -> float:
        """Earliest time >= ``earliest_s`` at which a frame of ``duration_s``
        from ``node`` fits entirely inside one of its slots."""
        slots = self.slots_of(node)
        if not slots:
            raise ConfigurationError(f"network {self.name!r}: node {node!r} owns no TDMA slot "
                             f"(schedule {list(self.schedule)})")
        if duration_s > self.slot_s * (1 + 1e-12):
            raise ConfigurationError(f"network {self.name!r}: a {duration_s * 1e3:.3f} ms frame "
                             f"does not fit a {self.slot_s * 1e3:.3f} ms slot")
        cycle = math.floor(earliest_s / self.cycle_s)
        while True:
            for i in slots:
                start = cycle * self.cycle_s + i * self.slot_s
                end = start + self.slot_s
                t = max(start, earliest_s)
                if t + duration_s <= end + 1e-12:
                    return t
            cycle += 1

    def transmit(self, packet: Packet) -> None:
        duration = self.frame_time_s(packet)
        earliest = max(self.sim.now, self._free_at.get(packet.src, 0.0))
        start = self.next_start(packet.src, earliest, duration)
        self._free_at[packet.src] = start + duration
        self.sim.call_at(start, Phase.MEDIUM, self.start_frame, packet, duration)
