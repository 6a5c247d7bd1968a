"""PROFINET IO, as TrueTime models it: a send cycle of a synchronisation
interval, an RT Class 3 (IRT) interval on a fixed schedule, and an RT Class 1
/ NRT interval in which frames travel hop by hop through the nodes, each a
switch with up to four ports, cutting through a node whose queue is empty."""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field, replace
from typing import Any, Mapping, Sequence

from ..core.kernel import Phase, Simulation
from ..core.messages import Packet
from ..core.node import Node
from ..core.trace import HALF_NS_S
from ..errors import ConfigurationError, NetworkError
from .base import BROADCAST, Network, NodeDelays, network_registry
from .loss import LossModel
from .queues import PriorityFifo
from .phy import FramePhy, check_nonnegative

# a module constant: Phase.X goes through EnumType's attribute hook at every use
_MEDIUM, _DELIVER = Phase.MEDIUM, Phase.DELIVER

#: TrueTime's address: a node has read a frame's destination after these bits.
ADDRESS_BITS = 114
#: Ports of a node (TrueTime's): it links to at most this many others.
MAX_PORTS = 4
_EPS_S = 1e-12


@dataclass(frozen=True)
class IrtSlot:
    """One row of the IRT schedule: frames from ``src`` to mailbox ``port`` of
    ``dst`` leave ``start_s`` after the IRT interval begins and arrive
    ``transmission_s`` later."""

    port: str
    src: str
    dst: str
    start_s: float
    transmission_s: float


#: The fields of an IRT row, as files give them.
IRT_FIELDS = ("port", "src", "dst", "start_s", "transmission_s")


def irt_slot(network: str, index: int, row: Mapping[str, Any]) -> IrtSlot:
    """Row ``index`` of a file's ``irt_schedule`` as an :class:`IrtSlot`, every
    field checked: names are strings, the receiver one node (no broadcast),
    times finite numbers >= 0 (a file's ``.nan``, ``.inf`` or ``true`` is
    refused here, the row's fields being below what the file's type checks
    see)."""
    where = f"network {network!r}: irt_schedule[{index}]"
    if not isinstance(row, Mapping):
        raise ConfigurationError(f"{where} must be a mapping of {', '.join(IRT_FIELDS)}, "
                                 f"got {row!r}")
    missing, unknown = set(IRT_FIELDS) - set(row), set(row) - set(IRT_FIELDS)
    if missing or unknown:
        raise ConfigurationError(
            f"{where}: " + "; ".join(f"{what} {', '.join(sorted(map(str, keys)))}"
                                     for what, keys in (("missing", missing),
                                                        ("unknown", unknown)) if keys)
            + f" (fields: {', '.join(IRT_FIELDS)})")
    for key in ("port", "src", "dst"):
        if not isinstance(row[key], str) or not row[key]:
            raise ConfigurationError(f"{where}.{key} must be a name, got {row[key]!r}")
    if row["dst"] == BROADCAST:
        raise ConfigurationError(f"{where}.dst must be one receiver, not a broadcast")
    for key in ("start_s", "transmission_s"):
        value = row[key]
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise ConfigurationError(f"{where}.{key} must be a number, got {value!r}")
        check_nonnegative(network, f"irt_schedule[{index}].{key}", value)
    return IrtSlot(row["port"], row["src"], row["dst"], float(row["start_s"]),
                   float(row["transmission_s"]))


@dataclass(eq=False)
class _Link:
    """A node's output port towards a neighbour: a queue and when it is free."""

    queue: PriorityFifo = field(default_factory=PriorityFifo)   # (priority, arrival, packet)
    free_s: float = 0.0         # its last frame's exact end (on the cycle's clock)
    pending: bool = False       # a try is scheduled
    retry_s: float = 0.0        # and when, exactly (the grid runs it within half a ns)
    hop: str = ""               # the neighbour it leads to


@dataclass(eq=False)
class _IrtState:
    fresh: deque = field(default_factory=deque)
    last: Packet | None = None


@network_registry.register("profinet")
class ProfinetIO(Network):
    """PROFINET IO. A cycle of ``sync_bits / rate_bps`` (nothing moves), the
    IRT interval (as long as its schedule's latest ``start_s +
    transmission_s``) and ``nrt_bits / rate_bps`` of NRT; the first cycle
    starts at 0.

    - **IRT** (TrueTime's message ID > 0): a frame matching a row of
      ``irt_schedule`` (its sender, receiver and port) leaves at the row's
      time in the next IRT interval and is delivered ``transmission_s``
      later. The latest frame of each row is sent again in every later
      IRT interval until a new one is sent (cyclic I/O data); fresh frames
      go one per cycle, first in first out.
    - **NRT** (every other frame): frames go hop by hop along the shortest
      path of ``links`` (ties broken by the order of the links), each hop a
      full-duplex link at ``rate_bps`` with a queue at its sending node
      ordered by ``priority`` (smallest first), then by arrival. A frame
      starts on a link only in the NRT interval and only if it ends before
      the cycle does. When the first ``ADDRESS_BITS`` of a frame have
      reached a node that is not its destination and whose output towards
      the next hop is idle with an empty queue, that node starts forwarding
      it at once (cut-through); otherwise the frame is stored there once
      it has fully arrived, using ``switch_memory_bits`` of that node's
      memory until it has left (a full memory drops it).

    Parameters
    ----------
    rate_bps : float
    sync_bits, nrt_bits : int
        TrueTime's ``Synchronization length`` and ``NRT length``.
    irt_schedule : sequence of mappings
        Rows ``{port, src, dst, start_s, transmission_s}``.
    links : sequence of [node, node]
        The node connection graph (undirected), at most four links a node.
    switch_memory_bits : float
        Each node's memory for stored frames (TrueTime's total switch
        memory over the number of nodes).
    min_frame_bits : int
    """

    def __init__(self, sim: Simulation, name: str, rate_bps: float, nrt_bits: int,
                 links: Sequence[Sequence[str]] = (), sync_bits: int = 0,
                 irt_schedule: Sequence[Mapping[str, Any]] = (),
                 switch_memory_bits: float = math.inf, min_frame_bits: int = 0,
                 loss: LossModel | Mapping[str, Any] | None = None,
                 pre_delay_s: NodeDelays = 0.0, post_delay_s: NodeDelays = 0.0) -> None:
        self.phy = FramePhy(name, float(rate_bps), 0, min_frame_bits)
        # a plain FramePhy times by size alone: its memo is indexed directly
        self._by_size: dict[int, tuple[int, float]] = self.phy.by_size  # type: ignore[assignment]
        for field_, value in (("sync_bits", sync_bits), ("nrt_bits", nrt_bits),
                              ("switch_memory_bits", switch_memory_bits)):
            if not value >= 0:
                raise ConfigurationError(f"network {name!r}: {field_} must be >= 0, got {value}")
        super().__init__(sim, name, loss, pre_delay_s, post_delay_s)
        self.rate_bps = self.phy.rate_bps
        self.irt = [irt_slot(name, i, row) for i, row in enumerate(irt_schedule)]
        self.sync_s = sync_bits / self.rate_bps
        self.irt_s = max((r.start_s + r.transmission_s for r in self.irt), default=0.0)
        self.nrt_start_s = self.sync_s + self.irt_s
        # (start, end) of the NRT interval nrt_start last answered in
        self._nrt_window = (math.inf, -math.inf)
        # _try reuses that answer itself only where nrt_start is this class's own
        self._own_nrt_start = type(self).nrt_start is ProfinetIO.nrt_start
        self.cycle_s = self.nrt_start_s + nrt_bits / self.rate_bps
        if self.cycle_s <= 0:
            raise ConfigurationError(f"network {name!r}: the cycle must be longer than 0")
        self.address_s = ADDRESS_BITS / self.rate_bps
        self.links = [tuple(pair) for pair in links]
        self._next_hop = self._routes()
        self._out: dict[tuple[str, str], _Link] = {}
        self._link_to: dict[str, dict[str, _Link]] = {}     # node -> destination -> link
        self._longest_s = self.cycle_s - self.nrt_start_s + _EPS_S   # what fits an NRT interval
        self._memory_free = {n: float(switch_memory_bits) for n in self._next_hop}
        self._irt_rows = {(r.src, r.dst, r.port): _IrtState() for r in self.irt}
        self._order = 0
        self._cut: set[tuple[str, int]] = set()     # (node, frame) cutting through node
        self._held: set[tuple[str, int]] = set()    # (node, frame) stored in node's memory
        self._hop_done_event = self._hop_done   # bound once: not a bound method a hop

    # -- topology -----------------------------------------------------------------------------
    def _routes(self) -> dict[str, dict[str, str]]:
        neighbours: dict[str, list[str]] = {}
        for pair in self.links:
            if len(pair) != 2 or pair[0] == pair[1]:
                raise ConfigurationError(f"network {self.name!r}: a link joins two nodes, "
                                         f"got {list(pair)}")
            for a, b in (pair, pair[::-1]):
                neighbours.setdefault(a, []).append(b)
        for node, near in neighbours.items():
            if len(near) > MAX_PORTS:
                raise ConfigurationError(f"network {self.name!r}: node {node!r} has "
                                         f"{len(near)} links, at most {MAX_PORTS} ports")
        hops: dict[str, dict[str, str]] = {}
        for src in neighbours:          # breadth first: the first hop of a shortest path
            first = {b: b for b in neighbours[src]}
            frontier = list(neighbours[src])
            while frontier:
                nxt = []
                for node in frontier:
                    for b in neighbours[node]:
                        if b != src and b not in first:
                            first[b] = first[node]
                            nxt.append(b)
                frontier = nxt
            hops[src] = first
        return hops

    def node_names(self) -> dict[str, Sequence[str]]:
        # (each name at its own place in the file: links' pairs, the rows' ends)
        return {**super().node_names(),
                "links": {(i, j): n for i, pair in enumerate(self.links)
                          for j, n in enumerate(pair)},
                "irt_schedule": {(i, end): getattr(r, end) for i, r in enumerate(self.irt)
                                 for end in ("src", "dst")}}

    def built_problems(self) -> list[tuple[tuple, str]]:
        """IRT rows whose receiver has no mailbox of the row's port once the
        setup is built: no packet would take the row (a misspelt port)."""
        problems = []
        for i, row in enumerate(self.irt):
            node = self.sim.components.get(row.dst)
            if isinstance(node, Node) and row.port not in node.mailboxes:
                problems.append((("irt_schedule", i, "port"),
                                 f"node {row.dst!r} has no mailbox {row.port!r}, so no "
                                 f"packet takes this row; its mailboxes: "
                                 f"{', '.join(sorted(node.mailboxes)) or '(none)'}"))
        return problems

    # -- sending ------------------------------------------------------------------------------
    def transmit(self, packet: Packet) -> None:
        if self._irt_rows:
            row = self._irt_rows.get((packet.src, packet.dst, packet.port))
            if row is not None:
                row.fresh.append(packet)
                if row.last is None:
                    self._schedule_irt(packet)
                return
        if packet.dst != BROADCAST:
            self._enqueue(packet.src, packet)
            return
        for r in self.broadcast_receivers(packet):      # a copy for every receiver
            self._enqueue(packet.src, replace(packet, dst=r))

    # -- IRT ----------------------------------------------------------------------------------
    def _schedule_irt(self, packet: Packet) -> None:
        row = next(r for r in self.irt if (r.src, r.dst, r.port)
                   == (packet.src, packet.dst, packet.port))
        offset = self.sync_s + row.start_s
        cycle = math.ceil((self.sim.now - offset) / self.cycle_s - 1e-9)
        self.sim.call_at(cycle * self.cycle_s + offset, _MEDIUM, self._irt_send, row, cycle)

    def _irt_send(self, row: IrtSlot, cycle: int) -> None:
        state = self._irt_rows[(row.src, row.dst, row.port)]
        if state.fresh:
            state.last = state.fresh.popleft()
        packet = state.last
        if self.sim.trace.enabled:
            self.sim.record("tx_start", self._source, seq=packet.seq, src=row.src,
                            duration_s=row.transmission_s)
        # times from the row's place in cycle ``cycle`` (the cycle's clock), not
        # from now: cycles off the nanosecond grid would add its rounding every cycle
        at = cycle * self.cycle_s + self.sync_s + row.start_s
        # a copy each cycle: a mailbox may keep the frames it was handed
        self.sim.call_at(max(at + row.transmission_s, self.sim.now), _DELIVER, self._arrive,
                         replace(packet))
        self.sim.call_at(at + self.cycle_s, _MEDIUM, self._irt_send, row, cycle + 1)

    # -- NRT ----------------------------------------------------------------------------------
    def _link(self, node: str, dst: str) -> _Link:
        """``node``'s output towards the next hop to ``dst`` (kept per destination)."""
        links = self._link_to.get(node)
        if links is None:
            links = self._link_to[node] = {}
        link = links.get(dst)
        if link is None:
            try:
                hop = self._next_hop[node][dst]
            except KeyError:
                raise NetworkError(self.name, ("links",), f"no path from {node!r} to "
                                   f"{dst!r} over its links") from None
            link = self._out.get((node, hop))
            if link is None:
                link = self._out[(node, hop)] = _Link(hop=hop)
            links[dst] = link
        return link

    def _enqueue(self, node: str, packet: Packet) -> None:
        links = self._link_to.get(node)     # (_link's look-up, inline: once a hop)
        link = links.get(packet.dst) if links is not None else None
        if link is None:
            link = self._link(node, packet.dst)
        self._order += 1
        # smallest (priority, arrival) first
        link.queue.push((packet.priority, self._order, packet))
        # (_try's first test, here: a link that is sending or waits takes the
        # frame at its next try, and a saturating sender's frames find it so)
        if not link.pending and link.free_s <= self.sim.now + HALF_NS_S:
            self._try(node, link)

    def nrt_start(self, earliest_s: float, duration_s: float) -> float:
        """The earliest time >= ``earliest_s`` in an NRT interval at which a
        frame of ``duration_s`` ends before its cycle does."""
        if duration_s > self._longest_s:
            raise NetworkError(self.name, ("nrt_bits",), f"a {duration_s * 1e6:.3f} us "
                               "frame never fits the NRT interval")
        if self._nrt_window[0] <= earliest_s and \
                earliest_s + duration_s <= self._nrt_window[1] + _EPS_S:
            return earliest_s       # inside the NRT interval of the last answer, and fits
        cycle = math.floor(earliest_s / self.cycle_s + 1e-12)
        while True:
            start = max(earliest_s, cycle * self.cycle_s + self.nrt_start_s)
            if start + duration_s <= (cycle + 1) * self.cycle_s + _EPS_S:
                self._nrt_window = (cycle * self.cycle_s + self.nrt_start_s,
                                    (cycle + 1) * self.cycle_s)
                return start
            cycle += 1

    def _try(self, node: str, link: _Link, earliest: float | None = None) -> None:
        # Times on the cycle's clock: a frame follows the link's last one from its
        # exact end, and a retry starts at its exact time, when the grid runs them
        # within half a ns (HALF_NS_S). Timed from the grid's now instead, frames
        # drifted off the NRT interval (one that fills it was pushed to the next
        # cycle), and a retry the grid ran just before its time scheduled itself
        # at that same instant again, for ever.
        now = self.sim.now
        free_s = link.free_s
        if link.pending or not link.queue.size or free_s > now + HALF_NS_S:
            return
        if earliest is None:
            earliest = free_s if free_s > now - HALF_NS_S else now
        packet = link.queue.first[2]      # type: ignore[index]
        duration = self._by_size[packet.size_bits][1]
        window = self._nrt_window       # (nrt_start's first answer, inline: once a hop)
        if self._own_nrt_start and window[0] <= earliest and \
                earliest + duration <= window[1] + _EPS_S:
            start = earliest
        else:
            start = self.nrt_start(earliest, duration)
        sim = self.sim
        if start > now + HALF_NS_S:     # a later instant (after this one on the grid)
            link.pending, link.retry_s = True, start
            sim.call_at(start, _MEDIUM, self._retry, node, link)
            return
        link.queue.pop()
        link.free_s = start + duration
        hop = link.hop
        if sim.trace.enabled:
            sim.record("tx_start", self._source, seq=packet.seq, src=node, duration_s=duration)
        # push_at: call_at without its checks, which an end within half a ns of now
        # plus a PHY's airtime (finite, >= 0) passes
        sim.push_at(start + duration, _MEDIUM, self._hop_done_event, (node, hop, packet, link))
        if hop != packet.dst and self.address_s < duration:
            # (a frame no longer than its address is whole when its address is read:
            # stored and forwarded by _hop_done, not also cut through, which handled
            # it twice: dropped for want of memory, then delivered)
            sim.push_at(start + self.address_s, _MEDIUM, self._address, (hop, packet))

    def _retry(self, node: str, link: _Link) -> None:
        link.pending = False
        self._try(node, link, link.retry_s)

    def _address(self, node: str, packet: Packet) -> None:
        """The destination bits have reached ``node``: cut through if it is free."""
        link = self._link(node, packet.dst)
        if not link.queue.size and link.free_s <= self.sim.now + HALF_NS_S and not link.pending:
            self._cut.add((node, id(packet)))
            self._enqueue(node, packet)

    def _hop_done(self, node: str, hop: str, packet: Packet, link: _Link) -> None:
        if self._held:          # (no call a hop while no node stores a frame)
            self._release(node, packet)
        self._try(node, link)
        if hop == packet.dst:           # (_arrive, inline: once a frame)
            if self.loss is not None and self.is_lost(packet):
                self.drop(packet, "loss")
            else:
                self.deliver(packet)
        elif (hop, id(packet)) in self._cut:
            self._cut.discard((hop, id(packet)))   # it is already on its way from ``hop``
        elif self._memory_free[hop] >= self.phy.frame_bits(packet):
            self._memory_free[hop] -= self.phy.frame_bits(packet)
            self._held.add((hop, id(packet)))
            self._enqueue(hop, packet)
        else:
            self.drop(packet, "switch_overflow")

    def _release(self, node: str, packet: Packet) -> None:
        if (node, id(packet)) in self._held:
            self._held.discard((node, id(packet)))
            self._memory_free[node] += self.phy.frame_bits(packet)

    def _arrive(self, packet: Packet) -> None:
        if self.loss is not None and self.is_lost(packet):
            self.drop(packet, "loss")
        else:
            self.deliver(packet)
