"""The one module that touches SimPy's internals.

netsim schedules its own events (a function call at a time, in a phase) on a
plain :class:`simpy.Environment`, so that SimPy processes written by a user
run in the same queue. Three things here go below SimPy's public API, for
speed, and nowhere else in netsim does:

1. :class:`CallEvent` is a SimPy ``Event`` created as already triggered, the
   way ``simpy.Timeout`` initialises itself, without the generic
   ``Event.__init__`` and ``succeed()`` path (a run schedules hundreds of
   thousands of them), and the run loop calls its function directly;
2. :attr:`EventQueue.now` reads the environment's ``_now`` attribute (the
   public ``Environment.now`` is a property around it, and every event of a
   run reads the time several times);
3. :meth:`EventQueue.push` puts an event on the environment's heap
   (``_queue``) with the next insertion number (``_eid``) itself: what
   ``Environment.schedule`` does, one Python call less per event;
4. :meth:`EventQueue.run` is ``Environment.run`` and ``Environment.step``
   as one loop: the same pops from the same heap, the same callbacks in the
   same order and the same crash on an undefused failed event, without a
   method call and an exception frame per event; a run with a time limit
   stops before the first event at that time and leaves ``now`` there, as
   SimPy's urgent ``until`` event does.

If a SimPy release changes any of them, this module is the only one to update.
"""
from __future__ import annotations

from heapq import heappop, heappush
from operator import attrgetter
from typing import Any, Callable

import simpy
from simpy.core import StopSimulation
from simpy.events import URGENT, Event

__all__ = ["CallEvent", "EventQueue"]


class CallEvent(Event):
    """A scheduled function call ``fn(*args)``: an already-triggered event
    whose only callback runs the call. Made by :meth:`EventQueue.push` only
    (item 1 of the module docstring)."""

    __slots__ = ("fn", "args")


_new_event = object.__new__


def _fire(event: CallEvent) -> None:
    """The callback of every :class:`CallEvent` (a function: no bound method
    to create per event; :meth:`EventQueue.run` makes the call itself when
    it meets it)."""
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
        env = self.env
        # What Event.__init__ + succeed() would set, inlined as simpy.Timeout does,
        # without even an __init__ frame (every event netsim schedules is one)
        ev = _new_event(CallEvent)
        ev.env = env
        ev.callbacks = [_fire]
        ev._value = None
        ev._ok = True
        ev.fn = fn
        ev.args = args
        heappush(self._heap, (env._now + delay, priority, next(self._eids), ev))
        return ev

    #: Simulated time in seconds. A C-level getter of ``env._now``: read
    #: several times per event, a Python-level property would cost ~5 % of a
    #: message's time.
    now = property(attrgetter("env._now"), doc="Simulated time in seconds.")

    def run(self, until_s: float | None) -> None:
        """Process events strictly before ``until_s`` (all if None), as
        ``Environment.run(until=until_s)`` would (item 4 of the module
        docstring)."""
        env = self.env
        heap = self._heap
        stop = None
        if until_s is not None:
            at = float(until_s)
            if at <= env._now:
                raise ValueError(f"until ({at}) must be greater than the current "
                                 "simulation time")
            # SimPy's own marker: an urgent event at ``at``, before every other event then
            stop = Event(env)
            stop._ok, stop._value = True, None
            heappush(heap, (at, URGENT, next(self._eids), stop))
        try:
            while heap:
                env._now, _, _, event = heappop(heap)
                if event is stop:
                    return
                callbacks, event.callbacks = event.callbacks, None
                try:
                    for callback in callbacks:
                        if callback is _fire:
                            event.fn(*event.args)   # _fire(event), a frame less
                        else:
                            callback(event)
                except StopSimulation:
                    # as Environment.step: the rest of the callbacks run when resumed
                    event.callbacks = callbacks[callbacks.index(callback) + 1:]
                    heappush(heap, (env._now, -1, next(self._eids), event))
                    raise
                if not event._ok and not hasattr(event, "_defused"):
                    # an undefused failure crashes the run, as Environment.step
                    exc = type(event._value)(*event._value.args)
                    exc.__cause__ = event._value
                    raise exc
        except StopSimulation:
            return
