"""Monitors: mutual exclusion with priority inheritance (``ttCreateMonitor``,
``ttEnterMonitor``, ``ttExitMonitor``).

:meth:`Monitor.enter` from a job's segment code takes the monitor if it is
free; otherwise the job waits (in priority order) and the holder *inherits*
the waiter's scheduling key while that is more urgent than its own, so that
medium-priority jobs cannot prolong the blocking (the basic priority
inheritance protocol, which TrueTime uses). Inheritance is transitive: a
holder that itself waits on another monitor passes the key on. On
:meth:`Monitor.exit` the most urgent waiter gets the monitor and is ready
again, and the holder drops back to what it still inherits. As in TrueTime,
call ``enter`` and ``exit`` in segments of their own (no other code after
them in the segment): code after a failed ``enter`` would run outside the
monitor. A job that finishes or is killed inside a monitor gives it back.

Condition variables of a monitor are :class:`~netsim.core.events.Event`
objects made with the monitor (``ttCreateEvent(name, monitor)``).
"""
from __future__ import annotations

from typing import TYPE_CHECKING

from ..errors import SimulationError
from .waiting import WaitQueue

if TYPE_CHECKING:
    from .jobs import Job
    from .node import Node

__all__ = ["Monitor"]


class Monitor(WaitQueue):
    """A monitor of a node.

    Parameters
    ----------
    node : Node
    name : str

    Attributes
    ----------
    holder : Job or None
        The job inside the monitor.
    """

    by_priority = True

    def __init__(self, node: "Node", name: str) -> None:
        super().__init__(f"{node.name}/{name}")
        self.node = node
        self.name = name
        self.holder: "Job | None" = None
        node.use_ranks()   # inherited keys need the node's full ranking

    def enter(self, job: "Job") -> bool:
        """Enter the monitor, or wait for it (``ttEnterMonitor``); returns
        whether the job got it now."""
        if self.holder is None:
            self._take(job)
            return True
        if self.holder is job:
            raise SimulationError(f"{job!r} is already inside monitor {self.source!r}")
        self._wait(job)
        _inherit_along(self.holder)
        self.node.reschedule()
        return False

    def exit(self, job: "Job") -> None:
        """Leave the monitor (``ttExitMonitor``): the most urgent waiter gets it."""
        if self.holder is not job:
            raise SimulationError(f"{job!r} does not hold monitor {self.source!r}")
        job.held.remove(self)
        self.holder = None
        _inherit_along(job)
        nxt = self._pop()
        if nxt is not None:
            self._take(nxt)
            _inherit_along(nxt)
            nxt.node.wake(nxt)
        self.node.reschedule()

    def _take(self, job: "Job") -> None:
        self.holder = job
        job.held.append(self)
        self.node.sim.record("monitor_enter", self.source, job=job.index,
                             task=job.task.source)

    def admit(self, job: "Job") -> None:
        """Give the monitor to ``job`` (woken from one of its events) if it is
        free, else queue it for the monitor (it stays blocked)."""
        if self.holder is None:
            self._take(job)
            _inherit_along(job)
            job.node.wake(job)
        else:
            job.blocked = self
            self._waiting.append(job)
            _inherit_along(self.holder)

    def cancel(self, job: "Job") -> None:
        super().cancel(job)
        if self.holder is not None:
            _inherit_along(self.holder)


def _inherit_along(job: "Job") -> None:
    """Recompute the key ``job`` inherits from the waiters of the monitors it
    holds, and pass the change on along the chain of holders."""
    seen = set()
    while job is not None and id(job) not in seen:
        seen.add(id(job))
        best = None
        for monitor in job.held:
            for waiter in monitor._waiting:
                key = waiter.node.task_key(waiter)
                if best is None or key < best:
                    best = key
        job.inherited = best
        on = job.blocked
        job = on.holder if isinstance(on, Monitor) else None
