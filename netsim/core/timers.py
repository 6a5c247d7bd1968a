"""Timers: one-shot and periodic expiries that invoke interrupt handlers
(``ttCreateTimer``, ``ttCreatePeriodicTimer``, ``ttRemoveTimer``).

A timer expires in the ``TIMER`` phase (:mod:`.kernel`), after the instant's
network deliveries and before its task releases, and invokes its handler with
the timer's name as the message. Periodic expiries are computed from their
index (``offset_s + k * period_s``, no drift) on the simulated time line:
timers are the kernel's, not the node clock's. Removing a timer cancels its
future expiries, periodic or not.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

from ..errors import ConfigurationError
from .kernel import Phase

if TYPE_CHECKING:
    from .handlers import Handler
    from .node import Node

__all__ = ["Timer", "create_periodic_timer", "create_timer", "remove_timer"]


class Timer:
    """A timer of a node; made by :func:`create_timer` or :func:`create_periodic_timer`.

    Attributes
    ----------
    name : str
    handler : Handler
    period_s : float
        Infinite for a one-shot timer.
    expiries : int
        How many times it has expired.
    """

    def __init__(self, node: "Node", name: str, handler: "Handler", first_s: float,
                 period_s: float = math.inf) -> None:
        if name in node.timers:
            raise ConfigurationError(f"node {node.name!r} already has a timer {name!r}")
        if not handler.is_handler:
            raise ConfigurationError(f"timer {name!r}: {handler.name!r} is not a Handler")
        node._own(handler)
        if not period_s > 0:
            raise ConfigurationError(f"timer {name!r}: period must be positive, got {period_s}")
        self.node = node
        self.name = name
        self.handler = handler
        self.first_s = float(first_s)
        self.period_s = float(period_s)
        self.expiries = 0
        self.removed = False
        node.timers[name] = self
        node.sim.call_at(first_s, Phase.TIMER, self._expire, 0)

    def _expire(self, k: int) -> None:
        if self.removed:
            return
        self.expiries += 1
        self.node.sim.record("timer", f"{self.node.name}/{self.name}", k=k)
        if self.period_s == math.inf:
            self.removed = True
            del self.node.timers[self.name]
        else:
            self.node.sim.call_at(self.first_s + (k + 1) * self.period_s, Phase.TIMER,
                                  self._expire, k + 1)
        self.handler.trigger(self.name)

    def remove(self) -> None:
        """Cancel every future expiry (``ttRemoveTimer``)."""
        if not self.removed:
            self.removed = True
            del self.node.timers[self.name]


def create_timer(node: "Node", name: str, time_s: float, handler: "Handler") -> Timer:
    """A one-shot timer of ``node`` expiring at simulated time ``time_s`` (``ttCreateTimer``)."""
    return Timer(node, name, handler, time_s)


def create_periodic_timer(node: "Node", name: str, period_s: float, handler: "Handler",
                          offset_s: float = 0.0) -> Timer:
    """A timer of ``node`` expiring at ``offset_s + k * period_s``
    (``ttCreatePeriodicTimer``)."""
    return Timer(node, name, handler, offset_s, period_s)


def remove_timer(node: "Node", name: str) -> None:
    """Remove the timer ``name`` of ``node`` (``ttRemoveTimer``)."""
    timer = node.timers.get(name)
    if timer is None:
        raise ConfigurationError(f"node {node.name!r} has no timer {name!r}")
    timer.remove()
