"""Every frame a medium is given ends delivered or dropped, at data rates and
timings off the kernel's nanosecond grid.

A MAC that computes a time, schedules its event there (snapped to the
nanosecond grid) and then compares the unsnapped time with the clock can
find nothing to do at that event: its frames then wait for some unrelated
later send (CSMA/CD at 3 Mbit/s stranded a third of its frames), or it
schedules the same instant again for ever (802.11 with a 1.5 ns slot). Here
three senders saturate each medium at t = 0 and send a few frames more at
instants off the grid; nothing else happens, so a stranded frame is never
delivered. The run has a wall-clock alarm, so a loop fails instead of
hanging the suite.
"""
import signal

import numpy as np
import pytest

import netsim as ns
from netsim.networks import WLAN, ZigBee

SENDERS = ("a", "b", "c")
#: Rates whose bit time is no whole number of nanoseconds.
RATES_BPS = (3e6, 7e6, 1.1e7, 9.6e3 * 7)


def _alarm(signum, frame):
    raise TimeoutError("the medium looped")


MEDIA = {
    "csma_cd": lambda sim, r: ns.CSMACDBus(sim, "m", rate_bps=r, min_frame_bits=512),
    "csma_cd_retry": lambda sim, r: ns.CSMACDBus(sim, "m", rate_bps=r, min_frame_bits=64,
                                                 max_backoff_exponent=2, retry_limit=3),
    "can": lambda sim, r: ns.CANBus(sim, "m", rate_bps=r),
    "round_robin": lambda sim, r: ns.RoundRobinBus(sim, "m", rate_bps=r,
                                                   nodes=list(SENDERS), min_frame_bits=64),
    "fdma": lambda sim, r: ns.FDMABus(sim, "m", rate_bps=r, nodes=list(SENDERS),
                                      shares=[0.3, 0.3, 0.3]),
    "tdma": lambda sim, r: ns.TDMABus(sim, "m", rate_bps=r, slot_s=300 / r,
                                      schedule=list(SENDERS)),
    "wlan": lambda sim, r: WLAN(sim, "m", {n: (i, 0) for i, n in enumerate(SENDERS + ("rx",))},
                                rate_bps=r),
    # sub-nanosecond-fraction slots, SIFS and DIFS
    "wlan_odd_slots": lambda sim, r: WLAN(
        sim, "m", {n: (i, 0) for i, n in enumerate(SENDERS + ("rx",))}, rate_bps=r,
        slot_s=1.5e-9, sifs_s=1.3e-9, difs_s=4.3e-9),
    "zigbee": lambda sim, r: ZigBee(sim, "m", {n: (i, 0) for i, n in
                                               enumerate(SENDERS + ("rx",))},
                                    rate_bps=r, backoff_period_s=1.5e-9, cca_s=0.7e-9),
}


@pytest.mark.parametrize("rate_bps", RATES_BPS)
@pytest.mark.parametrize("medium", sorted(MEDIA))
def test_every_frame_ends_delivered_or_dropped(medium, rate_bps):
    sim = ns.Simulation(seed=int(rate_bps) % 97, trace=False)
    net = MEDIA[medium](sim, rate_bps)
    senders = [ns.Node(sim, n) for n in SENDERS]
    rx = ns.Node(sim, "rx")
    box = rx.mailbox("in", ns.Fifo, capacity=10_000)
    rng = np.random.default_rng(7)
    for k in range(20):                              # saturation at t = 0
        for s in senders:
            net.send(s, rx, "in", k, 64)
    # off the grid, and early: a frame stranded after the last of them stays so
    for t in np.sort(rng.uniform(0.0, 0.002, 30)) + 0.3e-9:
        s = senders[int(rng.integers(3))]
        sim.call_at(float(t), ns.Phase.RELEASE, net.send, s, rx, "in", -1, 64)
    old = signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(20)
    looped = False
    try:
        sim.run(3600.0)
    except TimeoutError:
        looped = True       # (failed below: a traceback through the handler confuses pytest)
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)
    assert not looped, f"{medium} looped: no end in 20 s of wall time ({net.stats})"
    stats = net.stats
    assert stats.sent == 90
    assert stats.delivered + stats.dropped == 90, stats
    assert len(box) == stats.delivered
    if not medium.endswith("retry") and medium != "zigbee":
        assert stats.dropped == 0                    # no loss, no retry limit in play
