"""TDMA: a cyclic schedule of slots, each owned by one node."""
from __future__ import annotations

import math
from typing import Any, Callable, Mapping, Sequence

from ..core.kernel import Phase, Simulation
from ..core.messages import Packet
from ..errors import ConfigurationError
from .base import NodeDelays, network_registry
from .loss import LossModel
from .shared import SharedMedium


def first_fit(slots: Sequence[int], slot_s: float, cycle_s: float, earliest_s: float,
              duration_s: float) -> float:
    """The earliest time >= ``earliest_s`` at which ``duration_s`` fits entirely
    inside one of the ``slots`` (indices of ``slot_s`` slots from the start of
    each ``cycle_s`` cycle, the first at 0)."""
    cycle = math.floor(earliest_s / cycle_s)
    while True:
        for i in slots:
            start = cycle * cycle_s + i * slot_s
            t = max(start, earliest_s)
            if t + duration_s <= start + slot_s + 1e-12:
                return t
        cycle += 1


def send_in_slots(bus: SharedMedium, free_at: dict[str, float], packet: Packet,
                  next_start: Callable[[str, float, float], float]) -> None:
    """Start ``packet`` at ``next_start(src, earliest, duration)``, behind its
    sender's earlier frames (``free_at``: when each sender's last frame ends)."""
    duration = bus.frame_time_s(packet)
    earliest = max(bus.sim.now, free_at.get(packet.src, 0.0))
    start = next_start(packet.src, earliest, duration)
    free_at[packet.src] = start + duration
    bus.sim.call_at(start, Phase.MEDIUM, bus.start_frame, packet, duration)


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
        self._slots: dict[str, list[int]] = {}     # slots_of, per node: the schedule is fixed

    def node_names(self) -> dict[str, Sequence[str]]:
        return {"schedule": self.schedule}

    def slots_of(self, node: str) -> list[int]:
        """Indices of the slots ``node`` owns."""
        return [i for i, owner in enumerate(self.schedule) if owner == node]

    def next_start(self, node: str, earliest_s: float, duration_s: float) -> float:
        """Earliest time >= ``earliest_s`` at which a frame of ``duration_s``
        from ``node`` fits entirely inside one of its slots."""
        slots = self._slots.get(node)
        if slots is None:
            slots = self._slots[node] = self.slots_of(node)
        if not slots:
            raise ConfigurationError(f"network {self.name!r}: node {node!r} owns no TDMA slot "
                             f"(schedule {list(self.schedule)})")
        if duration_s > self.slot_s * (1 + 1e-12):
            raise ConfigurationError(f"network {self.name!r}: a {duration_s * 1e3:.3f} ms frame "
                             f"does not fit a {self.slot_s * 1e3:.3f} ms slot")
        return first_fit(slots, self.slot_s, self.cycle_s, earliest_s, duration_s)

    def transmit(self, packet: Packet) -> None:
        send_in_slots(self, self._free_at, packet, self.next_start)
