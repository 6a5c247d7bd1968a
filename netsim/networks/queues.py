"""A MAC's transmit queue ordered by priority, then by arrival: what CAN's
arbitration, FlexRay's dynamic segment and PROFINET's links take from.

A heap of ``(priority, order, ...)`` entries gives the same order, but a
saturated sender's long queue makes every pop a walk down the heap (about
half a microsecond at 8,000 frames); here a pop is a deque's and a small
heap of the priorities that have frames (a handful of integers).
"""
from __future__ import annotations

from collections import deque
from heapq import heappop, heappush
from typing import Any


class PriorityFifo:
    """Entries (tuples) smallest ``(entry[0], entry[1])`` first: the
    priority, then an order that a MAC counts up (a sequence number, an
    arrival count).

    Contract:

    1. :meth:`push` takes an entry; :meth:`head` is the smallest, and
       :meth:`pop` removes and returns it: the order of ``heapq`` on the
       same entries (their first two items are never equal in both);
    2. a push whose order is the largest of its priority so far (the usual
       case: orders count up) costs an append; an earlier one is put in
       its place by a scan from the back;
    3. :attr:`size` (and ``len``, and truth) is the number of entries, and
       :attr:`first` the smallest entry (None when empty, and :meth:`head`
       otherwise): attributes, which a MAC reads once a frame without a call.
    """

    __slots__ = ("_by_priority", "_priorities", "size", "first")

    def __init__(self) -> None:
        self._by_priority: dict[Any, deque[tuple]] = {}
        self._priorities: list[Any] = []     # a heap: the priorities that have entries
        self.size = 0
        self.first: tuple | None = None

    def push(self, entry: tuple) -> None:
        """Queue ``entry`` (item 2)."""
        self.size += 1
        queue = self._by_priority.get(entry[0])
        if queue and queue[-1][1] < entry[1]:     # the usual case first
            queue.append(entry)         # (behind another: not the first)
            return
        if not queue:
            if queue is None:
                queue = self._by_priority[entry[0]] = deque()
            heappush(self._priorities, entry[0])
            queue.append(entry)
        else:   # (an order below the last one's: a frame that waited in a pre-delay)
            at = len(queue)
            while at and queue[at - 1][1] > entry[1]:
                at -= 1
            queue.insert(at, entry)
        self.first = self._by_priority[self._priorities[0]][0]

    def head(self) -> tuple:
        """The smallest entry (the queue is not empty): :attr:`first`."""
        return self.first      # type: ignore[return-value]

    def pop(self) -> tuple:
        """Remove and return the smallest entry (the queue is not empty)."""
        queue = self._by_priority[self._priorities[0]]
        entry = queue.popleft()
        self.size -= 1
        if queue:
            self.first = queue[0]
        else:
            heappop(self._priorities)
            self.first = self._by_priority[self._priorities[0]][0] if self._priorities else None
        return entry

    def __len__(self) -> int:
        return self.size
