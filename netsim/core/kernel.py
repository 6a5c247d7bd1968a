"""The simulation kernel: SimPy time, phases at equal instants, seeds and trace.

Ordering of events at the same instant
--------------------------------------
SimPy orders its queue by (time, priority, insertion). The kernel gives every
event it schedules a *phase* as its priority, so events at one instant run in
this fixed order, and in insertion (FIFO) order within a phase:

1. ``PLANT``     process-noise impulses and other changes of the plant itself;
2. ``COMPLETE``  ends of task segments (outputs of computations that end now);
3. ``DELIVER``   network deliveries (data arriving now is visible now);
4. ``TIMER``     expiries of timers (:mod:`.timers`) and external triggers: their
   interrupt handlers see the instant's deliveries, and being handlers they
   run before any task released at the same instant;
5. ``RELEASE``   task releases: periodic sensors sample, controllers start;
   sleeping jobs wake;
6. ``DEADLINE``  deadline checks (a job that ends exactly at its deadline meets
   it), and so deadline-overrun handlers; ends of execution-time budgets
   (a job whose last segment ends exactly when its budget does has not
   overrun it);
7. ``MEDIUM``    arbitration of shared media (every frame queued at this instant
   takes part, whatever phase queued it);
8. ``MONITOR``   observers and loggers, which see the instant's final state.

Event times are snapped to whole nanoseconds (the resolution of the logs), so
grids computed in different ways, ``0.2 + 2 * 0.2`` and ``3 * 0.2``, fall on
the same instant and the phase order between them holds. The snapped time is
the event's absolute time in the queue: an event meant for 0.0008 s and
scheduled at 0.0003 s is not put at ``0.0003 + 0.0005``, which is
0.0007999999999999999 and would run before the instant's earlier phases.

Consequences of an event (SimPy callbacks, ``succeed()``) run before the next
phase. So at one instant a disturbance lands before the sensor samples, a
sample is taken before the controller that it releases computes, and the
controller computes before the actuator acts.
"""
from __future__ import annotations

import gc
from enum import IntEnum
from typing import Any, Callable, Iterable

import numpy as np

from ..errors import ConfigurationError, SchedulingError
from .draws import UniformIntegers
from .seeding import SeedBank
from .simpy_adapter import NS_EXACT_BELOW, NS_ROUNDER, EventQueue
from .trace import Trace, to_ns


#: The longest run, in simulated seconds: 2**22 s (48.5 days). Below it a
#: float's spacing is at most 2**-31 s (0.47 ns), under half a nanosecond, so
#: every instant of the nanosecond grid has its own float and snapping to the
#: grid is exact; from it on the spacing is 0.93 ns and more, events meant for
#: one instant may not fall on it, and the phase order at an instant fails.
LONGEST_RUN_S = float(2 ** 22)


_INF = float("inf")


class Phase(IntEnum):
    """Order of kernel events that fall on the same instant (lower runs first)."""

    PLANT = 10
    COMPLETE = 20
    DELIVER = 30
    TIMER = 35
    RELEASE = 40
    DEADLINE = 50
    MEDIUM = 60
    MONITOR = 70


class Simulation(EventQueue):
    """A run: SimPy environment, seeded random streams and the trace.

    Parameters
    ----------
    seed : int
        Root seed; every component draws from its own stream derived from it.
    trace : bool or Trace
        Record a trace (default) or not, or use the given :class:`Trace`.

    Notes
    -----
    Time is a float in seconds (``now``); logs also carry integer nanoseconds
    (``now_ns``). Components register themselves with :meth:`add` so that
    they can be found by name.
    """

    def __init__(self, seed: int = 0, trace: bool | Trace = True) -> None:
        super().__init__()
        self.seeds = SeedBank(seed)
        self.trace = trace if isinstance(trace, Trace) else Trace(enabled=bool(trace))
        self.components: dict[str, Any] = {}

    # -- time (``now`` in seconds comes from EventQueue) ---------------------
    @property
    def now_ns(self) -> int:
        """Simulated time in integer nanoseconds."""
        return to_ns(self.now)

    def is_now(self, time_s: float) -> bool:
        """Whether ``time_s`` is the current instant: the same nanosecond
        (what an event scheduled at it would be snapped to)."""
        now = self.now
        return time_s == now or to_ns(time_s) == to_ns(now)

    @property
    def seed(self) -> int:
        """The run's root seed."""
        return self.seeds.root_seed

    # -- scheduling -------------------------------------------------------
    def call_at(self, time_s: float, phase: Phase, fn: Callable[..., Any], *args: Any) -> None:
        """Call ``fn(*args)`` at absolute time ``time_s`` (snapped to the
        nanosecond grid) in ``phase``."""
        now = self.now
        if time_s < now - 1e-9:
            raise SchedulingError(f"cannot schedule at {time_s} s: it is already {now} s")
        v = time_s * 1e9
        if v < NS_EXACT_BELOW:                  # (round(v) / 1e9: NS_ROUNDER; v >= -1 here)
            t = ((v + NS_ROUNDER) - NS_ROUNDER) / 1e9
        else:
            try:
                t = round(v) / 1e9
            except (OverflowError, ValueError):     # inf, NaN: no nanosecond is that time
                raise SchedulingError(f"cannot schedule at {time_s} s: not a time the "
                                      "simulation can represent") from None
        # every event of a run passes here or in call_in, at a time on the grid
        self.push(t if t > now else now, phase, fn, args)

    def call_in(self, delay_s: float, phase: Phase, fn: Callable[..., Any], *args: Any) -> None:
        """Call ``fn(*args)`` after ``delay_s`` seconds (the time snapped to
        the nanosecond grid) in ``phase``."""
        if delay_s < 0.0:
            raise SchedulingError(f"negative delay {delay_s} s")
        # inf, NaN, or past the grid (push_in would put it at infinity, never
        # due: what a network's own absurd delay gets; a caller here is told).
        # (the delay alone decides, one product: a run ends by LONGEST_RUN_S, and
        # past it push_in puts an overflowing now + delay at infinity anyway)
        if not delay_s * 1e9 < _INF:
            raise SchedulingError(f"cannot schedule {delay_s} s after {self.now} s: not a "
                                  "time the simulation can represent")
        self.push_in(delay_s, phase, fn, args)

    def every(self, period_s: float, phase: Phase, fn: Callable[[int], Any],
              offset_s: float = 0.0, until_s: float = float("inf")) -> None:
        """Call ``fn(k)`` at ``offset_s + k * period_s`` for k = 0, 1, ...

        Times are computed from k, not accumulated, so they do not drift.
        """
        if period_s <= 0:
            raise ConfigurationError(f"period must be positive, got {period_s} s")

        def tick(k: int) -> None:
            fn(k)
            t_next = offset_s + (k + 1) * period_s
            if t_next <= until_s:
                self.call_at(t_next, phase, tick, k + 1)

        self.call_at(offset_s, phase, tick, 0)

    # -- components -------------------------------------------------------
    def rng(self, key: str) -> np.random.Generator:
        """The random stream of component ``key`` (see :mod:`netsim.seeding`)."""
        return self.seeds.stream(key)

    def uniform_integers(self, key: str) -> UniformIntegers:
        """The random stream of ``key``, for its one owner, as cheap draws of
        ``Generator.integers(0, n)`` (:meth:`SeedBank.uniform_integers
        <netsim.core.seeding.SeedBank.uniform_integers>`)."""
        return self.seeds.uniform_integers(key)

    def add(self, name: str, component: Any) -> Any:
        """Register a named component (a node, network, plant)."""
        if name in self.components:
            raise ConfigurationError(f"a component named {name!r} already exists")
        self.components[name] = component
        return component

    def record(self, kind: str, source: str, **data: Any) -> None:
        """Append a trace record stamped with the current time: the same as
        ``trace.record(sim.now, kind, source, {...})``, which the paths run
        for every message and job call directly (no keyword dict, and none
        at all when ``trace.enabled`` is false)."""
        trace = self.trace
        if trace.enabled:
            trace.record(self.now, kind, source, data)

    # -- running ----------------------------------------------------------
    def run(self, until_s: float | None = None) -> None:
        """Advance the simulation to ``until_s`` seconds (events at exactly
        ``until_s`` are not processed, as in SimPy), or until no events are left.

        While running, CPython's youngest GC generation is collected every
        50,000 allocations instead of 700: a run allocates many small,
        long-lived objects (trace records) that the default threshold would
        rescan over and over. The previous thresholds are restored after.
        """
        if until_s is not None and until_s > LONGEST_RUN_S:
            raise SchedulingError(f"cannot run until {until_s:g} s: the longest run is "
                                  f"{LONGEST_RUN_S:g} s (2**22 s, 48.5 days), where the "
                                  "nanosecond grid of event times still holds")
        thresholds = gc.get_threshold()
        gc.set_threshold(max(thresholds[0], 50_000), *thresholds[1:])
        try:
            EventQueue.run(self, until_s)
        finally:
            gc.set_threshold(*thresholds)

    def observers(self) -> Iterable[Any]:
        """Registered components, in registration order."""
        return self.components.values()
