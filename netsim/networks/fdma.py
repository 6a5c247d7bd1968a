"""FDMA: every sender has its own band, a share of the data rate (TrueTime's FDMA)."""
from __future__ import annotations

import math
from typing import Any, Mapping, Sequence

from ..core.messages import Packet
from ..core.kernel import Simulation
from ..errors import ConfigurationError
from .base import NodeDelays, network_registry
from .loss import LossModel
from .round_robin import member_queues, not_a_member
from .shared import SharedMedium


@network_registry.register("fdma")
class FDMABus(SharedMedium):
    """FDMA: ``nodes[i]`` sends at ``shares[i] * rate_bps`` in a band of its
    own, so senders never collide; each sender's frames leave first in, first
    out, taking ``max(min_frame_bits, size + overhead_bits) / (share * rate)``.

    Parameters
    ----------
    nodes : sequence of str
        The senders.
    shares : sequence of float
        Their bandwidth shares, each in (0, 1], summing to at most 1.
    """

    def __init__(self, sim: Simulation, name: str, rate_bps: float, nodes: Sequence[str],
                 shares: Sequence[float], min_frame_bits: int = 0, overhead_bits: int = 0,
                 loss: LossModel | Mapping[str, Any] | None = None,
                 pre_delay_s: NodeDelays = 0.0, post_delay_s: NodeDelays = 0.0) -> None:
        if len(shares) != len(nodes) or not all(0 < s <= 1 for s in shares) \
                or not math.fsum(shares) <= 1 + 1e-9:
            raise ConfigurationError(f"network {name!r}: shares must be one per node, each in "
                                     f"(0, 1], summing to at most 1; got {list(shares)}")
        super().__init__(sim, name, rate_bps, overhead_bits, min_frame_bits, 0.0, loss,
                         pre_delay_s, post_delay_s)
        self.nodes = tuple(nodes)
        self.shares = dict(zip(self.nodes, (float(s) for s in shares)))
        self._queues = member_queues(name, self.nodes, "nodes")
        self._sending: set[str] = set()
        self._band_bps = {n: share * self.rate_bps for n, share in self.shares.items()}

    def node_names(self) -> dict[str, Sequence[str]]:
        return {**super().node_names(), "nodes": self.nodes}

    def frame_time_s(self, packet: Packet) -> float:
        """The frame's bits at its sender's share of the rate."""
        by_size = self._by_size
        bits = (by_size[packet.size_bits] if by_size is not None
                else self.phy.timing(packet))[0]
        return bits / self._band_bps[packet.src]

    def transmit(self, packet: Packet) -> None:
        queue = self._queues.get(packet.src)
        if queue is None:
            raise not_a_member(self.name, self._queues, packet)
        queue.append(packet)
        if packet.src not in self._sending:     # (else its frame's end starts the next)
            self._start(packet.src)

    def _start(self, node: str) -> None:
        # (sending again: a frame's end delivers first, and a send that delivery
        # causes may have started the node's next frame already)
        if node not in self._sending and self._queues[node]:
            packet = self._queues[node].popleft()
            self._sending.add(node)
            by_size = self._by_size     # (frame_time_s, inline: once a frame)
            bits = (by_size[packet.size_bits] if by_size is not None
                    else self.phy.timing(packet))[0]
            self.start_frame(packet, bits / self._band_bps[node])

    def end_frame(self, packet: Packet) -> None:
        self._sending.discard(packet.src)
        SharedMedium.end_frame(self, packet)     # (super() would build an object a frame)
        self._start(packet.src)
