"""FlexRay, as TrueTime models it: a cycle of a static TDMA segment, a dynamic
segment of minislots, and an idle segment (symbol window and network idle
time), all sized in bits at the data rate."""
from __future__ import annotations

import math
from typing import Any, Mapping, Sequence

from ..core.kernel import Phase, Simulation
from ..core.messages import Packet
from ..core.node import Node
from ..core.trace import HALF_NS_S, SAME_NS_S
from ..errors import ConfigurationError, NetworkError
from .base import NodeDelays, network_registry
from .loss import LossModel
from .queues import PriorityFifo
from .shared import SharedMedium
from .tdma import StaticSlots

# a module constant: Phase.X goes through EnumType's attribute hook at every use
_MEDIUM = Phase.MEDIUM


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
        self._dynamic_port_list = list(dynamic_ports)     # (as written: built_problems)
        self._static_owners = frozenset(self.schedule)     # (a set: one test a frame)
        self.slot_s = slot_bits / self.rate_bps
        self.minislot_bits = int(minislot_bits)
        self.minislot_s = minislot_bits / self.rate_bps
        self.static_s = len(self.schedule) * self.slot_s
        self.dynamic_s = len(self.dynamic_schedule) * self.minislot_s
        self.cycle_s = self.static_s + self.dynamic_s + idle_bits / self.rate_bps
        self.static = StaticSlots(self, self.schedule, self.slot_s, self.cycle_s)
        # per owner, its queue of (priority, order, packet, its minislots)
        self._dynamic: dict[str, PriorityFifo] = {
            n: PriorityFifo() for n in set(self.dynamic_schedule)}
        self._dynamic_queued = 0       # frames in those queues
        self._dynamic_free_s = 0.0     # the end of the minislots of the last dynamic frame
        self._token = 0
        self._planned: tuple[float, int] | None = None    # the pending minislot's (time, k)
        self._order = 0
        self._minislot_event = self._minislot     # bound once: not a bound method a frame
        self._own_routing = type(self).is_dynamic is FlexRayBus.is_dynamic

    def node_names(self) -> dict[str, Sequence[str]]:
        return {**super().node_names(), "schedule": self.schedule,
                "dynamic_schedule": self.dynamic_schedule}

    def built_problems(self) -> list[tuple[tuple, str]]:
        """Ports of ``dynamic_ports`` that no node has a mailbox for once the
        setup is built: nothing would take the dynamic segment by them (a
        misspelt port)."""
        ports = {p for c in self.sim.components.values() if isinstance(c, Node)
                 for p in c.mailboxes}
        return [(("dynamic_ports", i), f"no node has a mailbox {port!r}, so no packet goes "
                 f"in the dynamic segment by it; mailboxes: {', '.join(sorted(ports)) or '(none)'}")
                for i, port in enumerate(self._dynamic_port_list) if port not in ports]

    # -- the dynamic segment ----------------------------------------------------------------
    def minislots_of(self, packet: Packet) -> int:
        """Minislots a dynamic frame occupies: ``ceil(bits / minislot_bits)``, at least 1."""
        by_size = self._by_size     # (the PHY's memo indexed: no call to timing)
        bits = (by_size[packet.size_bits] if by_size is not None
                else self.phy.timing(packet))[0]
        return max(1, -(-bits // self.minislot_bits))

    def _send_dynamic(self, packet: Packet) -> None:
        if packet.src not in self._dynamic:
            raise NetworkError(self.name, ("dynamic_schedule",), f"node {packet.src!r} owns "
                               "no minislot of the dynamic segment")
        minislots = self.minislots_of(packet)
        if minislots > len(self.dynamic_schedule):
            raise NetworkError(self.name, ("dynamic_schedule",), f"a {packet.size_bits}-bit "
                               "frame never fits the dynamic segment")
        self._order += 1
        self._dynamic_queued += 1
        # smallest (priority, order) first
        queue = self._dynamic[packet.src]
        entry = (packet.priority, self._order, packet, minislots)
        queue.push(entry)
        if queue.first is entry:      # a new head: the next minislot to use may move
            self._plan()

    def _plan(self) -> None:
        """Find the next minislot whose owner has a frame that fits, from now
        (or the end of the dynamic frame on the medium), and schedule it: in
        this instant's ``MEDIUM`` phase if it is now. A plan that is already
        pending stays."""
        sim = self.sim
        now = sim.now
        found = None
        if self._dynamic_queued:
            # the search (inline: once a dynamic frame): the first minislot, from the
            # earliest start, whose owner's most urgent frame ends within the segment
            dynamic, schedule = self._dynamic, self.dynamic_schedule
            free_s = self._dynamic_free_s
            # (the exact end of the last dynamic frame's minislots if that is now or
            # later: the minislots' clock, not the grid's)
            earliest = free_s if free_s > now - HALF_NS_S else now
            n = len(schedule)
            cycle_s, minislot_s = self.cycle_s, self.minislot_s
            cycle = math.floor(earliest / cycle_s)
            while found is None:
                seg = cycle * cycle_s + self.static_s
                # (a minislot that began within half a ns of earliest begins then: the grid)
                k0 = 0 if earliest <= seg else \
                    math.ceil((earliest - seg - HALF_NS_S) / minislot_s)
                for k in range(k0, n):
                    queue = dynamic[schedule[k]]
                    if queue.size and queue.first[3] <= n - k:   # type: ignore[index]
                        found = seg + k * minislot_s, k
                        break
                cycle += 1
        if found == self._planned:
            return
        self._token += 1
        self._planned = found
        if found is None:
            return
        t, k = found
        # (a minislot 2 ns or more ahead is not in now's nanosecond, whatever the
        # rounding, and one within SAME_NS_S is: is_now's two conversions only between)
        if t <= now + SAME_NS_S or (t - now < 2e-9 and sim.is_now(t)):
            self.in_medium_phase(self._minislot_event, self._token, k, t)
        else:       # (finite and not before now, by the search: call_at's checks hold)
            sim.push_at(t, _MEDIUM, self._minislot_event, (self._token, k, t))

    def _minislot(self, token: int, k: int, t: float) -> None:
        # (t: the minislot's start on the cycle's clock, within half a ns of now)
        if token != self._token:
            return
        self._planned = None
        _, _, packet, minislots = self._dynamic[self.dynamic_schedule[k]].pop()
        self._dynamic_queued -= 1
        self._dynamic_free_s = t + minislots * self.minislot_s
        self.start_frame(packet, None, t)

    # -- the MAC ------------------------------------------------------------------------------
    def is_dynamic(self, packet: Packet) -> bool:
        """Whether ``packet`` goes in the dynamic segment."""
        return packet.port in self.dynamic_ports or packet.src not in self._static_owners

    def transmit(self, packet: Packet) -> None:
        # is_dynamic is a hook (a subclass may route otherwise); this class's own,
        # inline: once a frame
        if (packet.port in self.dynamic_ports or packet.src not in self._static_owners) \
                if self._own_routing else self.is_dynamic(packet):
            self._send_dynamic(packet)
        else:
            by_size = self._by_size     # (frame_time_s's lookup, inline: once a frame)
            self.static.queue(packet, by_size[packet.size_bits][1] if by_size is not None
                              else self.frame_time_s(packet))

    def medium_free(self) -> None:
        # the next frame is planned when the medium frees: the one after it may
        # then start in this frame's end (one kernel event per frame under load)
        self.static.plan()
        if self._planned is None:   # else pending, and every new head re-planned it
            self._plan()
