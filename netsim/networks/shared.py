"""Shared wired media: the channel that carries frames, under a MAC that decides
when they start (the base of CAN, TDMA, CSMA/CD, round robin, FDMA, FlexRay).

The split follows ns-3's (wifi, lr-wpan): the PHY
(:class:`~netsim.networks.phy.FramePhy`) times a frame, the channel (this
class) carries it from its first bit to its delivery, and the MAC (each
protocol's subclass) queues frames and starts them.
"""
from __future__ import annotations

from typing import Any, Callable, Mapping, NamedTuple

from ..core.kernel import Phase, Simulation
from ..core.messages import Packet
from .base import Network, NodeDelays
from .loss import LossModel
from .phy import FramePhy

_DELIVER, _MEDIUM = Phase.DELIVER, Phase.MEDIUM


class Transmission(NamedTuple):
    """A frame on the medium: its packet, when it started and how long it
    lasts. It is on the medium while it is in :attr:`SharedMedium.active`."""

    packet: Packet
    start_s: float
    duration_s: float


# NamedTuple's generated __new__ is a Python function; tuple.__new__ is not
_new_tx = tuple.__new__


class SharedMedium(Network):
    """A wired medium shared by several senders.

    Contract:

    1. the PHY, :attr:`phy`, gives each frame's bits and airtime
       (:meth:`frame_time_s`), nothing else;
    2. the channel is this class: :meth:`start_frame` puts a frame on the
       medium and returns its :class:`Transmission`; at its end the loss
       model is asked once and the packet is delivered ``propagation_s``
       later (or dropped: lost frames still use the medium);
       :meth:`abort_frame` ends a frame early (a collision, a preemption)
       without delivering it; :attr:`active` holds the frames on the medium
       (several at once only where the MAC allows it, e.g. FDMA's bands);
    3. the MAC is the subclass: :meth:`transmit` queues the frame and decides
       when it starts; :meth:`medium_free` is called after every frame ends
       (a MAC that aborts a frame continues by itself), as the last thing
       the frame's end does, so that :meth:`in_medium_phase` may decide
       there and then;
    4. every packet ends in :meth:`deliver` or :meth:`drop` (a broadcast
       frame is delivered to every receiver).

    Parameters
    ----------
    rate_bps, overhead_bits, min_frame_bits, propagation_s :
        The PHY's parameters (:class:`~netsim.networks.phy.FramePhy`), unless
        ``phy`` is given.
    phy : FramePhy, optional
        A PHY of the subclass's own (CAN's, with bit stuffing).
    """

    def __init__(self, sim: Simulation, name: str, rate_bps: float,
                 overhead_bits: int = 0, min_frame_bits: int = 0,
                 propagation_s: float = 0.0,
                 loss: LossModel | Mapping[str, Any] | None = None,
                 pre_delay_s: NodeDelays = 0.0, post_delay_s: NodeDelays = 0.0,
                 phy: FramePhy | None = None) -> None:
        self.phy = phy or FramePhy(name, float(rate_bps), overhead_bits, min_frame_bits,
                                   propagation_s)
        super().__init__(sim, name, loss, pre_delay_s, post_delay_s)
        self.active: list[Transmission] = []
        self._by_size = self.phy.by_size          # (timing per size, or None)
        self._plain_end = type(self).end_frame is SharedMedium.end_frame
        # the frame's end event, bound once (a bound method made per frame costs
        # an allocation and its release)
        self._end_event = self.end_frame if self._plain_end else self._frame_done
        # a MAC that leaves the hook as it is (FDMA: each band goes on by itself)
        # is not called at every frame's end
        self._tells_free = type(self).medium_free is not SharedMedium.medium_free
        self._ending = False        # in a frame's end, until medium_free returns
        # the PHY's parameters, as attributes of the network (as before the split)
        self.rate_bps = self.phy.rate_bps
        self.overhead_bits = self.phy.overhead_bits
        self.min_frame_bits = self.phy.min_frame_bits
        self.propagation_s = self.phy.propagation_s

    def in_medium_phase(self, fn: Callable[..., Any], *args: Any) -> None:
        """Call ``fn(*args)`` in this instant's ``MEDIUM`` phase (where every
        frame queued at this instant competes).

        From :meth:`medium_free` (the end of a frame's event, item 3) this is
        done at once when no other event is scheduled at this instant: no
        frame can then be queued before the ``MEDIUM`` phase, so deciding now
        is deciding then, one kernel event fewer per frame under load.
        Anywhere else (a ``send``, which more sends may follow) it is an event.
        """
        sim = self.sim
        # (decide_now and sim.alone_now, inline: once a frame)
        if self._ending and (not (heap := sim.heap) or heap[0][0] > sim.now):
            self._ending = False
            fn(*args)
        else:
            sim.push(sim.now, _MEDIUM, fn, args)

    def decide_now(self) -> bool:
        """Whether what this instant's ``MEDIUM`` phase would decide may be
        decided now (:meth:`in_medium_phase`); true once per frame end."""
        sim = self.sim
        # (sim.alone_now, inline: once a frame)
        if self._ending and (not (heap := sim.heap) or heap[0][0] > sim.now):
            self._ending = False    # once: what follows waits for its phase
            return True
        return False

    @property
    def busy(self) -> bool:
        """Carrier sense: a frame is on the medium."""
        return bool(self.active)

    def frame_time_s(self, packet: Packet) -> float:
        """Time the packet's frame occupies the medium: the PHY's airtime,
        which is also :meth:`start_frame`'s default (a MAC that overrides
        this, FDMA, passes its value to :meth:`start_frame`)."""
        by_size = self._by_size
        return (by_size[packet.size_bits] if by_size is not None
                else self.phy.timing(packet))[1]

    def start_frame(self, packet: Packet, duration_s: float | None = None,
                    start_s: float | None = None) -> Transmission:
        """Put ``packet``'s frame on the medium now for ``duration_s`` (by
        default the PHY's airtime, :meth:`frame_time_s`'s: a MAC that times
        frames otherwise, FDMA's bands, passes its own).

        ``start_s``: the frame's start on the MAC's own clock (a slot's
        start, the exact end of the frame before it), within
        :data:`~netsim.core.trace.HALF_NS_S` of now; the frame then ends at
        ``start_s + duration_s`` on the grid, not ``duration_s`` after now,
        so that frames timed by a protocol's clock stay on it."""
        sim = self.sim
        if duration_s is None:      # (frame_time_s's lookup, inline: once a frame)
            by_size = self._by_size
            duration_s = (by_size[packet.size_bits] if by_size is not None
                          else self.phy.timing(packet))[1]
        if start_s is None:
            start_s = sim.now
        tx = _new_tx(Transmission, (packet, start_s, duration_s))
        self.active.append(tx)
        if sim.trace.enabled:      # a record's fields cost a dict even when not kept
            sim.record("tx_start", self._source, seq=packet.seq, src=packet.src,
                       duration_s=duration_s)
        # (the PHY's airtime: >= 0 and finite, so no call_in check). A MAC that
        # keeps end_frame as it is gets it as the frame's end event itself
        # (one call a frame less); one that overrides it, through _frame_done
        # (push_at of start_s + duration_s: push_in of duration_s when start_s is now,
        # the same arithmetic; a MAC's start_s lies within half a ns of now)
        sim.push_at(start_s + duration_s, _DELIVER, self._end_event,
                    (packet, tx) if self._plain_end else (tx,))
        return tx

    def abort_frame(self, tx: Transmission, reason: str) -> None:
        """End ``tx`` now without delivering it (the MAC keeps the packet)."""
        self.active.remove(tx)
        if self.sim.trace.enabled:
            self.sim.record("tx_abort", self._source, seq=tx.packet.seq, src=tx.packet.src,
                            reason=reason)

    def _frame_done(self, tx: Transmission) -> None:
        try:
            self.active.remove(tx)
        except ValueError:      # aborted: no longer on the medium
            return
        self.end_frame(tx.packet)

    def end_frame(self, packet: Packet, tx: Transmission | None = None) -> None:
        """The frame's last bit has left: loss, delivery, then the MAC's turn.
        (``tx``: the frame's transmission, still to be taken off the medium,
        where this is the frame's end event itself; nothing happens if it is
        no longer on it, aborted. A MAC's override is called without it.)"""
        if tx is not None:
            try:
                self.active.remove(tx)
            except ValueError:      # aborted: no longer on the medium
                return
        sim = self.sim
        if sim.trace.enabled:
            sim.record("tx_end", self._source, seq=packet.seq, src=packet.src)
        if self.loss is not None and self.is_lost(packet):
            self.drop(packet, "loss")
        elif self.propagation_s > 0:
            sim.call_in(self.propagation_s, _DELIVER, self.deliver, packet)
        else:
            self.deliver(packet)
        if self._tells_free:
            self._ending = True
            try:
                self.medium_free()
            finally:
                self._ending = False

    def medium_free(self) -> None:
        """Hook: a frame has ended."""
