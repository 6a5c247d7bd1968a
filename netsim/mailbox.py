"""Mailboxes: bounded FIFO buffers on a node, fed by local tasks or networks.

A network port of a node is simply a mailbox that packets are delivered into.
A mailbox can release event-triggered tasks when something is posted.
"""
from __future__ import annotations

from collections import deque
from typing import TYPE_CHECKING, Any

from .blocks import Measurement
from .packets import Packet

if TYPE_CHECKING:
    from .kernel import Simulation
    from .tasks import Task


class Mailbox:
    """A FIFO buffer of at most ``capacity`` items (the oldest is dropped).

    Parameters
    ----------
    sim : Simulation
    source : str
        ``node/mailbox``, used in trace records.
    capacity : int
        Items kept; 1 (default) makes it a register holding the newest item.
    drop_stale : bool
        Reject a :class:`Packet` sent earlier than one already accepted from
        the same source node (out-of-order arrivals are recorded as ``stale``).

    Every accepted :class:`~netsim.blocks.Measurement` is traced as ``meas``
    under its sensor's name, with its sample, send and arrival times.
    """

    def __init__(self, sim: "Simulation", source: str, capacity: int = 1,
                 drop_stale: bool = False) -> None:
        if capacity < 1:
            raise ValueError(f"mailbox capacity must be >= 1, got {capacity}")
        self.sim = sim
        self.source = source
        self.capacity = capacity
        self.drop_stale = drop_stale
        self._items: deque[Any] = deque()
        self._subscribers: list["Task"] = []
        self._newest_sent_s: dict[str, float] = {}
        self.latest: Any = None
        self.accepted = 0
        self.rejected_stale = 0

    def subscribe(self, task: "Task") -> None:
        """Release ``task`` (with the item as ``job.message``) on every post."""
        self._subscribers.append(task)

    def post(self, item: Any) -> bool:
        """Put ``item``; returns False if it was rejected as stale."""
        if self.drop_stale and isinstance(item, Packet):
            newest = self._newest_sent_s.get(item.src)
            if newest is not None and item.send_time_s < newest:
                self.rejected_stale += 1
                self.sim.record("stale", self.source, seq=item.seq, src=item.src,
                                sent_s=item.send_time_s, newest_sent_s=newest)
                return False
            self._newest_sent_s[item.src] = item.send_time_s
        items = self._items
        if len(items) >= self.capacity:
            dropped = items.popleft()
            if self.capacity > 1:
                self.sim.record("overflow", self.source,
                                seq=getattr(dropped, "seq", None))
        items.append(item)
        self.latest = item
        self.accepted += 1
        payload = item.payload if isinstance(item, Packet) else item
        if isinstance(payload, Measurement):
            # one record per received measurement, on the sensor's topic, with the
            # three instants a delay study needs: sampled, sent, arrived
            sent = item.send_time_s if isinstance(item, Packet) else payload.sample_time_s
            now = self.sim.env._now
            self.sim.record("meas", payload.sensor, index=payload.index, y=payload.value,
                            sample_s=payload.sample_time_s, sent_s=sent, arrival_s=now,
                            age_s=now - payload.sample_time_s, receiver=self.source)
        for task in self._subscribers:
            task.release(item)
        return True

    def fetch(self) -> Any:
        """Remove and return the oldest item, or None if empty."""
        return self._items.popleft() if self._items else None

    def __len__(self) -> int:
        return len(self._items)
