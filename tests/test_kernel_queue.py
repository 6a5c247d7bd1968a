"""The event queue's held entries (``EventQueue.hold_in``, ``commit``,
``cancel``) and ``push_at``: a held entry committed later runs exactly where
the same entry pushed at once would have run, among netsim's calls and
SimPy's own events, at equal times and phases."""
import math

import pytest

import netsim as ns
from netsim.errors import SchedulingError


def order_of_calls(defer: bool) -> list[str]:
    """Calls at one instant and phase (and one phase earlier), with SimPy
    timeouts in the same queue; ``held`` taken between ``a`` and ``b``,
    committed (if ``defer``) from an event that runs before it."""
    sim = ns.Simulation()
    out: list[str] = []
    P = ns.Phase.MEDIUM

    def mark(name):
        out.append(name)

    def proc():
        yield sim.env.timeout(0.002)
        out.append("simpy")

    sim.push_in(0.002, P, mark, ("a",))
    if defer:
        held = sim.hold_in(0.002, P, mark, ("held",))
        assert sim.queued() == 2
        # the guard: an earlier phase of that instant, pushed after the rest
        sim.call_in(0.001, ns.Phase.RELEASE, lambda: sim.push_in(0.001, ns.Phase.DELIVER,
                                                                 sim.commit, (held,)))
    else:
        sim.push_in(0.002, P, mark, ("held",))
    sim.env.process(proc())
    sim.push_in(0.002, P, mark, ("b",))
    sim.call_at(0.002, ns.Phase.DELIVER, mark, "deliver")
    sim.run()
    return out


def test_a_held_entry_committed_later_keeps_the_order_of_an_immediate_push():
    immediate = order_of_calls(defer=False)
    # SimPy's NORMAL priority (1) comes before every phase
    assert immediate == ["simpy", "deliver", "a", "held", "b"]
    assert order_of_calls(defer=True) == immediate


def test_a_cancelled_entry_never_runs_and_held_entries_count_as_queued():
    sim = ns.Simulation()
    out = []
    held = sim.hold_in(0.001, ns.Phase.MEDIUM, out.append, ("held",))
    assert sim.queued() == 1
    sim.call_in(0.0005, ns.Phase.DELIVER, sim.cancel, held)
    sim.call_in(0.002, ns.Phase.DELIVER, out.append, "later")
    sim.run(0.00075)
    assert sim.queued() == 1          # only "later": the held entry was given up
    sim.run()
    assert out == ["later"]


def test_a_held_entry_is_snapped_as_push_in_and_cannot_be_committed_late():
    sim = ns.Simulation()
    got = []
    sim.call_at(0.0003, ns.Phase.PLANT,
                lambda: got.append(sim.hold_in(0.0005, ns.Phase.MEDIUM, print, ())))
    sim.call_in(0.001, ns.Phase.DELIVER, lambda: None)
    sim.run()
    held, = got
    assert held[0] == 0.0008          # not 0.0003 + 0.0005 = 0.0007999999999999999
    with pytest.raises(SchedulingError, match="after its time"):
        sim.commit(held)


def test_push_at_snaps_as_call_at():
    times = {}
    sim = ns.Simulation()
    sim.push_at(0.2 + 2 * 0.2, ns.Phase.MONITOR, lambda: times.setdefault("push_at", sim.now),
                ())
    sim.call_at(3 * 0.2, ns.Phase.PLANT, lambda: times.setdefault("call_at", sim.now))
    sim.run()
    assert times["push_at"] == times["call_at"] == 0.6


def test_a_run_longer_than_the_nanosecond_grid_holds_is_refused():
    """Below 2**22 s a float's spacing is 2**(21 - 52) = 2**-31 s = 0.47 ns at
    most, under half a nanosecond, so snapping to the grid is exact; at 2**22 s
    it is 2**-30 s = 0.93 ns. A run past it is refused rather than run with
    instants that no longer meet."""
    import math

    from netsim.core.kernel import LONGEST_RUN_S
    assert LONGEST_RUN_S == 2 ** 22
    assert math.ulp(math.nextafter(LONGEST_RUN_S, 0)) == 2 ** -31 < 0.5e-9
    assert math.ulp(LONGEST_RUN_S) == 2 ** -30
    sim = ns.Simulation(seed=0, trace=False)
    with pytest.raises(ns.SchedulingError, match="longest run"):
        sim.run(1e10)
    sim.run(LONGEST_RUN_S)          # the limit itself runs (nothing scheduled)


def test_a_delay_past_the_grid_is_never_due_not_an_overflow():
    """A frame of 64 bits at 1e-300 bit/s lasts 6.4e301 s: (now + delay) * 1e9
    is infinite, and rounding it to the nanosecond grid raised OverflowError,
    an internal error of the run. Such an event is never due: it waits at
    infinity, after every run. (A delay parameter that long is refused where
    it is given: past the longest run, 2**22 s.)"""
    sim = ns.Simulation(seed=0)
    can = ns.CANBus(sim, "can", rate_bps=1e-300)
    a, b = ns.Node(sim, "a"), ns.Node(sim, "b")
    box = b.mailbox("p", ns.Fifo)
    sim.call_at(0.1, ns.Phase.RELEASE, can.send, a, b, "p", 1, 64)
    sim.push_in(1e300, ns.Phase.DELIVER, print, ("never",))
    sim.run(10.0)
    assert len(box) == 0 and can.stats.sent == 1
    assert sim.queued() == 2 and all(e[0] == float("inf") for e in sim.heap)
    with pytest.raises(ns.ConfigurationError, match="at most 4194304 s"):
        ns.ConstantDelayNetwork(sim, "slow", 1e300)
    with pytest.raises(ns.ConfigurationError, match="at most 4194304 s"):
        ns.IdealNetwork(sim, "late", post_delay_s=1e300)


def grid_cases() -> list[float]:
    """Times in seconds for the grid's rounding: random ones over the whole
    run range, exact ties (k + 0.5 ns) and their neighbours, and both sides
    of 2**51 ns, where the rounding without a call stops being exact."""
    import numpy as np
    rng = np.random.default_rng(7)
    from netsim.core.kernel import LONGEST_RUN_S
    times = (rng.random(20_000) * LONGEST_RUN_S).tolist()
    times += (rng.random(20_000) * 10.0).tolist()
    for k in rng.integers(0, 2 ** 52, 5_000).tolist():
        for ns_ in (k + 0.5, k - 0.5, float(k), math.nextafter(k + 0.5, 0),
                    math.nextafter(k + 0.5, math.inf)):
            times.append(ns_ / 1e9)
    edge = 2.0 ** 51
    for ns_ in (edge, math.nextafter(edge, 0), edge - 0.5, edge - 1.5, edge + 1, 0.5, 1.5, 0.0):
        times.append(ns_ / 1e9)
    return times


def test_the_grid_snaps_as_round_at_every_entry_point():
    """push_in, push_at, hold_in, call_at and on_ns_grid put a time on the
    nanosecond grid without calling round below 2**51 ns
    (``NS_ROUNDER``); each must give ``round(t * 1e9) / 1e9`` bit for bit.
    A bound of 2**52 ns fails this (the sum then passes 2**53, where doubles
    step by 2), as does rounding half up instead of to even."""
    from netsim.core.trace import on_ns_grid
    times = grid_cases()
    checked = 0
    for t in times:
        want = round(t * 1e9) / 1e9
        assert on_ns_grid(t) == want, t
        checked += 1
    for t in times[:40_000]:
        want = round(t * 1e9) / 1e9
        sim = ns.Simulation(seed=0, trace=False)    # now = 0: a delay is its time
        sim.push_at(t, ns.Phase.MEDIUM, print, ())
        sim.push_in(t, ns.Phase.MEDIUM, print, ())
        sim.call_at(t, ns.Phase.MEDIUM, print)
        held = sim.hold_in(t, ns.Phase.MEDIUM, print, ())
        assert [e[0] for e in sim.heap] + [held[0]] == [want] * 4, t
        checked += 1
    assert checked == len(times) + 40_000 == 20_000 + 20_000 + 25_000 + 8 + 40_000
