"""Round robin (token bus), as TrueTime models it."""
from __future__ import annotations

import math
from collections import deque
from typing import Any, Mapping, Sequence

from ..core.kernel import Phase, Simulation
from ..core.messages import Packet
from ..errors import ConfigurationError, NetworkError
from .base import NodeDelays, network_registry
from .loss import LossModel
from .shared import SharedMedium

# a module constant: Phase.X goes through EnumType's attribute hook at every use
_MEDIUM = Phase.MEDIUM


def member_queues(network: str, nodes: Sequence[str], what: str) -> dict[str, deque[Packet]]:
    """One FIFO per member node, in order; the list must be non-empty, without repeats."""
    if not nodes or len(set(nodes)) != len(nodes):
        raise ConfigurationError(f"network {network!r}: {what} must list each node once, "
                                 f"got {list(nodes)}")
    return {n: deque() for n in nodes}


def not_a_member(network: str, queues: dict[str, deque[Packet]],
                 packet: Packet) -> NetworkError:
    """The error of a packet whose sender has no FIFO in ``queues`` (no member
    of ``nodes``)."""
    return NetworkError(network, ("nodes",), f"node {packet.src!r} is not one of its "
                        f"nodes {list(queues)}")


@network_registry.register("round_robin")
class RoundRobinBus(SharedMedium):
    """Round robin: the nodes take turns, in the order of ``nodes``, to send
    one frame each; the token starts at the first node at time 0. After a
    frame, and after a turn with nothing to send, the medium is idle for
    ``min_frame_bits / rate_bps`` (passing the token).

    Idle turns are not simulated one by one: the next turn of a node with a
    frame is computed from the cycle, so an idle bus costs no events.
    """

    def __init__(self, sim: Simulation, name: str, rate_bps: float, nodes: Sequence[str],
                 min_frame_bits: int = 0, overhead_bits: int = 0,
                 loss: LossModel | Mapping[str, Any] | None = None,
                 pre_delay_s: NodeDelays = 0.0, post_delay_s: NodeDelays = 0.0) -> None:
        super().__init__(sim, name, rate_bps, overhead_bits, min_frame_bits, 0.0, loss,
                         pre_delay_s, post_delay_s)
        self.nodes = tuple(nodes)
        self._queues = member_queues(name, self.nodes, "nodes")
        self._ring = [self._queues[n] for n in self.nodes]     # the FIFOs in turn order
        self.token_s = self.min_frame_bits / self.rate_bps
        self._turn_s = 0.0       # the token reaches nodes[_turn_i] at _turn_s
        self._turn_i = 0
        self._sending = False
        self._token = 0
        self._planned: tuple[float, int] | None = None    # the pending turn's (time, node)

    def node_names(self) -> dict[str, Sequence[str]]:
        return {**super().node_names(), "nodes": self.nodes}

    def transmit(self, packet: Packet) -> None:
        queue = self._queues.get(packet.src)
        if queue is None:
            raise not_a_member(self.name, self._queues, packet)
        queue.append(packet)
        # a sender that already had a frame was in the pending turn's plan
        if not self._sending and len(queue) == 1:
            self._schedule_turn()

    def turn_time_s(self, index: int, earliest_s: float) -> float:
        """When the token next reaches ``nodes[index]``, at or after ``earliest_s``,
        if no frame is sent meanwhile."""
        n = len(self.nodes)
        k0 = (index - self._turn_i) % n
        if self.token_s == 0.0:
            return max(self._turn_s, earliest_s)
        t = self._turn_s + k0 * self.token_s
        cycle_s = n * self.token_s
        if t < earliest_s - 1e-12:
            t += math.ceil((earliest_s - t) / cycle_s - 1e-9) * cycle_s
        return t

    def _schedule_turn(self) -> None:
        """Schedule the next turn of a node with a frame (unless it is the
        pending one)."""
        now = self.sim.now
        n = len(self.nodes)
        ring = self._ring
        if self._turn_s >= now:
            # the token is not yet past anyone: the turns come in ring order, so
            # the next sender is the first in ring order with a frame
            i0 = self._turn_i
            for k in range(n):
                index = (i0 + k) % n
                if ring[index]:
                    time_s = self._turn_s + k * self.token_s
                    break
            else:
                return
        else:
            best = None
            for i, queue in enumerate(ring):
                if queue:
                    key = (self.turn_time_s(i, now), (i - self._turn_i) % n)
                    if best is None or key < best[0]:
                        best = (key, i)
            if best is None:
                return
            time_s, index = best[0][0], best[1]
        if self._planned == (time_s, index):
            return              # the pending turn stays
        self._planned = (time_s, index)
        self._token += 1
        # (a turn's time is finite and not before now, push_at clamps a rounding
        # below it: call_at's checks, and a call, spared once a frame)
        self.sim.push_at(time_s, _MEDIUM, self._turn, (self._token, index))

    def _turn(self, token: int, index: int) -> None:
        if token != self._token or self._sending:
            return
        self._planned = None
        packet = self._ring[index].popleft()
        self._sending = True
        self._turn_i = index
        self.start_frame(packet)

    def medium_free(self) -> None:
        self._sending = False
        self._turn_s = self.sim.now + self.token_s
        self._turn_i = (self._turn_i + 1) % len(self.nodes)
        self._schedule_turn()
