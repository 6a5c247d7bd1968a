"""Switched Ethernet: full-duplex links, store-and-forward switches with a FIFO
of bounded memory per output port (TrueTime's "symmetric output buffers"),
loss on overflow, one switch or a tree of them."""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field, replace
from typing import Any, Mapping, Sequence

from ..core.kernel import Phase, Simulation
from ..core.messages import Packet
from ..core.node import Node
from ..errors import ConfigurationError, NetworkError
from .base import BROADCAST, Network, NodeDelays, network_registry
from .loss import LossModel
from .phy import FramePhy, check_delay, check_nonnegative

# a module constant: Phase.X goes through EnumType's attribute hook at every use
_DELIVER = Phase.DELIVER

#: The switch of a network built without a topology: every node is on it.
DEFAULT_SWITCH = "switch"


@dataclass(eq=False)
class Port:
    """One direction of a full-duplex link: a FIFO and the frame on the wire."""

    src: str
    dst: str
    limit_bits: float = math.inf
    queue: deque = field(default_factory=deque)
    busy: bool = False
    used_bits: int = 0       # queued and on the wire (freed when the last bit leaves)
    overflows: int = 0


@network_registry.register("switched_ethernet")
class SwitchedEthernet(Network):
    """Switched Ethernet.

    Each node has a full-duplex link to a switch; every direction of every
    link carries one frame at a time at ``rate_bps``, first in, first out, a
    frame taking ``max(min_frame_bits, size + overhead_bits) / rate_bps``. A
    switch stores a frame once its last bit has arrived, waits
    ``switch_delay_s``, and queues it at the output port towards its
    destination. A port's memory (``port_memory_bits``, frames queued and on
    the wire) that cannot take the frame drops it (traced ``dropped`` with
    reason ``switch_overflow``). A broadcast is flooded: every switch sends
    a copy out of every port but the one it came in by.

    Parameters
    ----------
    switches : mapping of switch name to neighbour names, optional
        The topology: each switch's neighbours, nodes and other switches (a
        link may be listed from either end). The switches must form a tree
        and each node hangs off exactly one switch. Default: one switch
        (``"switch"``) that every node is on.
    port_memory_bits : int, optional
        Memory of each switch output port; default unbounded.
    """

    def __init__(self, sim: Simulation, name: str, rate_bps: float,
                 min_frame_bits: int = 0, overhead_bits: int = 0,
                 switches: Mapping[str, Sequence[str]] | None = None,
                 port_memory_bits: int | None = None, switch_delay_s: float = 0.0,
                 loss: LossModel | Mapping[str, Any] | None = None,
                 pre_delay_s: NodeDelays = 0.0, post_delay_s: NodeDelays = 0.0) -> None:
        self.phy = FramePhy(name, float(rate_bps), overhead_bits, min_frame_bits)
        # a plain FramePhy times by size alone: its memo is indexed directly
        self._by_size: dict[int, tuple[int, float]] = self.phy.by_size  # type: ignore[assignment]
        check_delay(name, "switch_delay_s", switch_delay_s)
        if port_memory_bits is not None:
            check_nonnegative(name, "port_memory_bits", port_memory_bits)
        super().__init__(sim, name, loss, pre_delay_s, post_delay_s)
        self.switch_delay_s = switch_delay_s
        self.port_memory_bits = math.inf if port_memory_bits is None else port_memory_bits
        self._neighbours: dict[str, set[str]] = {}
        self._switch_of: dict[str, str] = {}
        self._node_places: dict[tuple[str, int], str] = {}
        self._build_topology(switches or {DEFAULT_SWITCH: []})
        self.implicit = switches is None
        self.ports: dict[tuple[str, str], Port] = {}
        # each node's uplink, a unicast frame's next port from a switch per destination
        # (no topology walk a hop)
        self._uplinks: dict[str, Port] = {}
        self._next_ports: dict[str, dict[str, Port]] = {}

    # -- topology ---------------------------------------------------------------------------
    def _build_topology(self, switches: Mapping[str, Sequence[str]]) -> None:
        names = set(switches)
        for sw in switches:
            self._neighbours.setdefault(sw, set())
        for sw, around in switches.items():
            for j, other in enumerate(around):
                if other in names:
                    self._neighbours[sw].add(other)
                    self._neighbours[other].add(sw)
                    continue
                self._node_places[(sw, j)] = other          # (node_names: its place)
                if self._switch_of.setdefault(other, sw) != sw:
                    raise ConfigurationError(f"network {self.name!r}: node {other!r} is on "
                                             f"two switches, {self._switch_of[other]!r} "
                                             f"and {sw!r}")
        links = sum(len(v) for v in self._neighbours.values()) // 2
        seen = self._reach(next(iter(names)))
        if len(seen) != len(names) or links != len(names) - 1:
            raise ConfigurationError(f"network {self.name!r}: the switches must form a tree "
                                     f"(connected, no loops); got {dict(switches)}")

    def _reach(self, start: str) -> dict[str, str]:
        """Switches reachable from ``start``, each with its next hop towards it."""
        hop = {start: start}
        todo = deque([start])
        while todo:
            sw = todo.popleft()
            for nb in sorted(self._neighbours[sw]):
                if nb not in hop:
                    hop[nb] = sw
                    todo.append(nb)
        return hop

    def node_names(self) -> dict[str, Sequence[str]]:
        return {**super().node_names(),
                **({} if self.implicit else {"switches": self._node_places})}

    def switch_of(self, node: str) -> str:
        """The switch ``node`` hangs off."""
        if self.implicit:
            return DEFAULT_SWITCH
        try:
            return self._switch_of[node]
        except KeyError:
            raise NetworkError(self.name, ("switches",), f"node {node!r} is on no "
                               "switch") from None

    def _port(self, src: str, dst: str) -> Port:
        port = self.ports.get((src, dst))
        if port is None:
            # a switch's output port has bounded memory; a node's uplink is its own queue
            limit = self.port_memory_bits if src in self._neighbours else math.inf
            port = self.ports[(src, dst)] = Port(src, dst, limit)
        return port

    def _outputs(self, switch: str, packet: Packet, came_from: str) -> list[tuple[str, Packet]]:
        """Where ``switch`` sends ``packet`` next: (neighbour, packet) pairs."""
        if packet.dst != BROADCAST:
            target = self.switch_of(packet.dst)
            if target == switch:
                return [(packet.dst, packet)]
            return [(self._reach(target)[switch], packet)]
        out = [(nb, packet) for nb in sorted(self._neighbours[switch]) if nb != came_from]
        receivers = set(self.broadcast_receivers(packet))
        here = [n for n, c in self.sim.components.items() if isinstance(c, Node)
                and n in receivers and (self.implicit or self._switch_of.get(n) == switch)]
        return out + [(n, replace(packet, dst=n)) for n in here if n != came_from]

    # -- frames -----------------------------------------------------------------------------
    def transmit(self, packet: Packet) -> None:
        port = self._uplinks.get(packet.src)
        if port is None:
            port = self._uplinks[packet.src] = self._port(packet.src,
                                                          self.switch_of(packet.src))
        self._enqueue(port, packet)

    def _next_port(self, switch: str, packet: Packet) -> Port:
        """The port a unicast ``packet`` leaves ``switch`` by."""
        ports = self._next_ports.get(switch)
        if ports is None:
            ports = self._next_ports[switch] = {}
        port = ports.get(packet.dst)
        if port is None:
            [(hop, _)] = self._outputs(switch, packet, switch)     # (one, for a unicast)
            port = ports[packet.dst] = self._port(switch, hop)
        return port

    def _enqueue(self, port: Port, packet: Packet) -> None:
        bits = self._by_size[packet.size_bits][0]
        if port.used_bits + bits > port.limit_bits:
            port.overflows += 1
            self.drop(packet, "switch_overflow")
            return
        port.used_bits += bits
        port.queue.append(packet)
        if not port.busy:
            self._start(port)

    def _start(self, port: Port) -> None:
        """Put the frame at the head of the idle ``port``'s queue on the wire."""
        port.busy = True
        packet = port.queue[0]
        duration = self._by_size[packet.size_bits][1]
        sim = self.sim
        if sim.trace.enabled:
            sim.record("tx_start", self._source, seq=packet.seq, src=port.src,
                       dst=port.dst, duration_s=duration)
        # push_in: call_in without its checks, which a PHY's airtime (finite, >= 0) passes
        sim.push_in(duration, _DELIVER, self._arrive, (port,))

    def _arrive(self, port: Port) -> None:
        packet = port.queue.popleft()
        port.busy = False
        port.used_bits -= self._by_size[packet.size_bits][0]
        if port.queue:
            self._start(port)
        if port.dst in self._neighbours:          # a switch: store, then forward
            if self.switch_delay_s > 0:     # (checked >= 0 and finite: push_in, as above)
                self.sim.push_in(self.switch_delay_s, _DELIVER, self._forward,
                                 (port.dst, packet, port.src))
            else:
                self._forward(port.dst, packet, port.src)
        elif self.is_lost(packet):
            self.drop(packet, "loss")
        else:
            self.deliver(packet)

    def _forward(self, switch: str, packet: Packet, came_from: str) -> None:
        if packet.dst != BROADCAST:
            self._enqueue(self._next_port(switch, packet), packet)
            return
        for nb, copy in self._outputs(switch, packet, came_from):
            self._enqueue(self._port(switch, nb), copy)
