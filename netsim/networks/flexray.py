"""FlexRay, as TrueTime models it: a cycle of a static TDMA segment, a dynamic
segment of minislots, and an idle segment (symbol window and network idle
time), all sized in bits at the data rate."""
from __future__ import annotations

import heapq
import math
from typing import Any, Mapping, Sequence

from ..core.kernel import Phase, Simulation
from ..core.messages import Packet
from ..errors import ConfigurationError
from .base import NodeDelays, network_registry
from .loss import LossModel
from .shared import SharedMedium
from .tdma import first_fit, send_in_slots

#: Round-off allowed when a frame is compared with the time left in a slot.
_EPS = 1e-12


@network_registry.register("flexray")
class FlexRayBus(SharedMedium):
    """FlexRay: every cycle is ``len(schedule)`` static slots of ``slot_bits``,
    then ``len(dynamic_schedule)`` minislots of ``minislot_bits``, then
    ``idle_bits`` of idle time (each divided by ``rate_bps``); the first
    cycle starts at 0.

    - **Static segment**: like TDMA, a node's static frames leave, first in
      first out, only inside the slots it owns (``schedule``) and only if they
      end within the slot.
    - **Dynamic segment**: minislot ``k`` belongs to ``dynamic_schedule[k]``
      (FlexRay's frame ID ``len(schedule) + k + 1``), so frames leave in
      frame-ID order. At the start of its minislot the owner sends its most
      urgent dynamic frame (the smallest ``priority``, then the first sent)
      if the frame ends before the segment does; the frame occupies
      ``ceil(bits / minislot_bits)`` minislots (at least one) and the next
      minislot starts after them. A minislot whose owner has nothing that
      fits passes idle.

    Which segment a frame uses: the dynamic one if its port is one of
    ``dynamic_ports`` or its sender owns no static slot, else the static one
    (TrueTime's per-message choice, made per port here).

    Parameters
    ----------
    rate_bps : float
    slot_bits : int
        Static slot size (TrueTime's ``Slotsize``).
    schedule : sequence of str
        The owner of each static slot.
    dynamic_schedule : sequence of str
        The owner of each minislot of the dynamic segment.
    minislot_bits : int
        Minislot size (TrueTime's ``Mini slot size``).
    idle_bits : int
        The idle segment (TrueTime's ``Network idle time``).
    dynamic_ports : sequence of str
        Mailbox ports whose frames use the dynamic segment.
    """

    def __init__(self, sim: Simulation, name: str, rate_bps: float, slot_bits: int,
                 schedule: Sequence[str], dynamic_schedule: Sequence[str] = (),
                 minislot_bits: int = 1, idle_bits: int = 0,
                 dynamic_ports: Sequence[str] = (), min_frame_bits: int = 0,
                 loss: LossModel | Mapping[str, Any] | None = None,
                 pre_delay_s: NodeDelays = 0.0, post_delay_s: NodeDelays = 0.0) -> None:
        if not schedule:
            raise ConfigurationError(f"network {name!r}: empty static schedule")
        for field, value, least in (("slot_bits", slot_bits, 1),
                                    ("minislot_bits", minislot_bits, 1),
                                    ("idle_bits", idle_bits, 0)):
            if not least <= value < math.inf:
                raise ConfigurationError(f"network {name!r}: {field} must be >= {least}, "
                                         f"got {value}")
        super().__init__(sim, name, rate_bps, 0, min_frame_bits, 0.0, loss,
                         pre_delay_s, post_delay_s)
        self.schedule = tuple(schedule)
        self.dynamic_schedule = tuple(dynamic_schedule)
        self.dynamic_ports = frozenset(dynamic_ports)
        self.slot_s = slot_bits / self.rate_bps
        self.minislot_bits = int(minislot_bits)
        self.minislot_s = minislot_bits / self.rate_bps
        self.static_s = len(self.schedule) * self.slot_s
        self.dynamic_s = len(self.dynamic_schedule) * self.minislot_s
        self.cycle_s = self.static_s + self.dynamic_s + idle_bits / self.rate_bps
        self._static_free_s: dict[str, float] = {}
        self._dynamic: dict[str, list[tuple[int, int, Packet]]] = {
            n: [] for n in set(self.dynamic_schedule)}
        self._dynamic_free_s = 0.0     # the end of the minislots of the last dynamic frame
        self._token = 0
        self._order = 0

    def node_names(self) -> dict[str, Sequence[str]]:
        return {"schedule": self.schedule, "dynamic_schedule": self.dynamic_schedule}

    # -- the static segment -----------------------------------------------------------------
    def static_start(self, node: str, earliest_s: float, duration_s: float) -> float:
        """Earliest time >= ``earliest_s`` at which a static frame of
        ``duration_s`` from ``node`` fits entirely inside one of its slots."""
        if duration_s > self.slot_s * (1 + _EPS):
            raise ConfigurationError(f"network {self.name!r}: a {duration_s * 1e6:.3f} us "
                                     f"frame does not fit a {self.slot_s * 1e6:.3f} us "
                                     "static slot")
        slots = [i for i, owner in enumerate(self.schedule) if owner == node]
        return first_fit(slots, self.slot_s, self.cycle_s, earliest_s, duration_s)

    # -- the dynamic segment ----------------------------------------------------------------
    def minislots_of(self, packet: Packet) -> int:
        """Minislots a dynamic frame occupies: ``ceil(bits / minislot_bits)``, at least 1."""
        return max(1, -(-self.phy.frame_bits(packet) // self.minislot_bits))

    def _send_dynamic(self, packet: Packet) -> None:
        if packet.src not in self._dynamic:
            raise ConfigurationError(f"network {self.name!r}: node {packet.src!r} owns no "
                                     f"minislot of the dynamic segment")
        if self.minislots_of(packet) > len(self.dynamic_schedule):
            raise ConfigurationError(f"network {self.name!r}: a {packet.size_bits}-bit frame "
                                     "never fits the dynamic segment")
        self._order += 1
        # a heap, smallest (priority, order) at [0]: a saturated sender costs log time
        heapq.heappush(self._dynamic[packet.src], (packet.priority, self._order, packet))
        self._plan()

    def _plan(self) -> None:
        """Find the next minislot whose owner has a frame that fits, from now
        (or the end of the dynamic frame on the medium), and schedule it."""
        self._token += 1
        if not any(self._dynamic.values()):
            return
        earliest = max(self.sim.now, self._dynamic_free_s)
        n = len(self.dynamic_schedule)
        cycle = math.floor(earliest / self.cycle_s)
        while True:
            seg = cycle * self.cycle_s + self.static_s
            k0 = 0 if earliest <= seg else math.ceil((earliest - seg) / self.minislot_s - 1e-9)
            for k in range(k0, n):
                queue = self._dynamic[self.dynamic_schedule[k]]
                if queue and self.minislots_of(queue[0][2]) <= n - k:
                    self.sim.call_at(seg + k * self.minislot_s, Phase.MEDIUM, self._minislot,
                                     self._token, k)
                    return
            cycle += 1

    def _minislot(self, token: int, k: int) -> None:
        if token != self._token:
            return
        _, _, packet = heapq.heappop(self._dynamic[self.dynamic_schedule[k]])
        self._dynamic_free_s = self.sim.now + self.minislots_of(packet) * self.minislot_s
        self.start_frame(packet, self.frame_time_s(packet))
        self._plan()

    # -- the MAC ------------------------------------------------------------------------------
    def is_dynamic(self, packet: Packet) -> bool:
        """Whether ``packet`` goes in the dynamic segment."""
        return packet.port in self.dynamic_ports or packet.src not in self.schedule

    def transmit(self, packet: Packet) -> None:
        if self.is_dynamic(packet):
            self._send_dynamic(packet)
        else:
            send_in_slots(self, self._static_free_s, packet, self.static_start)
