"""CSMA/CD (Ethernet on a shared cable), as TrueTime models it."""
from __future__ import annotations

import math
from collections import deque
from typing import Any, Mapping

from ..core.kernel import Phase, Simulation
from ..core.messages import Packet
from ..core.trace import on_ns_grid
from ..errors import ConfigurationError
from .base import NodeDelays, network_registry
from .loss import LossModel
from .phy import check_backoff_exponent, check_nonnegative
from .shared import SharedMedium

# a module constant: Phase.X goes through EnumType's attribute hook at every use
_MEDIUM = Phase.MEDIUM
#: The backoff end of a node that has never backed off.
_NEVER = -math.inf


@network_registry.register("csma_cd")
class CSMACDBus(SharedMedium):
    """CSMA/CD: 1-persistent carrier sense, collision detection, truncated
    binary exponential backoff.

    A node with a frame waits while the medium is busy and sends as soon as
    it is idle. Frames that start within ``collision_window_s`` of each
    other (TrueTime: 1 us, a 200 m cable) collide: the frame on the medium
    is aborted, the medium carries a jam of ``jam_bits`` (TrueTime: none),
    and every sender involved backs off ``R * min_frame_bits / rate_bps``
    (at least twice the window) after the jam, ``R`` drawn uniformly from
    ``0 .. 2**K - 1`` with ``K`` its collisions in a row, at most
    ``max_backoff_exponent``. A sender drops a frame that has collided
    ``retry_limit + 1`` times (TrueTime: no limit, ``None``).

    Frames take ``max(min_frame_bits, size + overhead_bits) / rate_bps``;
    ``min_frame_bits`` must be positive (it is the backoff's unit).
    """

    def __init__(self, sim: Simulation, name: str, rate_bps: float,
                 min_frame_bits: int, overhead_bits: int = 0,
                 collision_window_s: float = 1e-6, jam_bits: int = 0,
                 max_backoff_exponent: int = 10, retry_limit: int | None = None,
                 loss: LossModel | Mapping[str, Any] | None = None,
                 pre_delay_s: NodeDelays = 0.0, post_delay_s: NodeDelays = 0.0) -> None:
        if not min_frame_bits > 0:
            raise ConfigurationError(f"network {name!r}: min_frame_bits must be > 0 for "
                                     f"CSMA/CD (the backoff unit), got {min_frame_bits}")
        check_nonnegative(name, "collision_window_s", collision_window_s)
        check_nonnegative(name, "jam_bits", jam_bits)
        check_backoff_exponent(name, "max_backoff_exponent", max_backoff_exponent)
        if max_backoff_exponent < 0 or (retry_limit is not None and retry_limit < 0):
            raise ConfigurationError(f"network {name!r}: max_backoff_exponent and retry_limit "
                                     "must be >= 0")
        super().__init__(sim, name, rate_bps, overhead_bits, min_frame_bits, 0.0, loss,
                         pre_delay_s, post_delay_s)
        unit_s, floor_s = min_frame_bits / self.rate_bps, 2 * collision_window_s
        longest_s = max((2 ** max_backoff_exponent - 1) * unit_s, floor_s)
        if retry_limit is None and not (longest_s > floor_s
                                        and longest_s - floor_s >= collision_window_s):
            # colliders part only if two waits can differ by the window (frames that
            # start within it collide, and so do frames that start together): else
            # they collide for ever (with a zero wait, at one instant: a hang)
            raise ConfigurationError(
                f"network {name!r}: with max_backoff_exponent {max_backoff_exponent} and "
                f"min_frame_bits / rate_bps = {unit_s:g} s, the backoffs (max(R * "
                f"{unit_s:g} s, twice collision_window_s) for R < 2**{max_backoff_exponent}) "
                f"lie in [{floor_s:g}, {longest_s:g}] s, which holds no two waits more than "
                f"collision_window_s = {collision_window_s:g} s apart; so senders that "
                "collide would collide again forever. Raise max_backoff_exponent or "
                "min_frame_bits, lower collision_window_s, or set a retry_limit")
        self.collision_window_s = collision_window_s
        self.jam_s = jam_bits / self.rate_bps
        self.max_backoff_exponent = max_backoff_exponent
        self.retry_limit = retry_limit
        self.collisions = 0
        self._backoff_draws = sim.uniform_integers(f"net/{name}/backoff")
        self._queues: dict[str, deque[Packet]] = {}
        # the nodes whose queue is not empty (any order: only its size and, when it
        # is one, its node are read), so that one saturating sender is not a scan
        self._backlogged: dict[str, deque[Packet]] = {}
        self._collided: dict[str, int] = {}      # collisions in a row, per node
        self._backoff_until: dict[str, float] = {}
        self._jam_until = -math.inf
        self._contention_pending = False
        # the node whose frame is on the medium (at most one frame is: two that
        # start together collide and are aborted), for medium_free to take it off
        # its queue when it ends; None while the medium is idle or after an abort
        self._sending: str | None = None

    def transmit(self, packet: Packet) -> None:
        src = packet.src
        queue = self._queues.get(src)
        if queue is None:
            queue = self._queues[src] = deque()
        queue.append(packet)
        if len(queue) == 1:
            self._backlogged[src] = queue
        if not self._contention_pending:    # (_request_contention, inline: once a frame)
            self._contention_pending = True
            self.in_medium_phase(self._contend)

    def _request_contention(self) -> None:
        """Contend in this instant's ``MEDIUM`` phase (once, however many ask)."""
        if not self._contention_pending:
            self._contention_pending = True
            self.in_medium_phase(self._contend)

    def _contend(self) -> None:
        self._contention_pending = False
        now = self.sim.now
        if now < self._jam_until - 1e-12:
            return
        active, backlogged, late = self.active, self._backlogged, now + 1e-12
        if len(backlogged) == 1 and not active:
            # one node has frames and the medium is idle (one saturating sender):
            # the scan below, of its one queue
            [(node, queue)] = backlogged.items()
            if self._backoff_until.get(node, _NEVER) <= late:
                self._sending = node
                self.start_frame(queue[0])
            return
        # at most one frame is on the medium (two that start together collide and
        # are aborted): its sender is the one node that is sending
        sending = active[0].packet.src if active else None
        backoff = self._backoff_until
        ready = [n for n, q in self._queues.items() if q and n != sending
                 and backoff.get(n, _NEVER) <= late]     # carrier sense aside
        if not ready:
            return
        if active:
            tx = active[0]
            if now < tx.start_s + self.collision_window_s:
                self._collide(ready + [tx.packet.src])
            return       # 1-persistent: they try again when the medium is free
        if len(ready) > 1:
            self._collide(ready)
            return
        self._sending = node = ready[0]
        self.start_frame(self._queues[node][0])

    def _collide(self, nodes: list[str]) -> None:
        self.collisions += 1
        for tx in list(self.active):
            self.abort_frame(tx, "collision")
        self._sending = None
        now = self.sim.now
        self._jam_until = on_ns_grid(now + self.jam_s)      # (as the backoffs, below)
        if self._jam_until > now:     # frames queued during the jam go when it ends
            self.sim.call_at(self._jam_until, _MEDIUM, self._contend)
        unit_s = self.min_frame_bits / self.rate_bps
        for node in nodes:
            k = self._collided.get(node, 0) + 1
            packet = self._queues[node][0]
            if self.retry_limit is not None and k > self.retry_limit:
                queue = self._queues[node]
                queue.popleft()
                if not queue:
                    del self._backlogged[node]
                self._collided[node] = 0
                self.drop(packet, "collisions")
                wait_s = self.jam_s
            else:
                self._collided[node] = k
                r = self._backoff_draws.below(2 ** min(k, self.max_backoff_exponent))
                wait_s = self.jam_s + max(r * unit_s, 2 * self.collision_window_s)
                if self.sim.trace.enabled:
                    self.sim.record("backoff", self._source, src=node, seq=packet.seq,
                                    collisions=k, slots=r, wait_s=wait_s)
            # the end on the kernel's nanosecond grid, where its contention runs: an
            # end off the grid, later than that instant, would find the node not
            # ready there and strand its frame (3 Mbit/s and 512-bit units did)
            # (now is on the grid and wait_s >= 0: never before now)
            self._backoff_until[node] = until = on_ns_grid(now + wait_s)
            if until > now:
                self.sim.call_at(until, _MEDIUM, self._contend)
            else:
                self._request_contention()

    def medium_free(self) -> None:
        """A frame has ended (delivered or lost; not aborted): its sender is
        done with it, and the nodes contend again. (The channel's own frame
        end is the end event, not an override of it: two calls fewer a frame.)"""
        src = self._sending
        self._sending = None
        queue = self._queues[src]
        queue.popleft()
        if not queue:
            del self._backlogged[src]
        self._collided[src] = 0
        if self._contention_pending:
            return
        sim = self.sim
        now = sim.now
        if queue and self._ending and len(self._backlogged) == 1 and not self.active \
                and (not (heap := sim.heap) or heap[0][0] > now) \
                and self._backoff_until.get(src, _NEVER) <= now + 1e-12 \
                and now >= self._jam_until - 1e-12:
            # its sender has more and no one else has any (one saturating sender):
            # _contend's decision, taken now (decide_now, inline: nothing else
            # happens at this instant), without the two calls that would get there
            self._ending = False
            self._sending = src
            self.start_frame(queue[0])
            return
        self._contention_pending = True     # (_request_contention, inline)
        self.in_medium_phase(self._contend)
