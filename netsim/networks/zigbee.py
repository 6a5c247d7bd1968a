"""IEEE 802.15.4 (ZigBee): unslotted CSMA/CA on the radio channel of
:mod:`netsim.networks.wireless` (TrueTime's ZigBee network)."""
from __future__ import annotations

from collections import deque
from dataclasses import replace
from typing import Any, Mapping

from ..core.kernel import Simulation
from ..core.messages import Packet
from ..errors import ConfigurationError, NetworkError
from .base import BROADCAST, NodeDelays, network_registry
from .loss import LossModel
from .phy import check_backoff_exponent, check_nonnegative
from .radio import PathLoss, Position
from .wireless import _DELIVER, _MEDIUM, RadioMedium, RadioTx


@network_registry.register("zigbee")
class ZigBee(RadioMedium):
    """802.15.4 unslotted CSMA/CA, as TrueTime's manual gives it: NB = 0,
    BE = ``min_be``; wait a random ``0 .. 2**BE - 1`` backoff periods of
    ``backoff_period_s``; assess the channel for ``cca_s``; if idle, send;
    else NB += 1, BE = min(BE + 1, ``max_be``), and drop the frame
    (``channel_access_failure``) once NB exceeds ``max_csma_backoffs``.
    Frames take ``(phy_header_bits + size) / rate_bps``. A unicast frame
    received is acknowledged ``turnaround_s`` after it ends, without CSMA,
    by an ``ack_bits`` frame; a sender without that ACK ``ack_timeout_s``
    after its frame ended starts CSMA/CA again (NB = 0, BE = ``min_be``),
    dropping the frame (``retry_limit``) after ``retry_limit`` retries
    (macMaxFrameRetries); ``ack=False`` sends every frame once. Defaults are
    the 2.4 GHz PHY's: 250 kbit/s, 320 us periods (20 symbols), 128 us CCA
    (8 symbols), 48 header bits (preamble, SFD, length), 192 us turnaround
    (aTurnaroundTime, 12 symbols), a 40-bit ACK (5 bytes of MAC), an ACK
    wait of 864 us (macAckWaitDuration, 54 symbols), 3 retries.
    """

    def __init__(self, sim: Simulation, name: str, positions: Mapping[str, Position],
                 rate_bps: float = 250e3, min_be: int = 3, max_be: int = 5,
                 max_csma_backoffs: int = 4, backoff_period_s: float = 320e-6,
                 cca_s: float = 128e-6, phy_header_bits: int = 48, ack: bool = True,
                 ack_bits: int = 40, turnaround_s: float = 192e-6,
                 ack_timeout_s: float = 864e-6, retry_limit: int = 3,
                 tx_power_dbm: float = 0.0, threshold_dbm: float = -85.0,
                 path_loss: PathLoss | Mapping[str, Any] | None = None,
                 noise_floor_dbm: float | None = None, coding_threshold: float = 0.03,
                 loss: LossModel | Mapping[str, Any] | None = None,
                 pre_delay_s: NodeDelays = 0.0, post_delay_s: NodeDelays = 0.0) -> None:
        if not 0 <= min_be <= max_be or max_csma_backoffs < 0 or retry_limit < 0:
            raise ConfigurationError(f"network {name!r}: need 0 <= min_be <= max_be, "
                                     "max_csma_backoffs >= 0 and retry_limit >= 0")
        check_backoff_exponent(name, "max_be", max_be)
        for field, value in (("backoff_period_s", backoff_period_s), ("cca_s", cca_s),
                             ("turnaround_s", turnaround_s),
                             ("ack_timeout_s", ack_timeout_s),
                             ("phy_header_bits", phy_header_bits), ("ack_bits", ack_bits)):
            check_nonnegative(name, field, value)
        super().__init__(sim, name, rate_bps, positions, tx_power_dbm, threshold_dbm,
                         path_loss, noise_floor_dbm, coding_threshold, 0,
                         phy_header_bits / rate_bps, loss, pre_delay_s, post_delay_s)
        self.min_be, self.max_be, self.max_csma_backoffs = min_be, max_be, max_csma_backoffs
        self.backoff_period_s, self.cca_s = backoff_period_s, cca_s
        self._queues: dict[str, deque[Packet]] = {s: deque() for s in self.stations}
        self._busy: set[str] = set()            # in CSMA/CA or sending
        self._backoff_draws = sim.uniform_integers(f"net/{name}/backoff")
        self.ack, self.ack_bits, self.turnaround_s = ack, ack_bits, turnaround_s
        self.ack_timeout_s, self.retry_limit = ack_timeout_s, retry_limit
        self._retries: dict[str, int] = {s: 0 for s in self.stations}
        self._attempt: dict[str, int] = {s: 0 for s in self.stations}
        # the ACK starts turnaround_s after its frame: its timeout can be held,
        # unless it comes first (RadioMedium, item 5)
        self._hold_timeouts = turnaround_s <= ack_timeout_s
        # events scheduled once a frame, bound once (not a bound method a frame)
        self._cca_event, self._send_ack_event = self._cca, self._send_ack
        self._timeout_event = self._timeout

    def node_names(self) -> dict[str, Any]:
        return {**super().node_names(), "positions": {s: s for s in self.stations}}

    def transmit(self, packet: Packet) -> None:
        src = packet.src
        queue = self._queues.get(src)
        if queue is None or (packet.dst not in self._queues and packet.dst != BROADCAST):
            # (a receiver without one would silently receive nothing)
            node = src if queue is None else packet.dst
            raise NetworkError(self.name, ("positions",), f"node {node!r} has no position")
        queue.append(packet)
        if src not in self._busy:       # (_access: the queue is not empty)
            self._busy.add(src)
            self._backoff(src, 0, self.min_be)

    def _access(self, node: str) -> None:
        if node not in self._busy and self._queues[node]:
            self._busy.add(node)
            self._backoff(node, 0, self.min_be)

    def _backoff(self, node: str, nb: int, be: int) -> None:
        slots = self._backoff_draws.below(2 ** be)
        if self.sim.trace.enabled:
            self.sim.record("backoff", self._source, src=node, nb=nb, be=be, slots=slots)
        self.sim.push_in(slots * self.backoff_period_s + self.cca_s, _MEDIUM,
                         self._cca_event, (node, nb, be))

    def _cca(self, node: str, nb: int, be: int) -> None:
        if self.stopped(node):
            self.silence(node, self._queues[node])
            self._busy.discard(node)
            return
        if not self._senses[node]:
            packet = self._queues[node][0]
            self.begin(node, packet, packet.size_bits)
            return
        nb, be = nb + 1, min(be + 1, self.max_be)
        if nb > self.max_csma_backoffs:
            self.give_up(self._queues[node].popleft(), "channel_access_failure")
            self._busy.discard(node)
            self._access(node)
        else:
            self._backoff(node, nb, be)

    def on_air_end(self, tx: RadioTx) -> None:
        packet = tx.packet
        if packet is None:          # an ACK: if decoded, its data frame's sender is done
            # (a late ACK, for an attempt its sender has timed out on, answers nothing)
            if tx.ack_for is not None and tx.ack_attempt == self._attempt[tx.ack_for] \
                    and self.ack_decoded(tx):
                self._done(tx.ack_for)
            return
        src = tx.src
        if packet.dst == BROADCAST:
            for r in self.broadcast_receivers(packet):
                if r in self._queues and self.received(tx, r) and not self.is_lost(packet):
                    self.deliver(replace(packet, dst=r))
            self._done(src)
            return
        got = packet.dst in self._queues and self.received(tx, packet.dst) \
            and not (self.loss is not None and self.is_lost(packet))
        if not self.ack:
            self.deliver(packet) if got else self.drop(packet, "not_received")
            self._done(src)
            return
        sim = self.sim
        self._attempt[src] = attempt = self._attempt[src] + 1
        if got:
            self.deliver_once(packet)       # (a retry after a lost ACK: not again)
            sim.push_in(self.turnaround_s, _DELIVER, self._send_ack_event,
                        (packet.dst, src, attempt))
            if self._hold_timeouts:         # scheduled only if the ACK is late or lost
                self.hold_timeout(src, self.ack_timeout_s, self._timeout_event, src, attempt)
                return
        sim.push_in(self.ack_timeout_s, _MEDIUM, self._timeout_event, (src, attempt))

    def _send_ack(self, receiver: str, sender: str, attempt: int) -> None:
        if self.stopped(receiver):
            self.release_timeout(sender)    # no ACK: the timeout will run
        else:
            self.begin_ack(receiver, self.ack_bits, sender, attempt)

    def _done(self, node: str) -> None:
        self._queues[node].popleft()
        self._retries[node] = 0
        self._attempt[node] += 1            # a pending timeout is stale
        self.stale_timeout(node)            # (if held: never scheduled)
        if self._queues[node]:              # (_access: no longer busy)
            self._backoff(node, 0, self.min_be)
        else:
            self._busy.discard(node)

    def _timeout(self, node: str, attempt: int) -> None:
        if attempt != self._attempt[node]:
            return                          # acknowledged meanwhile
        self._attempt[node] += 1            # an ACK still on the air is now late
        self._retries[node] += 1
        if self._retries[node] > self.retry_limit:
            self.give_up(self._queues[node][0], "retry_limit")
            self._done(node)
        else:
            self._backoff(node, 0, self.min_be)
