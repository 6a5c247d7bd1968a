"""Mailboxes: where data arrives on a node, from local tasks or from networks.

A network port of a node is a mailbox that packets are delivered into. What a
mailbox keeps, and so what a reader gets, is chosen by its class:

- :class:`Register` holds the newest item (a sample-and-hold variable, the
  default): reading it does not consume it.
- :class:`Fifo` queues up to ``capacity`` items in arrival order; a reader
  takes them out. When a plain :meth:`~Mailbox.post` (a network delivery)
  finds it full the oldest is dropped (traced ``overflow``); tasks have
  TrueTime's mailbox primitives besides: :meth:`Fifo.try_post` fails on a
  full FIFO (``ttTryPost``), :meth:`Fifo.post_wait` blocks the posting job
  until there is room (``ttPost``), :meth:`Fifo.fetch_wait` blocks the
  fetching job until there is an item (``ttFetch``, read with
  :meth:`Fifo.retrieve`, ``ttRetrieve``) and :meth:`Fifo.fetch` does not
  (``ttTryFetch``). Blocked posters and fetchers queue first come, first
  served (:mod:`.waiting`).

Either can reject stale packets (sent earlier than one already accepted from
the same node) and release event-triggered tasks on every accepted post.
"""
from __future__ import annotations

from collections import deque
from typing import TYPE_CHECKING, Any, ClassVar

from ..errors import ConfigurationError
from .messages import Measurement, Packet
from .waiting import WaitQueue

if TYPE_CHECKING:
    from .jobs import Job
    from .kernel import Simulation
    from .tasks import Task


class Mailbox:
    """Base of the mailbox kinds.

    Contract of a subclass:

    1. ``_keep(item)`` stores an accepted item (and may drop an older one);
    2. ``take()`` returns what a reader gets now, as a tuple in arrival order,
       and says in its docstring whether reading consumes it;
    3. ``__len__`` is the number of items kept.

    The base does the rest, identically for every kind: stale rejection,
    counters, the ``meas`` trace record of every accepted
    :class:`~netsim.core.messages.Measurement` (under its sensor's name, with
    its sample, send and arrival times) and the release of subscribed tasks.

    Parameters
    ----------
    sim : Simulation
    source : str
        ``node/mailbox``, used in trace records.
    drop_stale : bool
        Reject a :class:`Packet` sent earlier than one already accepted from
        the same source node (out-of-order arrivals are recorded as ``stale``).
    """

    #: Registry-style name of the kind, for messages.
    kind: ClassVar[str] = "mailbox"

    def __init__(self, sim: "Simulation", source: str, drop_stale: bool = False) -> None:
        self.sim = sim
        self.source = source
        self.drop_stale = drop_stale
        self._subscribers: list["Task"] = []
        self._newest_sent_s: dict[str, float] = {}
        self.accepted = 0
        #: The stale packets rejected, by the network that carried them.
        self.stale_by_network: dict[str, int] = {}

    @property
    def rejected_stale(self) -> int:
        """Stale packets rejected, from every network."""
        return sum(self.stale_by_network.values())

    def subscribe(self, task: "Task") -> None:
        """Release ``task`` (with the item as ``job.message``) on every accepted post."""
        self._subscribers.append(task)

    def post(self, item: Any) -> bool:
        """Put ``item``; returns False if it was rejected as stale."""
        if self.drop_stale and isinstance(item, Packet):
            newest = self._newest_sent_s.get(item.src)
            if newest is not None and item.send_time_s < newest:
                by = self.stale_by_network
                by[item.network] = by.get(item.network, 0) + 1
                self.sim.record("stale", self.source, seq=item.seq, src=item.src,
                                network=item.network, sent_s=item.send_time_s,
                                newest_sent_s=newest)
                return False
            self._newest_sent_s[item.src] = item.send_time_s
        self._keep(item)
        self.accepted += 1
        if (sim := self.sim).trace.enabled and isinstance(
                payload := item.payload if isinstance(item, Packet) else item, Measurement):
            # one record per received measurement, on the sensor's topic, with the
            # three instants a delay study needs: sampled, sent, arrived (the trace
            # first: with it off, as under a benchmark's load, two checks fewer)
            sent = item.send_time_s if isinstance(item, Packet) else payload.sample_time_s
            now = sim.now
            sim.trace.record(now, "meas", payload.sensor, {
                "index": payload.index, "y": payload.value,
                "sample_s": payload.sample_time_s, "sent_s": sent, "arrival_s": now,
                "age_s": now - payload.sample_time_s, "receiver": self.source})
        if self._subscribers:       # (most have none: no iterator then)
            for task in self._subscribers:
                task.release(item)
        return True

    def _keep(self, item: Any) -> None:
        raise NotImplementedError

    def take(self) -> tuple[Any, ...]:
        """What a reader gets now (see the subclass)."""
        raise NotImplementedError

    def __len__(self) -> int:
        raise NotImplementedError


class Register(Mailbox):
    """Holds the newest accepted item (``latest``); reading does not consume it."""

    kind = "register"

    def __init__(self, sim: "Simulation", source: str, drop_stale: bool = False) -> None:
        super().__init__(sim, source, drop_stale)
        self.latest: Any = None

    def _keep(self, item: Any) -> None:
        self.latest = item

    def take(self) -> tuple[Any, ...]:
        """``(newest,)``, or ``()`` before anything arrived; not consumed."""
        return () if self.latest is None else (self.latest,)

    def __len__(self) -> int:
        return 0 if self.latest is None else 1


class Fifo(Mailbox):
    """A queue of at most ``capacity`` items in arrival order; the oldest is
    dropped (traced ``overflow``) when a plain post finds it full, and the
    blocking and failing posts and fetches of the module docstring wait or
    refuse instead."""

    kind = "fifo"

    def __init__(self, sim: "Simulation", source: str, drop_stale: bool = False,
                 capacity: int = 64) -> None:
        if capacity < 1:
            raise ConfigurationError(f"{source}: FIFO capacity must be >= 1, got {capacity}")
        super().__init__(sim, source, drop_stale)
        self.capacity = capacity
        self._items: deque[Any] = deque()
        self._fetchers = WaitQueue(f"{source}:fetch")
        self._posters = WaitQueue(f"{source}:post")
        self._posting: dict["Job", Any] = {}     # job -> the item it waits to post
        self.refused = 0

    def _keep(self, item: Any) -> None:
        fetcher = self._fetchers._pop() if self._fetchers._waiting else None
        if fetcher is not None:
            # a job blocked in fetch_wait gets the item straight away
            fetcher.fetched = item
            fetcher.node.wake(fetcher)
            return
        items = self._items
        if len(items) >= self.capacity:
            dropped = items.popleft()
            self.sim.record("overflow", self.source, seq=getattr(dropped, "seq", None))
        items.append(item)

    def full(self) -> bool:
        """Whether a post now would find no room (and no waiting fetcher)."""
        return len(self._items) >= self.capacity and not self._fetchers._waiting

    def try_post(self, item: Any) -> bool:
        """Post ``item`` if there is room (``ttTryPost``); a full FIFO refuses
        it (traced ``post_refused``) and nothing is dropped."""
        if self.full():
            self.refused += 1
            self.sim.record("post_refused", self.source, seq=getattr(item, "seq", None))
            return False
        return self.post(item)

    def post_wait(self, job: "Job", item: Any) -> bool:
        """Post ``item``, or make ``job`` wait until there is room (``ttPost``);
        returns whether it was posted now."""
        if not self.full():
            self.post(item)
            return True
        self._posters._wait(job)
        self._posting[job] = item
        return False

    def fetch_wait(self, job: "Job") -> Any:
        """Take the oldest item, or make ``job`` wait for one (``ttFetch``).
        Either way :meth:`retrieve` then reads it; returns it, or None while waiting."""
        if self._items:
            job.fetched = self._items.popleft()
            self._admit_poster()
            return job.fetched
        self._fetchers._wait(job)
        return None

    @staticmethod
    def retrieve(job: "Job") -> Any:
        """What ``job``'s last :meth:`fetch_wait` got (``ttRetrieve``)."""
        return job.fetched

    def cancel(self, job: "Job") -> None:
        """Forget ``job`` (killed while blocked here)."""
        self._fetchers.cancel(job)
        self._posters.cancel(job)
        self._posting.pop(job, None)

    def _admit_poster(self) -> None:
        while not self.full():
            poster = self._posters._pop()
            if poster is None:
                return
            self.post(self._posting.pop(poster))
            poster.node.wake(poster)

    def fetch(self) -> Any:
        """Remove and return the oldest item, or None if empty (``ttTryFetch``)."""
        if not self._items:
            return None
        item = self._items.popleft()
        self._admit_poster()
        return item

    def take(self) -> tuple[Any, ...]:
        """Every item kept, oldest first; they are removed."""
        items = tuple(self._items)
        self._items.clear()
        self._admit_poster()
        return items

    def __len__(self) -> int:
        return len(self._items)
