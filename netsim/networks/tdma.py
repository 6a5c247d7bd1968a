"""TDMA: a cyclic schedule of slots, each owned by one node."""
from __future__ import annotations

import math
from collections import deque
from typing import Any, Mapping, Sequence

from ..core.kernel import Phase, Simulation
from ..core.messages import Packet
from ..core.trace import HALF_NS_S, SAME_NS_S
from ..errors import ConfigurationError, NetworkError
from .base import NodeDelays, network_registry
from .loss import LossModel
from .shared import SharedMedium

# module constants: Phase.X goes through EnumType's attribute hook at every use
_MEDIUM = Phase.MEDIUM
_INF = math.inf


class StaticSlots:
    """Frames that leave, first in first out per sender, only inside the
    slots their sender owns, and only if they end within the slot: TDMA's
    schedule, and FlexRay's static segment.

    Slot ``i`` of cycle ``c`` starts at ``c * cycle_s + i * slot_s``. A
    frame's start is decided only when the medium may take it (when it is
    queued on an idle medium, and when a frame ends): the first slot, in time
    order from now, whose owner's oldest frame fits in what is left of it.
    That is the start a plan made at send time would give, because no other
    sender's frame can use a sender's slot; deciding late keeps one kernel
    event per frame under load (a frame that follows another in the same
    slot starts in the first one's end, :meth:`SharedMedium.in_medium_phase`)
    and no queue of planned starts.

    Parameters
    ----------
    medium : SharedMedium
    schedule : sequence of str
        The owner of each slot of the cycle.
    slot_s, cycle_s : float
        Slot and cycle lengths (the cycle may be longer than the slots).
    """

    def __init__(self, medium: SharedMedium, schedule: Sequence[str], slot_s: float,
                 cycle_s: float) -> None:
        self.medium = medium
        self.schedule = tuple(schedule)
        self.slot_s = slot_s
        self.cycle_s = cycle_s
        self._longest_s = slot_s * (1 + 1e-12)      # the longest frame that fits a slot
        self._queues: dict[str, deque[tuple[Packet, float]]] = {
            n: deque() for n in self.schedule}
        self._queued = 0
        self._token = 0           # the pending wake-up's; an older one is stale
        self._wake_s = math.inf   # when the pending wake-up is (inf: none)
        self._dirty = False       # a frame was queued since the last plan
        # (cycle, slot, its start and end) of the last answer of next_fit: a scan
        # from now may start there while now is in that slot
        self._cursor: tuple[int, int, float, float] = (0, 0, math.inf, -math.inf)
        # the exact end of the last frame started (on the slots' clock, not the grid)
        self._free_s = -math.inf

    def queue(self, packet: Packet, duration_s: float) -> None:
        """Queue ``packet``, a frame of ``duration_s``; it is checked to fit a slot."""
        medium = self.medium
        queue = self._queues.get(packet.src)
        if queue is None:
            raise NetworkError(medium.name, ("schedule",), f"node {packet.src!r} owns no "
                               f"slot (schedule {list(self.schedule)})")
        if duration_s > self._longest_s:
            raise NetworkError(medium.name, ("slot_s",), f"a {duration_s * 1e6:.3f} us "
                               f"frame does not fit a {self.slot_s * 1e6:.3f} us slot")
        queue.append((packet, duration_s))
        self._queued += 1
        self._dirty = True
        if not medium.active and self._wake_s > medium.sim.now:
            self.plan()         # else a frame's end or a wake-up due now plans

    def _from_s(self, now: float) -> float:
        """Where a scan from ``now`` starts on the slots' clock: the exact end
        of the last frame started if that is now on the grid or later, else
        now (a slot that starts within half a ns of it starts now); the rule
        of FlexRay's minislots and PROFINET's links too."""
        free_s = self._free_s
        return free_s if free_s > now - HALF_NS_S else now

    def next_fit(self, at: float | None = None
                 ) -> tuple[float, deque[tuple[Packet, float]]] | None:
        """The earliest start from ``at`` (by default from now, :meth:`_from_s`)
        of a queued frame, on the slots' clock (within :data:`HALF_NS_S` of
        now if it is now), and its sender's queue (None if nothing is queued)."""
        if not self._queued:
            return None
        now = self._from_s(self.medium.sim.now) if at is None else at
        cycle, i, start, end = self._cursor
        schedule, queues = self.schedule, self._queues
        in_cursor = start <= now < end
        if in_cursor:
            # in the slot of the last answer (a frame after another in one slot): the
            # first step of the scan below, whose answer leaves the cursor as it is
            q = queues[schedule[i]]
            if q and now + q[0][1] <= end + 1e-12:
                return now, q
        slot_s, cycle_s = self.slot_s, self.cycle_s
        n = len(schedule)
        if not in_cursor:               # not in the slot of the last answer: find now's
            cycle = math.floor(now / cycle_s)
            i = min(n, int((now - cycle * cycle_s) // slot_s))     # n: past the last slot
        while True:     # ends within a cycle: every queued frame fits a whole slot
            if i >= n:
                cycle, i = cycle + 1, 0
            q = queues[schedule[i]]
            if q:
                start = cycle * cycle_s + i * slot_s
                # (a slot that began within half a ns of now begins now: the grid)
                t = start if start > now - HALF_NS_S else now
                if t + q[0][1] <= start + slot_s + 1e-12:
                    self._cursor = (cycle, i, start, start + slot_s)
                    return t, q
            i += 1

    def plan(self) -> None:
        """Start the next frame in this instant's ``MEDIUM`` phase if it
        starts now, else wake up when it does (unless a wake-up at or before
        then is pending: it plans again)."""
        if self._wake_s < _INF and not self._dirty:
            return              # the pending wake-up is still the next start
        self._dirty = False
        medium = self.medium
        sim = medium.sim
        now = sim.now
        _, i, start, end = self._cursor
        free_s = self._free_s       # (_from_s, inline: once a frame)
        at = free_s if free_s > now - HALF_NS_S else now
        if start <= at < end and (q := self._queues[self.schedule[i]]) \
                and at + q[0][1] <= end + 1e-12:
            t = at      # (next_fit's first step, inline: a frame after another in its slot)
        else:
            fit = self.next_fit(at)
            if fit is None:
                return
            t, q = fit
        if t >= self._wake_s:
            return
        self._token += 1
        # (a frame after another is within SAME_NS_S of now: no call for it)
        if t <= now + SAME_NS_S or sim.is_now(t):
            if medium.decide_now():
                self._wake_s = _INF     # a pending one is stale now
                packet, duration_s = q.popleft()       # _start(q, t), a call fewer a frame
                self._queued -= 1
                self._free_s = t + duration_s
                medium.start_frame(packet, duration_s, t)
                return
            self._wake_s = sim.now
            sim.push(sim.now, _MEDIUM, self._wake, (self._token,))
        else:
            self._wake_s = t
            sim.call_at(t, _MEDIUM, self._wake, self._token)

    def _wake(self, token: int) -> None:
        if token != self._token:        # stale: planned again since
            return
        self._wake_s = _INF
        fit = self.next_fit()
        if fit is None:
            return
        t, q = fit
        if self.medium.active:          # another segment's frame: planned at its end
            return
        sim = self.medium.sim
        if t > sim.now + SAME_NS_S and not sim.is_now(t):
            self.plan()
            return
        self._start(q, t)

    def _start(self, q: deque[tuple[Packet, float]], t: float) -> None:
        packet, duration_s = q.popleft()
        self._queued -= 1
        self._free_s = t + duration_s
        self.medium.start_frame(packet, duration_s, t)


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
        self.slots = StaticSlots(self, self.schedule, self.slot_s, self.cycle_s)
        # a frame's end asks the slots for the next frame: their plan is the
        # hook itself (one call a frame fewer than a method that calls it),
        # unless a subclass has a hook of its own
        if type(self).medium_free is TDMABus.medium_free:
            self.medium_free = self.slots.plan       # type: ignore[method-assign]

    def node_names(self) -> dict[str, Sequence[str]]:
        return {**super().node_names(), "schedule": self.schedule}

    def transmit(self, packet: Packet) -> None:
        by_size = self._by_size     # (frame_time_s's lookup, inline: once a frame)
        self.slots.queue(packet, by_size[packet.size_bits][1] if by_size is not None
                         else self.frame_time_s(packet))

    def medium_free(self) -> None:
        """The slots' plan (bound as this hook on construction)."""
        self.slots.plan()
