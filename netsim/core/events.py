"""Events: condition variables, free or tied to a monitor (``ttCreateEvent``,
``ttWait``, ``ttNotify``, ``ttNotifyAll``).

A job that calls :meth:`Event.wait` from its segment code waits until the
event is notified; a notification with no one waiting is lost (events do not
count). Waiters are woken in priority order. With a monitor, ``wait`` must
be called inside it: the job leaves the monitor while it waits, and when
notified it queues for the monitor again (or takes it, if free) before it
goes on; ``notify`` is then called inside the monitor too. A free event may
be notified from anywhere, an interrupt handler included (TrueTime's
"message arrived" pattern).
"""
from __future__ import annotations

from typing import TYPE_CHECKING

from ..errors import SimulationError
from .waiting import WaitQueue

if TYPE_CHECKING:
    from .jobs import Job
    from .monitors import Monitor
    from .node import Node

__all__ = ["Event"]


class Event(WaitQueue):
    """An event of a node.

    Parameters
    ----------
    node : Node
    name : str
    monitor : Monitor, optional
        The monitor it belongs to; None for a free event.
    """

    by_priority = True

    def __init__(self, node: "Node", name: str, monitor: "Monitor | None" = None) -> None:
        super().__init__(f"{node.name}/{name}")
        self.node = node
        self.name = name
        self.monitor = monitor

    def wait(self, job: "Job") -> None:
        """Wait for a notification (``ttWait``)."""
        monitor = self.monitor
        if monitor is not None:
            if monitor.holder is not job:
                raise SimulationError(f"{job!r} waits on {self.source!r} outside its monitor "
                                      f"{monitor.source!r}")
            self._wait(job)
            monitor.exit(job)
        else:
            self._wait(job)

    def notify(self) -> bool:
        """Wake the most urgent waiter (``ttNotify``); returns whether there was one."""
        job = self._pop()
        if job is None:
            return False
        self._resume(job)
        return True

    def notify_all(self) -> int:
        """Wake every waiter (``ttNotifyAll``); returns how many."""
        count = 0
        while self._waiting:
            self._resume(self._pop())  # type: ignore[arg-type]
            count += 1
        return count

    def _resume(self, job: "Job") -> None:
        if self.monitor is None:
            job.node.wake(job)
        else:
            self.monitor.admit(job)
