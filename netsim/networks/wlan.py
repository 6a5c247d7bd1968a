"""IEEE 802.11b/g (WLAN): the DCF's CSMA/CA on the radio channel of
:mod:`netsim.networks.wireless` (TrueTime's WLAN network)."""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field, replace
from typing import Any, Literal, Mapping

from ..core.kernel import Simulation
from ..core.messages import Packet
from ..core.trace import HALF_NS_S
from ..errors import ConfigurationError, NetworkError
from .base import BROADCAST, NodeDelays, network_registry
from .loss import LossModel
from .phy import MAX_BACKOFF_EXPONENT, check_nonnegative, check_positive
from .radio import PathLoss, Position
from .wireless import _DELIVER, _MEDIUM, RadioMedium, RadioTx


@dataclass(frozen=True)
class DcfTiming:
    """The DCF's constants of one PHY (IEEE 802.11-2016, DSSS and ERP-OFDM)."""

    rate_bps: float
    slot_s: float
    sifs_s: float
    difs_s: float
    cw_min: int
    cw_max: int
    phy_header_s: float
    mac_header_bits: int = 272       # 24-byte header, 4-byte FCS... and 6 of LLC/SNAP
    ack_bits: int = 112


#: The standards by the name files use (``standard``).
DCF_STANDARDS: dict[str, DcfTiming] = {
    # DSSS/HR-DSSS, long preamble: DIFS = SIFS + 2 slots = 50 us (TrueTime's 50 us)
    "802.11b": DcfTiming(11e6, 20e-6, 10e-6, 50e-6, 31, 1023, 192e-6),
    # ERP-OFDM with short slots
    "802.11g": DcfTiming(54e6, 9e-6, 10e-6, 28e-6, 15, 1023, 20e-6),
}


@dataclass(eq=False)
class _Station:
    cw: int
    queue: deque = field(default_factory=deque)
    retries: int = 0
    counter: int | None = None       # backoff slots left; None: no backoff drawn
    resume_s: float = -math.inf      # when the counter (re)starts counting down
    sending: bool = False            # a frame on the air or its ACK awaited
    attempt: int = 0


@network_registry.register("wlan")
class WLAN(RadioMedium):
    """802.11 DCF, basic access (no RTS/CTS).

    A station with a frame that finds the medium idle for DIFS sends at
    once; otherwise it draws a backoff of ``0 .. cw`` slots, counts it down
    while the medium is idle, after DIFS (EIFS = SIFS + ACK + DIFS after a
    frame it could not decode), and freezes it while the medium is busy. A
    unicast frame received is acknowledged after SIFS; without an ACK within
    ``ack_timeout_s`` the station doubles its window (``2 cw + 1``, at most
    ``cw_max``) and retries, dropping the frame after ``retry_limit``
    retries. A successful station draws a new backoff from ``cw_min``
    (post-backoff). Broadcasts are sent once, without ACK. A frame takes
    ``phy_header_s + (mac_header_bits + size) / rate_bps``.

    Parameters
    ----------
    standard : {"802.11b", "802.11g"}
        The constants (:data:`DCF_STANDARDS`); each can be overridden.
    positions : mapping of node name to (x_m, y_m) or a function of time
        The stations.
    tx_power_dbm, threshold_dbm, path_loss, noise_floor_dbm, coding_threshold :
        The radio channel (:class:`~netsim.networks.wireless.RadioMedium`).
    """

    def __init__(self, sim: Simulation, name: str, positions: Mapping[str, Position],
                 standard: Literal["802.11b", "802.11g"] = "802.11b",
                 rate_bps: float | None = None, slot_s: float | None = None,
                 sifs_s: float | None = None, difs_s: float | None = None,
                 cw_min: int | None = None, cw_max: int | None = None,
                 phy_header_s: float | None = None, mac_header_bits: int | None = None,
                 ack_bits: int | None = None, ack_timeout_s: float | None = None,
                 retry_limit: int = 7, tx_power_dbm: float = 20.0,
                 threshold_dbm: float = -90.0,
                 path_loss: PathLoss | Mapping[str, Any] | None = None,
                 noise_floor_dbm: float | None = None, coding_threshold: float = 0.03,
                 loss: LossModel | Mapping[str, Any] | None = None,
                 pre_delay_s: NodeDelays = 0.0, post_delay_s: NodeDelays = 0.0) -> None:
        if standard not in DCF_STANDARDS:
            raise ConfigurationError(f"network {name!r}: standard must be one of "
                                     f"{', '.join(DCF_STANDARDS)}, got {standard!r}")
        given = dict(rate_bps=rate_bps, slot_s=slot_s, sifs_s=sifs_s, difs_s=difs_s,
                     cw_min=cw_min, cw_max=cw_max, phy_header_s=phy_header_s,
                     mac_header_bits=mac_header_bits, ack_bits=ack_bits)
        self.timing = t = replace(DCF_STANDARDS[standard],
                                  **{k: v for k, v in given.items() if v is not None})
        if t.cw_max > 2 ** MAX_BACKOFF_EXPONENT - 1:
            raise ConfigurationError(f"network {name!r}: cw_max must be at most "
                                     f"2**{MAX_BACKOFF_EXPONENT} - 1 (backoffs are drawn from "
                                     f"0 .. cw as 64-bit integers), got {t.cw_max}")
        if not (0 <= t.cw_min <= t.cw_max and retry_limit >= 0):
            raise ConfigurationError(f"network {name!r}: need 0 <= cw_min <= cw_max and "
                                     "retry_limit >= 0")
        # backoffs count in slots (a zero slot would divide by zero); the other
        # times and sizes would be clamped to 0 where they are used: refused instead
        check_positive(name, "slot_s", t.slot_s)
        for field_, value in (("sifs_s", t.sifs_s), ("difs_s", t.difs_s),
                              ("phy_header_s", t.phy_header_s),
                              ("mac_header_bits", t.mac_header_bits),
                              ("ack_bits", t.ack_bits)):
            check_nonnegative(name, field_, value)
        super().__init__(sim, name, t.rate_bps, positions, tx_power_dbm, threshold_dbm,
                         path_loss, noise_floor_dbm, coding_threshold, 0, t.phy_header_s,
                         loss, pre_delay_s, post_delay_s)
        self.ack_s = self.airtime_s(t.ack_bits)
        self.eifs_s = t.sifs_s + self.ack_s + t.difs_s
        self.ack_timeout_s = t.sifs_s + self.ack_s if ack_timeout_s is None else ack_timeout_s
        check_nonnegative(name, "ack_timeout_s", self.ack_timeout_s)
        self.retry_limit = retry_limit
        # the ACK starts SIFS after its frame: its timeout can be held, unless
        # it comes first (RadioMedium, item 5)
        self._hold_timeouts = t.sifs_s <= self.ack_timeout_s
        self._st = {s: _Station(t.cw_min) for s in self.stations}
        # the stations with frames queued that are not sending: the only ones that can
        # be due (_track keeps it after every change of a queue or of sending)
        self._contending: dict[str, _Station] = {}
        self._order = {s: i for i, s in enumerate(self.stations)}
        self._backoff_draws = sim.uniform_integers(f"net/{name}/backoff")
        self._token = 0
        # the live _fire: (its time, when it was scheduled), or None
        self._pending: tuple[float, float] | None = None
        # events scheduled once a frame, bound once (not a bound method a frame)
        self._fire_event, self._begin_ack_event = self._fire, self.begin_ack
        self._timeout_event = self._timeout

    def node_names(self) -> dict[str, Any]:
        return {**super().node_names(), "positions": {s: s for s in self.stations}}

    def _station(self, node: str) -> _Station:
        try:
            return self._st[node]
        except KeyError:
            raise NetworkError(self.name, ("positions",), f"node {node!r} has no "
                               "position") from None

    def _track(self, node: str, st: _Station) -> None:
        if st.queue and not st.sending:
            self._contending[node] = st
        else:
            self._contending.pop(node, None)

    def _draw(self, st: _Station) -> None:
        st.counter = self._backoff_draws.below(st.cw + 1)

    # -- access -----------------------------------------------------------------------------
    def transmit(self, packet: Packet) -> None:
        src = packet.src
        st = self._st.get(src)
        if st is None:
            st = self._station(src)         # raises the clear error
        if packet.dst not in self._st and packet.dst != BROADCAST:
            self._station(packet.dst)       # a receiver without a position: the same
        st.queue.append(packet)
        if st.sending:
            return
        if len(st.queue) > 1:
            # contending already, with a backoff that a frame more does not change:
            # its due time, and so the schedule, are as they were
            return
        self._contending[src] = st
        now = self.sim.now
        busy = self._senses[src] > 0
        if st.counter is not None and len(st.queue) == 1:
            # a post-backoff counted down while the queue was empty: take off the idle
            # slots since the medium was last idle for DIFS (on_busy counts busy spells);
            # once it has run out, the frame starts a fresh access
            if not busy and now > st.resume_s:
                slots = min(st.counter,
                            math.floor((now - st.resume_s) / self.timing.slot_s + 1e-9))
                st.counter -= slots
                st.resume_s += slots * self.timing.slot_s
            if st.counter == 0:
                st.counter = None
        if st.counter is None:
            if not busy and now >= st.resume_s:
                st.counter, st.resume_s = 0, now    # idle for DIFS: at once
            else:
                self._draw(st)                      # busy: the backoff procedure
        self._schedule()

    def _due_s(self, node: str, st: _Station) -> float | None:
        if st.sending or st.counter is None or not st.queue or self._senses[node] \
                or st.resume_s == math.inf:         # idle, but on_idle has not run yet
            return None
        return st.resume_s + st.counter * self.timing.slot_s

    def _schedule(self) -> None:
        pending = self._pending
        if pending is None and not self._contending:
            return      # nothing can be due, and no _fire is live to be made stale
        at = None
        senses, slot_s = self._senses, self.timing.slot_s
        for s, st in self._contending.items():
            # (_due_s, inline: this loop runs for every frame)
            if st.sending or st.counter is None or not st.queue or senses[s] \
                    or st.resume_s == math.inf:
                continue
            t = st.resume_s + st.counter * slot_s
            if at is None or t < at:
                at = t
        now = self.sim.now
        if at is not None and at < now:
            at = now
        if pending is not None and at == pending[0] and now == pending[1] \
                and self.sim.queued() == 1:
            # the live _fire is the one this would schedule (same time, from the same
            # instant) and, the only event queued, nothing can come between them: keep it
            return
        # the token makes every _fire scheduled before this one a no-op
        self._token += 1
        self._pending = None if at is None else (at, now)
        if at is not None:                  # (at >= now, finite)
            self.sim.push_at(at, _MEDIUM, self._fire_event, (self._token,))

    def _fire(self, token: int) -> None:
        if token != self._token:
            return
        self._pending = None            # this is it, no longer pending
        # a due time that push_at's nanosecond grid put at now is due (it is within
        # half a nanosecond): a stricter test would find no starter, schedule the
        # same instant again and loop there (sub-nanosecond slots did)
        limit = self.sim.now + HALF_NS_S
        senses, slot_s = self._senses, self.timing.slot_s
        starters = []
        for s, st in self._contending.items():
            # (_due_s, inline: this loop runs for every frame)
            if st.sending or st.counter is None or not st.queue or senses[s] \
                    or st.resume_s == math.inf:
                continue
            if st.resume_s + st.counter * slot_s <= limit:
                starters.append(s)
        if len(starters) > 1:           # in the network's station order
            starters.sort(key=self._order.__getitem__)
        stations = self._st
        stopped = []
        for s in starters:
            if self.stopped(s):
                stopped.append(s)
        for s in stopped:
            starters.remove(s)
            self.silence(s, stations[s].queue)
            stations[s].counter = None
            self._track(s, stations[s])
        if not starters:                # rounding, or only stopped stations: look again
            self._schedule()
            return
        contending = self._contending
        for s in starters:
            st = stations[s]
            st.sending, st.counter = True, None
            st.attempt += 1
            del contending[s]           # (_track: sending)
        header_bits = self.timing.mac_header_bits
        for s in starters:
            packet = stations[s].queue[0]
            self.begin(s, packet, header_bits + packet.size_bits)

    def on_busy(self, stations: list[str]) -> None:
        now = self.sim.now
        slot_s = self.timing.slot_s
        for station in stations:
            st = self._st[station]
            if st.counter is not None and not st.sending and now > st.resume_s:
                slots = math.floor((now - st.resume_s) / slot_s + 1e-9)
                st.counter = max(0, st.counter - slots)
            st.resume_s = math.inf

    def on_idle(self, stations: list[str], last: RadioTx) -> None:
        now = self.sim.now
        src, deaf, interference = last.src, last.deaf, last.interference_mw
        eifs_s, difs_s = self.eifs_s, self.timing.difs_s
        if not deaf and not interference:   # a frame alone on the air: garbled nowhere
            resume_s = now + difs_s
            for station in stations:
                self._st[station].resume_s = resume_s
            return
        for station in stations:
            garbled = station != src and (station in deaf
                                          or interference.get(station, 0.0) > 0)
            self._st[station].resume_s = now + (eifs_s if garbled else difs_s)

    #: every change of the medium may change who is due (one call less per frame)
    medium_changed = _schedule

    # -- frames and ACKs ----------------------------------------------------------------------
    def on_air_end(self, tx: RadioTx) -> None:
        packet = tx.packet
        if packet is None:          # an ACK: if decoded, its data frame's sender is done
            # (a late ACK, for an attempt its sender has timed out on, answers nothing)
            if tx.ack_for is not None and tx.ack_attempt == self._st[tx.ack_for].attempt \
                    and self.ack_decoded(tx):
                self._done(tx.ack_for)
            return
        src = packet.src
        if packet.dst == BROADCAST:
            for r in self.broadcast_receivers(packet):
                if r in self._st and self.received(tx, r) and not self.is_lost(packet):
                    self.deliver(replace(packet, dst=r))
            self._done(src)
            return
        sim = self.sim
        st = self._st[src]
        if packet.dst in self._st and self.received(tx, packet.dst) \
                and not (self.loss is not None and self.is_lost(packet)):
            self.deliver_once(packet)       # (a retry after a lost ACK: not again)
            sim.push_in(self.timing.sifs_s, _DELIVER, self._begin_ack_event,
                        (packet.dst, self.timing.ack_bits, src, st.attempt))
            if self._hold_timeouts:     # scheduled only if the ACK is late or lost
                self.hold_timeout(src, self.ack_timeout_s, self._timeout_event, src,
                                  st.attempt)
                return
        sim.push_in(self.ack_timeout_s, _MEDIUM, self._timeout_event, (src, st.attempt))

    def _done(self, node: str) -> None:
        st = self._st[node]
        st.queue.popleft()
        st.sending, st.retries, st.cw = False, 0, self.timing.cw_min
        if st.queue:                    # (_track, inline: not sending)
            self._contending[node] = st
        else:
            self._contending.pop(node, None)
        st.attempt += 1                 # the pending timeout is stale
        self.stale_timeout(node)        # (if held: never scheduled)
        st.counter = self._backoff_draws.below(st.cw + 1)      # (_draw)
        # no _schedule: _done runs in on_air_end, and RadioMedium._end calls
        # medium_changed after it, in the same event

    def _timeout(self, node: str, attempt: int) -> None:
        st = self._st[node]
        if attempt != st.attempt:
            return                      # acknowledged meanwhile
        st.attempt += 1                 # an ACK still on the air is now late
        st.sending = False
        st.retries += 1
        if st.retries > self.retry_limit:
            self.give_up(st.queue.popleft(), "retry_limit")
            st.retries, st.cw = 0, self.timing.cw_min
        else:
            st.cw = min(2 * st.cw + 1, self.timing.cw_max)
        self._track(node, st)
        self._draw(st)
        if not self.senses_busy(node):
            st.resume_s = max(st.resume_s, self.sim.now + self.timing.difs_s)
        self._schedule()
