"""The one module that touches SimPy's internals.

netsim schedules its own events (a function call at a time, in a phase) on a
plain :class:`simpy.Environment`, so that SimPy processes written by a user
run in the same queue. These things here go below SimPy's public API, for
speed, and nowhere else in netsim does:

1. a netsim call is not a SimPy ``Event``: :meth:`EventQueue.push` puts
   ``(time, priority, eid, fn, args)`` on the environment's heap
   (``_queue``), with the next insertion number (``_eid``), where SimPy puts
   ``(time, priority, eid, event)``; both order by their first three items,
   which are unique, so calls and SimPy's events share one order. No event
   object, no callback list and no callback call per netsim event (a run has
   hundreds of thousands of them); the time is absolute (``schedule`` adds
   a delay to ``now``). :meth:`EventQueue.hold_in` takes the insertion
   number now and pushes the entry later (:meth:`EventQueue.commit`), or
   never (:meth:`EventQueue.cancel`): an entry pushed late with an early
   number sorts exactly where it would have sorted if pushed at once;
2. :attr:`EventQueue.now` is a plain attribute that :meth:`EventQueue.run`
   sets with the environment's ``_now`` at every event (the public
   ``Environment.now`` is a property around ``_now``, and every event of a
   run reads the time several times: a property costs about 65 ns a read on
   CPython 3.11, an attribute about 11);
3. :meth:`EventQueue.run` is ``Environment.run`` and ``Environment.step``
   as one loop over that heap: a call is made; a SimPy event gets the same
   callbacks in the same order and the same crash on an undefused failure
   as ``step`` gives it; a run with a time limit stops before the first
   event at that time and leaves ``now`` there, as SimPy's urgent ``until``
   event does. So a run goes through :meth:`EventQueue.run`
   (``Simulation.run``): ``Environment.run`` and ``step`` cannot take the
   calls' entries.

If a SimPy release changes any of them, this module is the only one to update.
"""
from __future__ import annotations

import math
from heapq import heappop, heappush
from typing import Any, Callable

import simpy
from simpy.core import StopSimulation
from simpy.events import URGENT, Event

from ..errors import SchedulingError

__all__ = ["NS_EXACT_BELOW", "NS_ROUNDER", "EventQueue"]


#: Where an event goes whose time is too late for the nanosecond grid
#: (``time * 1e9`` is infinite: past 1.8e299 s): after every event of any run
#: (the longest is ``LONGEST_RUN_S``, 2**22 s), where a delay that long belongs.
_NEVER = math.inf

#: The nanosecond grid's rounding without a call (``round(v) / 1e9`` costs a
#: builtin call and an int, twice the time of two float additions): for
#: ``0 <= v < NS_EXACT_BELOW`` (2**51 ns, 26 days), ``(v + NS_ROUNDER) -
#: NS_ROUNDER`` is ``round(v)`` exactly, ties to even as ``round``: the sum
#: lies where doubles are the integers (2**52 to 2**53), so adding rounds v
#: to an integer as IEEE rounding does, and subtracting is exact. Past it
#: (and for NaN, which fails the test) the code calls ``round`` as before.
NS_ROUNDER = 6755399441055744.0         # 1.5 * 2**52
NS_EXACT_BELOW = 2251799813685248.0     # 2**51


def _far_on_grid(v: float) -> float:
    """``round(v) / 1e9`` for ``v`` ns at or past :data:`NS_EXACT_BELOW` (or
    NaN, which raises ValueError as ``round`` does); past 1.8e299 s, where
    ``round`` overflows, :data:`_NEVER`: no run reaches it."""
    try:
        return round(v) / 1e9
    except OverflowError:
        return _NEVER


class EventQueue:
    """A SimPy environment seen as a queue of timed, prioritised calls.

    Attributes
    ----------
    env : simpy.Environment
        The environment itself, for SimPy processes that share the run.
    heap : list
        The scheduled entries (item 1), a heap: ``heap[0]`` is the next one,
        its time first. Read only: what :meth:`alone_now` reads, for a
        caller that asks it once a frame and cannot afford the call.
    now : float
        Simulated time in seconds (item 2). Read only.
    """

    def __init__(self) -> None:
        self.env = simpy.Environment(initial_time=0.0)   # float time from the start
        self._heap = self.heap = self.env._queue        # item 1 of the module docstring
        self._eids = self.env._eid
        self._held = 0                      # entries of hold_in not yet committed or cancelled
        # the environment's _now, which run sets at every event (item 2)
        self.now: float = self.env._now

    def push(self, time: float, priority: int, fn: Callable[..., Any], args: tuple) -> None:
        """Schedule ``fn(*args)`` at the absolute time ``time`` (>= now) at
        ``priority``, ordered as ``Environment.schedule`` would order an
        event (item 1 of the module docstring).

        The time is absolute, not a delay added to ``now``: ``now + (t - now)``
        is not always ``t`` in floating point, and two events meant for one
        instant must compare equal for their priorities to order them."""
        heappush(self._heap, (time, priority, next(self._eids), fn, args))

    def push_in(self, delay: float, priority: int, fn: Callable[..., Any], args: tuple) -> None:
        """:meth:`push` at ``now + delay`` (``delay`` >= 0) snapped to the
        nanosecond grid (no earlier than now): the body of
        ``Simulation.call_in``, here so that an event costs one Python call."""
        now = self.now
        v = (now + delay) * 1e9     # (round(v) / 1e9, by NS_ROUNDER where it is exact)
        t = ((v + NS_ROUNDER) - NS_ROUNDER) / 1e9 if v < NS_EXACT_BELOW else _far_on_grid(v)
        heappush(self._heap, (t if t > now else now, priority, next(self._eids), fn, args))

    def push_at(self, time: float, priority: int, fn: Callable[..., Any], args: tuple) -> None:
        """:meth:`push` at ``time`` snapped to the nanosecond grid (no earlier
        than now): ``Simulation.call_at`` without its checks, for a caller
        whose ``time`` is finite and not in the past by construction."""
        now = self.now
        v = time * 1e9              # (as push_in)
        t = ((v + NS_ROUNDER) - NS_ROUNDER) / 1e9 if v < NS_EXACT_BELOW else _far_on_grid(v)
        heappush(self._heap, (t if t > now else now, priority, next(self._eids), fn, args))

    def hold_in(self, delay: float, priority: int, fn: Callable[..., Any],
                args: tuple) -> tuple:
        """The entry :meth:`push_in` would push now, with its insertion number
        taken now, but not pushed: :meth:`commit` pushes it later, where it
        sorts as if pushed now (the order is by time, priority and that
        number); :meth:`cancel` gives it up. For an event that is usually
        made stale before its time (a timeout that an answer cancels): giving
        it up costs no pop and no call.

        Contract: the holder commits or cancels the entry in an event that
        sorts before it (at an earlier time, or at its time in an earlier
        priority), because the queue cannot run an entry it does not hold.
        Until then :meth:`queued` counts it as scheduled; :meth:`alone_now`
        does not look at it (by the contract, the event that will commit or
        cancel it is queued at or before its time, or running)."""
        now = self.now
        v = (now + delay) * 1e9     # (as push_in)
        t = ((v + NS_ROUNDER) - NS_ROUNDER) / 1e9 if v < NS_EXACT_BELOW else _far_on_grid(v)
        self._held += 1
        return (t if t > now else now, priority, next(self._eids), fn, args)

    def commit(self, entry: tuple) -> None:
        """Push an entry of :meth:`hold_in` (in an event that sorts before it)."""
        if entry[0] < self.now:
            raise SchedulingError(f"a held event for {entry[0]} s committed at "
                                  f"{self.now} s, after its time")
        self._held -= 1
        heappush(self._heap, entry)

    def cancel(self, entry: tuple) -> None:
        """Give up an entry of :meth:`hold_in`: it never runs."""
        self._held -= 1

    def queued(self) -> int:
        """How many events are scheduled (netsim's calls and SimPy's events,
        and the entries of :meth:`hold_in` not yet committed or cancelled)."""
        return len(self._heap) + self._held

    def alone_now(self) -> bool:
        """Whether no other event is scheduled at the current instant (in any
        phase): what a caller does now is then what it would do in any later
        phase of this instant, since nothing can happen in between."""
        heap = self._heap
        return not heap or heap[0][0] > self.now

    def run(self, until_s: float | None) -> None:
        """Process events strictly before ``until_s`` (all if None), as
        ``Environment.run(until=until_s)`` would (item 3 of the module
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
                item = heappop(heap)
                self.now = env._now = item[0]
                if len(item) == 5:          # a netsim call (item 1)
                    item[3](*item[4])
                    continue
                event = item[3]
                if event is stop:
                    return
                callbacks, event.callbacks = event.callbacks, None
                try:
                    for callback in callbacks:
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
