"""Issue 14: TrueTime's networked example on CSMA/CD with the interferer's
bandwidth share from 0 to 0.9 (netsim/examples/networked.py).

Expected numbers by hand: a frame is 80 bits at 80 kbit/s, 1 ms on the
cable; the interferer draws one frame per 1 ms slot with probability p, so
it offers p of the bandwidth, and over N slots its offered share is binomial
(standard deviation sqrt(p (1 - p) / N)). Without interference a sample is
applied 0.5 (sampling) + 1 (frame) + 0.5 (PD) + 1 (frame) + 0.5 (actuator)
= 3.5 ms after it was taken. Three seeds of 5 s at each share (the table of
docs/networks.md).
"""
import math

import numpy as np
import pytest

from netsim.examples.networked import ERROR_CLIP_RAD, FRAME_S, PERIOD_S
from netsim.examples.networked_sweep import SHARES, sweep

DURATION_S = 5.0
SLOTS = round(DURATION_S / 0.001)


@pytest.fixture(scope="module")
def rows():
    return {row.share: row for row in sweep(SHARES, (0, 1, 2), DURATION_S)}


def test_interferer_uses_the_share_it_is_given(rows):
    assert FRAME_S == pytest.approx(0.001)     # one frame per slot fills the slot
    for p, row in rows.items():
        sigma = math.sqrt(p * (1 - p) / SLOTS)
        for r in row.runs:
            assert abs(r.interferer_offered - p) <= 4 * sigma
            assert r.interferer_share <= r.interferer_offered
            if p <= 0.5:   # frames still queued or backing off at the end: at most 25
                assert abs(r.interferer_share - p) <= 4 * sigma + 25 / SLOTS


def test_without_interference_every_sample_takes_three_segments_and_two_frames(rows):
    for r in rows[0.0].runs:
        assert r.sample_age_s == pytest.approx(np.full(500, 0.0035))
        assert r.controller_to_actuator_s == pytest.approx(np.full(500, FRAME_S))
        assert r.collisions == 0
    assert len({r.cost for r in rows[0.0].runs}) == 1     # no randomness left


def test_delay_grows_with_share_and_the_loop_is_captured_from_one_half(rows):
    """Up to 0.5 the mean delay rises at every step; from 0.5 on the loop's
    frames lose most contentions (binary exponential backoff, the interferer
    starting afresh after each success): the mean delay is over 50 periods
    and under 10 % of the samples are applied within a period."""
    mean = {p: row.mean_age_s for p, row in rows.items()}
    low = [p for p in SHARES if p <= 0.5]
    assert all(mean[a] < mean[b] for a, b in zip(low, low[1:]))
    high = [p for p in SHARES if p >= 0.5]
    assert all(mean[p] > 50 * PERIOD_S for p in high)
    assert all(rows[p].applied_in_period < 0.1 for p in high)
    assert mean[0.9] > mean[0.5]


def test_control_degrades_with_share_and_is_lost_from_one_half(rows):
    """The cost rises at every step up to 0.5; from there every run loses
    control and the cost stays near its ceiling (4 rad^2 a second for an
    error clipped at 2 rad): at 0.9 over 10 times the cost without
    interference."""
    cost = {p: row.mean("cost") for p, row in rows.items()}
    low = [p for p in SHARES if p <= 0.5]
    assert all(cost[a] < cost[b] for a, b in zip(low, low[1:]))
    ceiling = ERROR_CLIP_RAD ** 2 * DURATION_S
    for p in (p for p in SHARES if p >= 0.5):
        assert rows[p].lost == len(rows[p].runs)
        assert 0.75 * ceiling <= cost[p] <= ceiling
    assert rows[0.0].lost == rows[0.1].lost == 0
    assert cost[0.9] / cost[0.0] > 10
