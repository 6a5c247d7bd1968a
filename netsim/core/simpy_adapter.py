"""The one module that touches SimPy's internals.

netsim schedules its own events (a function call at a time, in a phase) on a
plain :class:`simpy.Environment`, so that SimPy processes written by a user
run in the same queue. Three things here go below SimPy's public API, for
speed, and nowhere else in netsim does:

1. :class:`CallEvent` initialises a SimPy ``Event`` as already triggered, the
   way ``simpy.Timeout`` does, without the generic ``Event.__init__`` and
   ``succeed()`` path (a run schedules hundreds of thousands of them);
2. :attr:`EventQueue.now` reads the environment's ``_now`` attribute (the
   public ``Environment.now`` is a property around it, and every event of a
   run reads the time several times);
3. :meth:`EventQueue.push` puts an event on the environment's heap
   (``_queue``) with the next insertion number (``_eid``) itself: what
   ``Environment.schedule`` does, one Python call less per event.

If a SimPy release changes any of them, this module is the only one to update.
"""
from __future__ import annotations

from heapq import heappush
from operator import attrgetter
from typing import Any, Callable

import simpy
from simpy.events import Event

__all__ = ["CallEvent", "EventQueue"]


class CallEvent(Event):
    """A scheduled function call ``fn(*args)``: an already-triggered event
    whose only callback runs the call."""

    __slots__ = ("fn", "args")

    def __init__(self, env: simpy.Environment, fn: Callable[..., Any], args: tuple) -> None:
        # What Event.__init__ + succeed() would set, inlined as simpy.Timeout does.
        self.env = env
        self.callbacks = [_fire]
        self._value = None
        self._ok = True
        self.fn = fn
        self.args = args


def _fire(event: CallEvent) -> None:
    """The callback of every :class:`CallEvent` (a function: no bound method
    to create per event)."""
    event.fn(*event.args)


class EventQueue:
    """A SimPy environment seen as a queue of timed, prioritised calls.

    Attributes
    ----------
    env : simpy.Environment
        The environment itself, for SimPy processes that share the run.
    """

    def __init__(self) -> None:
        self.env = simpy.Environment()
        self._heap = self.env._queue        # item 3 of the module docstring
        self._eids = self.env._eid

    def push(self, delay: float, priority: int, fn: Callable[..., Any], args: tuple) -> CallEvent:
        """Schedule ``fn(*args)`` ``delay`` (>= 0) seconds from now at
        ``priority``, exactly as ``Environment.schedule`` would order it."""
        ev = CallEvent(self.env, fn, args)
        heappush(self._heap, (self.env._now + delay, priority, next(self._eids), ev))
        return ev

    #: Simulated time in seconds. A C-level getter of ``env._now``: read
    #: several times per event, a Python-level property would cost ~5 % of a
    #: message's time.
    now = property(attrgetter("env._now"), doc="Simulated time in seconds.")

    def run(self, until_s: float | None) -> None:
        """Process events strictly before ``until_s`` (all if None)."""
        self.env.run(until=until_s)
