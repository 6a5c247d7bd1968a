"""The base of every network: sending, loss, delivery into mailboxes, tracing,
broadcast, and the per-node pre- and post-processing delays of TrueTime's
network interfaces.

Two of TrueTime's conventions hold on every network: a packet sent to
:data:`BROADCAST` (or to 0, TrueTime's broadcast address) is carried once
and delivered to the port of every other node that has a mailbox of that
name; and a packet sent without a priority goes by its sender's node number
(:attr:`Node.number`, TrueTime's default for CAN and the other prioritised
media, so lower-numbered nodes win arbitration).

Families subclass :class:`Network` (point-to-point delay networks, shared
media such as CAN and TDMA) and register under a name in
:data:`network_registry`, which experiment files resolve through.
"""
from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, replace
from typing import Any, ClassVar, Mapping, Sequence, Union

from ..core.kernel import LONGEST_RUN_S, Phase, Simulation
from ..core.messages import Packet
from ..core.node import Node
from ..core.registry import Registry
from ..errors import ConfigurationError, RegistryError
from .loss import LossModel, as_loss_model

network_registry: Registry["Network"] = Registry("network")
# module constants: Phase.X goes through EnumType's attribute hook at every use
_RELEASE, _DELIVER = Phase.RELEASE, Phase.DELIVER
# the data fields of the records of every packet (Trace.add_row)
_SENT = ("seq", "src", "dst", "port", "size_bits", "priority")
_DELIVERED = ("seq", "src", "dst", "sent_s", "delay_s")

#: The destination of a broadcast: every other node that has the port's mailbox.
BROADCAST = "*"
#: A delay for every node, or one per node name (absent nodes: 0).
NodeDelays = Union[float, Mapping[str, float]]
#: The ``(default, per node)`` table of no delays (a look-up to skip).
_NO_DELAYS = (0.0, {})


def node_delay_table(network: str, field: str, value: NodeDelays) -> tuple[float, dict[str, float]]:
    """``(default, per node)`` of a :data:`NodeDelays`, checked >= 0 and finite."""
    table = dict(value) if isinstance(value, Mapping) else {}
    default = 0.0 if isinstance(value, Mapping) else float(value)
    for key, v in [("", default)] + list(table.items()):
        if not 0 <= v <= LONGEST_RUN_S:
            where = f"[{key!r}]" if key else ""
            raise ConfigurationError(f"network {network!r}: {field}{where} must be >= 0 and "
                                     f"at most {LONGEST_RUN_S:.0f} s (2**22 s, the longest "
                                     f"run), got {v}")
    return default, {k: float(v) for k, v in table.items()}


@dataclass(frozen=True)
class NetworkStats:
    """Counters of a network, as :attr:`Network.stats` gives them: a snapshot
    taken when read (read it again for later counts)."""

    sent: int = 0
    delivered: int = 0
    dropped: int = 0


class Network(ABC):
    """Base of all networks: sending, loss, delivery into mailboxes, tracing.

    Contract:

    1. :meth:`send` numbers and traces a packet and hands it to
       :meth:`transmit` after the sender's pre-processing delay;
    2. a subclass implements :meth:`transmit`, which must eventually call
       :meth:`deliver` or :meth:`drop` for the packet;
    3. :meth:`deliver` of a packet to :data:`BROADCAST` hands a copy to every
       receiver (:meth:`broadcast_receivers`); each copy is posted after its
       receiver's post-processing delay;
    4. every random draw comes from the network's own streams
       (``net/<name>/...``), so a seed gives one trace;
    5. a stopped node (:meth:`~netsim.core.node.Node.stop`) sends nothing
       (its packets are dropped at ``send``) and receives nothing (dropped
       at delivery); a node's battery pays for the ``size_bits`` of every
       packet it sends and of every packet delivered to it.

    Parameters
    ----------
    sim : Simulation
    name : str
        Unique name; also the key of its random streams (``net/<name>/...``).
    loss : LossModel or dict, optional
        Packet loss, combined with the network's own timing.
    pre_delay_s, post_delay_s : float or mapping of node name to float
        TrueTime's per-node interface delays: from ``send`` to the medium at
        the sender, and from the medium to the mailbox at the receiver.
    """

    #: Whether a packet's ``size_bits`` can change when it arrives (a medium's
    #: airtime); false for the delay networks, whose delay is drawn whatever
    #: the size (the size still drains a battery).
    times_by_size: ClassVar[bool] = True
    #: Whether a packet from a node to itself is delivered (false on a radio
    #: channel: a station does not hear its own frame).
    carries_to_self: ClassVar[bool] = True

    def __init__(self, sim: Simulation, name: str,
                 loss: LossModel | Mapping[str, Any] | None = None,
                 pre_delay_s: NodeDelays = 0.0, post_delay_s: NodeDelays = 0.0) -> None:
        self._pre_s = node_delay_table(name, "pre_delay_s", pre_delay_s)
        self._post_s = node_delay_table(name, "post_delay_s", post_delay_s)
        # whether any node has a delay: most networks have none, and skip the look-up
        self._any_pre = self._pre_s != _NO_DELAYS
        self._any_post = self._post_s != _NO_DELAYS
        self.sim = sim
        self.name = name
        self.loss = as_loss_model(loss)
        #: The delay of every packet delivered so far, in delivery order.
        self.delays_s: list[float] = []
        self._seq = 0               # packets sent so far (the last one's number)
        self._dropped = 0
        self._source = f"net/{name}"
        self._loss_rng = sim.rng(f"net/{name}/loss")
        sim.add(self._source, self)

    @property
    def stats(self) -> NetworkStats:
        """The counters so far (a snapshot). Each is kept where it is counted
        anyway: sent is the last sequence number, delivered the number of
        delays recorded, so the per-packet paths count nothing twice."""
        return NetworkStats(self._seq, len(self.delays_s), self._dropped)

    @property
    def least_delay_s(self) -> float:
        """A lower bound of every packet's delay (the least pre- plus the least
        post-processing delay unless a network knows better): what a receiver
        can rely on before it is built."""
        return sum(min(default, *table.values(), default) for default, table
                   in (self._pre_s, self._post_s))

    def _node(self, node: "Node | str") -> "Node":
        if isinstance(node, str):
            try:
                return self.sim.components[node]
            except KeyError:
                raise RegistryError(f"network {self.name!r}: no node named {node!r}") from None
        return node

    def send(self, src: "Node", dst: "Node | str | int", port: str, payload: Any,
             size_bits: int = 0, priority: int | None = None) -> Packet:
        """Send ``payload`` from ``src`` to mailbox ``port`` of ``dst``
        (:data:`BROADCAST` or 0: of every other node that has one); the
        priority defaults to the sender's node number."""
        sim = self.sim
        if isinstance(dst, Node):           # (first: a node is neither 0 nor BROADCAST)
            dst_name = dst.name
        elif dst == 0 or dst == BROADCAST:
            dst_name = BROADCAST
        else:
            dst_name = dst  # type: ignore[assignment]
            if dst_name not in self.sim.components:
                self._node(dst_name)  # raises the clear error
        if priority is None:
            priority = src.number
        self._seq = seq = self._seq + 1
        now = sim.now
        packet = Packet(seq, self.name, src.name, dst_name, port, payload,
                        size_bits, priority, now)
        if sim.trace.enabled:
            sim.trace.add_row((now, "sent", self._source, _SENT, seq, packet.src, dst_name,
                               port, size_bits, priority))
        if not src.alive:
            self.drop(packet, "node_stopped")       # its radio, its interface: off
            return packet
        if src.battery is not None:
            src.battery.sent(size_bits)
        if self._any_pre and (pre_s := self.pre_delay_s(src.name)) > 0:
            sim.push_in(pre_s, _RELEASE, self.transmit, (packet,))
        else:
            self.transmit(packet)
        return packet

    def pre_delay_s(self, node: str) -> float:
        """The pre-processing delay of sender ``node``."""
        default, table = self._pre_s
        return table.get(node, default)

    def post_delay_s(self, node: str) -> float:
        """The post-processing delay of receiver ``node``."""
        default, table = self._post_s
        return table.get(node, default)

    def broadcast_receivers(self, packet: Packet) -> list[str]:
        """Who a broadcast reaches: every node but the sender that has a mailbox
        named ``packet.port`` (the nodes listening on that port), by name."""
        return [name for name, c in self.sim.components.items()
                if isinstance(c, Node) and name != packet.src and packet.port in c.mailboxes]

    def is_lost(self, packet: Packet) -> bool:
        """Ask the loss model whether ``packet`` is lost (one draw per call)."""
        return self.loss is not None and self.loss.lost(self._loss_rng, (packet.src, packet.dst))

    def node_names(self) -> dict[str, "Sequence[str] | Mapping[Any, str]"]:
        """Names of nodes this network's parameters give, by parameter (a TDMA
        schedule's slot owners); they must be nodes of the simulation once the
        loops are built. Per parameter, a sequence of names (a name's index is
        its place in the file) or a mapping from a place below the parameter
        (a key, or a tuple of keys and indices) to a name. Default: the nodes
        of the per-node ``pre_delay_s`` and ``post_delay_s`` (a misspelt one
        would silently get no delay); a subclass adds its own to these."""
        return {field: {node: node for node in table}
                for field, (_, table) in (("pre_delay_s", self._pre_s),
                                          ("post_delay_s", self._post_s)) if table}

    def built_problems(self) -> list[tuple[tuple, str]]:
        """Once the setup is built: problems of parameters that name its
        components (a position read from a plant that is not there), as
        (location in the network's spec, message). Default: none."""
        return []

    @abstractmethod
    def transmit(self, packet: Packet) -> None:
        """Carry ``packet``: schedule its delivery or drop it (item 3 above)."""

    def deliver(self, packet: Packet, post_delayed: bool = False) -> None:
        """The medium hands ``packet`` over now: to its destination (or, a
        broadcast, to a copy for every receiver), each after its receiver's
        post-processing delay, when :meth:`post` puts it in the mailbox.
        (``post_delayed``: that delay is over; the body of :meth:`post`, here
        so that a packet delivered with no delay costs one Python call.)"""
        dst = packet.dst
        if not post_delayed:
            if dst == BROADCAST:
                for receiver in self.broadcast_receivers(packet):
                    self.deliver(replace(packet, dst=receiver))
                return
            if self._any_post and (post_s := self.post_delay_s(dst)) > 0:
                self.sim.push_in(post_s, _DELIVER, self.deliver, (packet, True))
                return
        sim = self.sim
        node = sim.components[dst]
        if not node.alive:
            self.drop(packet, "node_stopped")
            return
        if node.battery is not None:
            node.battery.received(packet.size_bits)
        packet.arrival_s = now = sim.now
        delay = now - packet.send_time_s
        self.delays_s.append(delay)         # (also the count of deliveries: stats)
        if sim.trace.enabled:
            sim.trace.add_row((now, "delivered", self._source, _DELIVERED, packet.seq,
                               packet.src, dst, packet.send_time_s, delay))
        box = node.mailboxes.get(packet.port)
        (box if box is not None else node.mailbox(packet.port)).post(packet)

    def post(self, packet: Packet) -> None:
        """Post ``packet`` into its destination mailbox (now), traced
        ``delivered``: its post-processing delay is over."""
        self.deliver(packet, True)

    def drop(self, packet: Packet, reason: str) -> None:
        """``packet`` is lost for ``reason`` (traced ``dropped``)."""
        self._dropped += 1
        self.sim.record("dropped", self._source, seq=packet.seq, src=packet.src,
                        dst=packet.dst, sent_s=packet.send_time_s, reason=reason)


def make_network(sim: Simulation, name: str, model: str, **params: Any) -> Network:
    """Build the network registered as ``model`` (e.g. ``"gaussian"``)."""
    return network_registry.get(model)(sim, name, **params)
