"""Counting semaphores (``ttCreateSemaphore``, ``ttTake``, ``ttGive``).

:meth:`Semaphore.take` decrements the count and makes the job wait while it
is negative; :meth:`Semaphore.give` increments it (up to ``max_value``, a
give at the maximum does nothing) and wakes the first waiter. Waiters queue
first come, first served; there is no owner and no priority inheritance
(use a :class:`~netsim.core.monitors.Monitor` for mutual exclusion). ``give``
may be called from anywhere, interrupt handlers included.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

from ..errors import ConfigurationError
from .waiting import WaitQueue

if TYPE_CHECKING:
    from .jobs import Job
    from .node import Node

__all__ = ["Semaphore"]


class Semaphore(WaitQueue):
    """A counting semaphore of a node.

    Parameters
    ----------
    node : Node
    name : str
    value : int
        Initial count.
    max_value : int, optional
        Largest count (1: a binary semaphore); unbounded by default.
    """

    def __init__(self, node: "Node", name: str, value: int = 0,
                 max_value: int | None = None) -> None:
        if max_value is not None and value > max_value:
            raise ConfigurationError(f"semaphore {name!r}: value {value} above max {max_value}")
        super().__init__(f"{node.name}/{name}")
        self.node = node
        self.value = int(value)
        self.max_value = max_value

    def take(self, job: "Job") -> bool:
        """Take the semaphore or wait (``ttTake``); returns whether it was taken now."""
        self.value -= 1
        if self.value < 0:
            self._wait(job)
            return False
        return True

    def give(self) -> None:
        """Give the semaphore (``ttGive``): the first waiter, if any, goes on."""
        if self.max_value is not None and self.value >= self.max_value:
            return
        self.value += 1
        if self.value <= 0:
            job = self._pop()
            if job is not None:
                job.node.wake(job)

    def cancel(self, job: "Job") -> None:
        if job in self._waiting:
            self.value += 1      # a killed waiter no longer counts
        super().cancel(job)
