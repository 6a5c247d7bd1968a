"""The base of every network: sending, loss, delivery into mailboxes, tracing.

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
from dataclasses import dataclass
from typing import Any, Mapping, Sequence

from ..core.kernel import Simulation
from ..core.messages import Packet
from ..core.node import Node
from ..core.registry import Registry
from ..errors import RegistryError
from .loss import LossModel, as_loss_model

network_registry: Registry["Network"] = Registry("network")

#: Destination of a broadcast (TrueTime's node 0).
BROADCAST = "*"


@dataclass
class NetworkStats:
    """Counters of a network."""

    sent: int = 0
    delivered: int = 0
    dropped: int = 0


class Network(ABC):
    """Base of all networks: sending, loss, delivery into mailboxes, tracing.

    Subclasses implement :meth:`transmit`, which must eventually call
    :meth:`deliver` or :meth:`drop` for the packet.

    Parameters
    ----------
    sim : Simulation
    name : str
        Unique name; also the key of its random streams (``net/<name>/...``).
    loss : LossModel or dict, optional
        Packet loss, combined with the network's own timing.
    """

    def __init__(self, sim: Simulation, name: str,
                 loss: LossModel | Mapping[str, Any] | None = None) -> None:
        self.sim = sim
        self.name = name
        self.loss = as_loss_model(loss)
        self.stats = NetworkStats()
        self.delays_s: list[float] = []
        self._seq = 0
        self._source = f"net/{name}"
        self._loss_rng = sim.rng(f"net/{name}/loss")
        sim.add(self._source, self)

    @property
    def least_delay_s(self) -> float:
        """A lower bound of every packet's delay (0 unless a network knows
        better): what a receiver can rely on before it is built."""
        return 0.0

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
        if dst == 0 or dst == BROADCAST:
            dst_name = BROADCAST
        else:
            dst_name = dst if isinstance(dst, str) else dst.name  # type: ignore[union-attr]
            if dst_name not in self.sim.components:
                self._node(dst_name)  # raises the clear error
        if priority is None:
            priority = src.number
        self._seq += 1
        sim = self.sim
        packet = Packet(self._seq, self.name, src.name, dst_name, port, payload,
                        size_bits, priority, sim.now)
        self.stats.sent += 1
        if sim.trace.enabled:
            sim.record("sent", self._source, seq=packet.seq, src=packet.src, dst=dst_name,
                       port=port, size_bits=size_bits, priority=priority)
        self.transmit(packet)
        return packet

    def is_lost(self, packet: Packet) -> bool:
        """Ask the loss model whether ``packet`` is lost (one draw per call)."""
        return self.loss is not None and self.loss.lost(self._loss_rng, (packet.src, packet.dst))

    def node_names(self) -> dict[str, Sequence[str]]:
        """Names of nodes this network's parameters give, by parameter (a TDMA
        schedule's slot owners); they must be nodes of the simulation once the
        loops are built. Default: none."""
        return {}

    @abstractmethod
    def transmit(self, packet: Packet) -> None:
        """Carry ``packet``: schedule its delivery or drop it (item 3 above)."""

    def deliver(self, packet: Packet) -> None:
        """Hand ``packet`` to its destination mailbox (now)."""
        sim = self.sim
        now = sim.now
        packet.arrival_s = now
        delay = now - packet.send_time_s
        self.stats.delivered += 1
        self.delays_s.append(delay)
        if sim.trace.enabled:
            sim.record("delivered", self._source, seq=packet.seq, src=packet.src,
                       dst=packet.dst, sent_s=packet.send_time_s, delay_s=delay)
        if packet.dst != BROADCAST:
            sim.components[packet.dst].mailbox(packet.port).post(packet)
            return
        for node in list(sim.components.values()):
            if (isinstance(node, Node) and node.name != packet.src
                    and packet.port in node.mailboxes):
                node.mailbox(packet.port).post(packet)

    def drop(self, packet: Packet, reason: str) -> None:
        """``packet`` is lost for ``reason`` (traced ``dropped``)."""
        self.stats.dropped += 1
        self.sim.record("dropped", self._source, seq=packet.seq, src=packet.src,
                        dst=packet.dst, sent_s=packet.send_time_s, reason=reason)


def make_network(sim: Simulation, name: str, model: str, **params: Any) -> Network:
    """Build the network registered as ``model`` (e.g. ``"gaussian"``)."""
    return network_registry.get(model)(sim, name, **params)
