"""The base of wireless networks (TrueTime's wireless block): transmissions on a
radio channel, carrier sense per station, receptions judged by power,
threshold, interference and the error model; the MACs are
:mod:`~netsim.networks.wlan` and :mod:`~netsim.networks.zigbee`."""
from __future__ import annotations

import math
from dataclasses import dataclass
from types import MappingProxyType
from typing import AbstractSet, Any, Callable, Mapping

from ..core.kernel import Phase, Simulation
from ..core.messages import Packet
from ..core.node import Node
from ..core.trace import to_ns
from ..errors import ConfigurationError
from .base import Network, NodeDelays
from .loss import LossModel
from .phy import check_nonnegative, check_rate
from .radio import PathLoss, Position, Positions, as_path_loss, dbm_to_mw, \
    frame_success_probability

# names: Phase.X is an enum lookup at every use
_DELIVER, _MEDIUM = Phase.DELIVER, Phase.MEDIUM
#: The largest power or threshold accepted, in dBm (either sign): 10**100 mW.
DBM_LIMIT = 1000.0


#: A frame's interference and deaf stations while no other frame overlapped it.
_NO_INTERFERENCE: Mapping[str, float] = MappingProxyType({})
_NO_ONE: AbstractSet[str] = frozenset()


@dataclass(eq=False, slots=True)
class RadioTx:
    """A frame on the air: who sends it, its bits, the power it reaches each
    other station with (mW), the stations that sense it (``sensed_by``: its
    sender and those it reaches at or above the threshold, in the network's
    station order) and, per station, the strongest interference seen while
    it lasted (mW) and whether that station was itself sending (deaf)."""

    src: str
    packet: Packet | None       # None: a MAC frame of its own (an ACK)
    bits: int
    start_s: float
    end_s: float
    power_mw: dict[str, float]
    sensed_by: list[str]
    # (shared empty ones until a second frame overlaps: most frames are alone
    # on the air, and two containers a frame cost more than the test)
    interference_mw: Mapping[str, float]
    deaf: AbstractSet[str]
    ack_for: str | None = None  # an ACK: the station it acknowledges
    ack_attempt: int = 0        # an ACK: the attempt of that station's it answers


class _Powered:
    """What :meth:`RadioMedium.stopped` sees where a station's name is not
    (yet) a node: a radio that is on."""

    alive = True


_ALWAYS_ON = _Powered()


class RadioMedium(Network):
    """A radio channel shared by the stations that have a position.

    Contract:

    1. :meth:`begin` puts a frame on the air for ``bits / rate_bps`` (plus
       ``phy_header_s``) and :meth:`on_air_end` is called at its end; the
       power at each station is the transmit power less the path loss at
       the positions of that instant;
    2. a station senses the medium busy (:meth:`senses_busy`) while a frame
       from another station reaches it at or above ``threshold_dbm``;
       :meth:`on_busy` is called with the stations that begin to, when a
       frame begins, and :meth:`on_idle` with those that stop, when one ends
       (one call per frame's edge, not per station);
    3. :meth:`received` judges a frame at a station once: below the
       threshold or while the station was sending it fails, else it passes
       with TrueTime's probability at the worst SNR during the frame (the
       noise is the noise floor plus every other frame on the air), one draw
       from the network's stream;
    4. a station whose node has stopped (:meth:`stopped`) decodes nothing;
       its MAC drops its frames (:meth:`silence`) instead of starting them;
    5. an ACK timeout that the ACK usually makes stale may be held
       (:meth:`hold_timeout`) instead of scheduled: it runs as if scheduled
       then, unless :meth:`stale_timeout` gives it up first. The MAC holds
       it only if the ACK's start (:meth:`begin_ack`) comes before it, and
       calls :meth:`release_timeout` when no ACK will end before it (the ACK
       is lost or not sent); :meth:`begin_ack` releases it itself if the
       ACK would end after it;
    6. the MAC is the subclass (``transmit``, ``on_air_end``, ``on_busy``,
       ``on_idle``, ``medium_changed``).
    """

    carries_to_self = False

    def __init__(self, sim: Simulation, name: str, rate_bps: float,
                 positions: Mapping[str, Position], tx_power_dbm: float = 20.0,
                 threshold_dbm: float = -90.0,
                 path_loss: PathLoss | Mapping[str, Any] | None = None,
                 noise_floor_dbm: float | None = None, coding_threshold: float = 0.03,
                 min_frame_bits: int = 0, phy_header_s: float = 0.0,
                 loss: LossModel | Mapping[str, Any] | None = None,
                 pre_delay_s: NodeDelays = 0.0, post_delay_s: NodeDelays = 0.0) -> None:
        check_rate(name, rate_bps)
        check_nonnegative(name, "min_frame_bits", min_frame_bits)
        check_nonnegative(name, "phy_header_s", phy_header_s)
        for field_, dbm in (("tx_power_dbm", tx_power_dbm), ("threshold_dbm", threshold_dbm),
                            ("noise_floor_dbm", noise_floor_dbm)):
            # (in mW, powers of 10**(dBm / 10): far past any radio, a float overflows)
            if dbm is not None and not -DBM_LIMIT <= dbm <= DBM_LIMIT:
                raise ConfigurationError(f"network {name!r}: {field_} must be within "
                                         f"+-{DBM_LIMIT:g} dBm, got {dbm}")
        super().__init__(sim, name, loss, pre_delay_s, post_delay_s)
        self.rate_bps = float(rate_bps)
        self.positions = Positions(name, positions, sim.components)
        self.stations = self.positions.nodes
        self.tx_power_dbm = tx_power_dbm
        self.threshold_mw = dbm_to_mw(threshold_dbm)
        self.path_loss = as_path_loss(path_loss)
        # the strongest a frame can arrive: at distance 0 (path loss is
        # non-decreasing in distance), where a power law's loss is negative
        peak_dbm = tx_power_dbm - self.path_loss.loss_db(0.0)
        if not peak_dbm <= DBM_LIMIT:
            raise ConfigurationError(
                f"network {name!r}: path_loss: a frame sent at {tx_power_dbm:g} dBm would "
                f"arrive at up to {peak_dbm:g} dBm (a path loss of "
                f"{tx_power_dbm - peak_dbm:g} dB at distance 0), past the {DBM_LIMIT:g} dBm "
                "a power may be: "
                "lower the exponent, or raise reference_loss_db")
        self.noise_mw = 0.0 if noise_floor_dbm is None else dbm_to_mw(noise_floor_dbm)
        self.coding_threshold = coding_threshold
        self.min_frame_bits = min_frame_bits
        self.phy_header_s = phy_header_s
        self.on_air: list[RadioTx] = []
        # how many frames on the air each station senses (its own included):
        # senses_busy without a pass over the frames
        self._senses = dict.fromkeys(self.stations, 0)
        # per sender, (power at each other station, the stations that sense it):
        # kept while positions are fixed, else computed at each frame's start
        self._links: dict[str, tuple[dict[str, float], list[str]]] | None = \
            {} if self.positions.fixed else None
        self._rx_rng = sim.rng(f"net/{name}/rx")
        self._airtimes: dict[int, float] = {}
        # the stations' nodes, once they exist (stopped and received, per frame)
        self._radios: dict[str, Node] = {}
        # per station awaiting an ACK, its held ACK timeout (item 5)
        self._held: dict[str, tuple] = {}
        # per sender, the number of its last unicast frame delivered (deliver_once,
        # give_up): the one frame a retry can repeat, so memory stays flat
        self._last_delivered: dict[str, int] = {}
        # the hooks a MAC leaves as they are are not called per frame
        mac = type(self)
        self._tells_busy = mac.on_busy is not RadioMedium.on_busy
        self._tells_idle = mac.on_idle is not RadioMedium.on_idle
        self._tells_change = mac.medium_changed is not RadioMedium.medium_changed
        # events scheduled once a frame, bound once (not a bound method a frame)
        self._end_event = self._end

    def built_problems(self) -> list[tuple[tuple, str]]:
        """Positions read from a plant's state that the built setup cannot give."""
        return [(("positions", node, "plant"), problem)
                for node, where in self.positions.state_positions().items()
                for problem in [where.problem(self.sim.components)] if problem]

    def range_m(self) -> float:
        """The distance at which the received power falls to the threshold."""
        budget = self.tx_power_dbm - 10 * math.log10(self.threshold_mw)
        return self.path_loss.range_m(budget)

    def airtime_s(self, bits: int) -> float:
        airtime = self._airtimes.get(bits)
        if airtime is None:             # a MAC sends few sizes: one division each
            airtime = self._airtimes[bits] = \
                self.phy_header_s + max(bits, self.min_frame_bits) / self.rate_bps
        return airtime

    def power_mw(self, src: str, dst: str) -> float:
        d = self.positions.distance_m(src, dst, self.sim.now)
        return dbm_to_mw(self.tx_power_dbm - self.path_loss.loss_db(d))

    def senses_busy(self, station: str) -> bool:
        return self._senses.get(station, 0) > 0

    def _link(self, src: str) -> tuple[dict[str, float], list[str]]:
        """The power of ``src``'s frame at every other station now, and the
        stations that sense it (``RadioTx.sensed_by``); kept in ``_links``
        while positions are fixed, where ``begin`` looks first."""
        links = self._links
        power = {s: self.power_mw(src, s) for s in self.stations if s != src}
        link = power, [s for s in self.stations if s == src or power[s] >= self.threshold_mw]
        if links is not None:
            links[src] = link
        return link

    def begin(self, src: str, packet: Packet | None, bits: int) -> RadioTx:
        sim = self.sim
        now = sim.now
        links = self._links
        link = links.get(src) if links is not None else None
        power, sensed_by = link if link is not None else self._link(src)
        airtime = self._airtimes.get(bits)
        if airtime is None:
            airtime = self.airtime_s(bits)
        tx = RadioTx(src, packet, bits, now, now + airtime, power, sensed_by, _NO_INTERFERENCE,
                     _NO_ONE)
        senses = self._senses
        was_idle = None
        if self._tells_busy:
            was_idle = []
            for s in sensed_by:
                if not senses[s] and s != src:
                    was_idle.append(s)
                senses[s] += 1
        else:
            for s in sensed_by:
                senses[s] += 1
        on_air = self.on_air
        if on_air:
            tx.deaf = {other.src for other in on_air}
            for other in on_air:
                if other.deaf is _NO_ONE:
                    other.deaf = set()
                other.deaf.add(src)  # type: ignore[attr-defined]
            on_air.append(tx)
            self._update_interference()
        else:                           # alone on the air: no interference anywhere
            on_air.append(tx)
        if packet is not None and sim.trace.enabled:
            sim.record("tx_start", self._source, seq=packet.seq, src=src,
                       duration_s=tx.end_s - now)
        # (now + airtime snapped, as call_at(tx.end_s) would; the time is valid)
        sim.push_in(airtime, _DELIVER, self._end_event, (tx,))
        if was_idle:
            self.on_busy(was_idle)
        if self._tells_change:
            self.medium_changed()
        return tx

    def begin_ack(self, src: str, bits: int, sender: str, attempt: int) -> RadioTx:
        """:meth:`begin` an ACK of ``bits`` from ``src`` to ``sender``'s
        ``attempt`` (a MAC's count of its tries: an ACK that ends after the
        sender has given up on that attempt answers nothing); if it would end
        after ``sender``'s held timeout, release that (item 5)."""
        tx = self.begin(src, None, bits)
        tx.ack_for, tx.ack_attempt = sender, attempt
        held = self._held.get(sender)
        # its end is pushed at end_s snapped (DELIVER): before a timeout at the same ns
        if held is not None and tx.end_s > held[0] and to_ns(tx.end_s) > to_ns(held[0]):
            self.release_timeout(sender)
        return tx

    def ack_decoded(self, tx: RadioTx) -> bool:
        """Whether the station the ACK ``tx`` is for decodes it
        (:meth:`received`); if not, its held timeout is released (item 5)."""
        if self.received(tx, tx.ack_for):
            return True
        self.release_timeout(tx.ack_for)
        return False

    def hold_timeout(self, station: str, delay_s: float, fn: Callable[..., Any],
                     *args: Any) -> None:
        """``fn(*args)`` after ``delay_s`` (>= 0, finite) in the ``MEDIUM``
        phase, ``station``'s ACK timeout, held until the ACK decides (item 5;
        :meth:`~netsim.core.simpy_adapter.EventQueue.hold_in`)."""
        self._held[station] = self.sim.hold_in(delay_s, _MEDIUM, fn, args)

    def release_timeout(self, station: str) -> None:
        """Schedule ``station``'s held ACK timeout, if any: it will run."""
        held = self._held.pop(station, None)
        if held is not None:
            self.sim.commit(held)

    def stale_timeout(self, station: str) -> None:
        """Give up ``station``'s held ACK timeout, if any: it would find its
        frame acknowledged."""
        held = self._held.pop(station, None)
        if held is not None:
            self.sim.cancel(held)

    def _update_interference(self) -> None:
        for tx in self.on_air:
            for s in self.stations:
                if s == tx.src:
                    continue
                noise = sum(o.power_mw.get(s, 0.0) for o in self.on_air
                            if o is not tx and o.src != s)
                if noise > tx.interference_mw.get(s, 0.0):
                    if tx.interference_mw is _NO_INTERFERENCE:
                        tx.interference_mw = {}
                    tx.interference_mw[s] = noise  # type: ignore[index]

    def _end(self, tx: RadioTx) -> None:
        # only the stations that sensed tx can turn idle (every end is an event)
        self.on_air.remove(tx)
        senses = self._senses
        for s in tx.sensed_by:
            senses[s] -= 1
        if tx.packet is not None and self.sim.trace.enabled:
            self.sim.record("tx_end", self._source, seq=tx.packet.seq, src=tx.src)
        self.on_air_end(tx)
        if self._tells_idle:
            idle = []
            for s in tx.sensed_by:
                if not senses[s]:
                    idle.append(s)
            if idle:
                self.on_idle(idle, tx)
        if self._tells_change:
            self.medium_changed()

    def received(self, tx: RadioTx, station: str) -> bool:
        """Whether ``station`` decodes ``tx`` (one draw if it might)."""
        signal = tx.power_mw.get(station, 0.0)
        if station in tx.deaf or signal < self.threshold_mw:
            return False
        node = self._radios.get(station)
        if not (node or self._radio(station)).alive:
            return False
        noise = self.noise_mw + tx.interference_mw.get(station, 0.0)
        if noise == 0.0:                # an infinite SNR: certain, no draw
            return True
        p = frame_success_probability(signal / noise, max(tx.bits, self.min_frame_bits),
                                      self.coding_threshold)
        return p >= 1.0 or bool(self._rx_rng.random() < p)

    def deliver_once(self, packet: Packet) -> None:
        """Deliver a unicast frame that its receiver decoded, unless an earlier
        try of it was delivered (a retry after a lost ACK).

        A MAC that calls this has one unicast frame in flight per sender and
        retries only that one (802.11's and 802.15.4's stop-and-wait): so the
        sender's last frame delivered is the only one a try can repeat, and
        only its number is kept (not every number delivered, which grew
        with the run)."""
        last = self._last_delivered
        if last.get(packet.src) != packet.seq:
            last[packet.src] = packet.seq
            self.deliver(packet)

    def give_up(self, packet: Packet, reason: str) -> None:
        """The sender's MAC gives up on ``packet`` (its retry limit, a channel
        access failure, its node stopped): dropped,
        unless its receiver has it already (only the ACKs were lost), which
        is traced ``unacknowledged`` and not counted as dropped, so that every
        packet is counted once, delivered or dropped."""
        if self._last_delivered.get(packet.src) == packet.seq:     # (deliver_once)
            self.sim.record("unacknowledged", self._source, seq=packet.seq, src=packet.src,
                            dst=packet.dst, reason=reason)
        else:
            self.drop(packet, reason)

    def stopped(self, station: str) -> bool:
        """Whether ``station``'s node has stopped (its battery ran out): its
        radio neither sends nor receives."""
        node = self._radios.get(station)
        return not (node or self._radio(station)).alive

    def _radio(self, station: str) -> Node | _Powered:
        """``station``'s node, kept in ``_radios`` once it exists (a component
        is never replaced); an always-alive stand-in while it is not a node."""
        node = self.sim.components.get(station)
        if isinstance(node, Node):
            self._radios[station] = node
            return node
        return _ALWAYS_ON

    def silence(self, station: str, queue: Any) -> None:
        """Give up every frame of a stopped ``station``'s MAC ``queue``
        (:meth:`give_up`)."""
        while queue:
            self.give_up(queue.popleft(), "node_stopped")

    # -- the MAC's hooks ----------------------------------------------------------------------
    def on_air_end(self, tx: RadioTx) -> None:
        """A frame's last bit has left ``tx.src``."""

    def on_busy(self, stations: list[str]) -> None:
        """``stations`` (not empty) have begun to sense the medium busy."""

    def on_idle(self, stations: list[str], last: RadioTx) -> None:
        """``stations`` (not empty) sense the medium idle again (``last`` just
        ended)."""

    def medium_changed(self) -> None:
        """After a frame began or ended and every station was told."""
