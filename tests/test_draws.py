"""netsim.core.draws.UniformIntegers: NumPy's own integers, drawn cheaper.

The expected values are NumPy's: a second generator on the same seed, drawn
with ``int(Generator.integers(0, n))`` call by call, the way the MACs drew
before. The bounds are chosen so that every path of the algorithm runs, and
the test counts how many draws took each one.
"""
from __future__ import annotations

import random

import numpy as np
import pytest

from netsim.core.draws import UniformIntegers
from netsim.core.kernel import Simulation
from netsim.core.seeding import spawn_key
from netsim.errors import ConfigurationError

#: Bounds where the paths change, and where Lemire's rejection is likeliest
#: (just over half a power of two: about a quarter of the 32- or 64-bit draws are redrawn).
EDGES = [1, 2, 3, 2 ** 31, 2 ** 31 + 1, 3 * 2 ** 30, 2 ** 32 - 1, 2 ** 32, 2 ** 32 + 1,
         2 ** 33, 3 * 2 ** 61, 2 ** 62, 2 ** 63 - 1, 2 ** 63]


def path_of(n: int) -> str:
    return ("none" if n == 1 else "lemire32" if n < 2 ** 32 else
            "raw32" if n == 2 ** 32 else "lemire64")


def bounds(rnd: random.Random, k: int) -> list[int]:
    out = []
    for _ in range(k):
        c = rnd.random()
        out.append(rnd.randint(1, 64) if c < 0.4 else rnd.choice(EDGES) if c < 0.6
                   else rnd.randint(1, 2 ** 32) if c < 0.8 else rnd.randint(1, 2 ** 63))
    return out


@pytest.mark.parametrize("primed", [False, True])
def test_the_draws_are_numpys_on_every_path(primed):
    """200 seeds x 1,000 mixed bounds: every draw equals NumPy's. ``primed``:
    the generator has drawn a 32-bit number before the hand-over, so it holds
    a half of its last output (has_uint32), which must come first."""
    rnd = random.Random(7)
    per_path = dict.fromkeys(["none", "lemire32", "raw32", "lemire64"], 0)
    differ = 0
    for seed in range(200):
        ours = np.random.Generator(np.random.PCG64(seed))
        numpy = np.random.Generator(np.random.PCG64(seed))
        if primed:
            assert int(ours.integers(0, 10)) == int(numpy.integers(0, 10))
            assert ours.bit_generator.state["has_uint32"] == 1
        draws = UniformIntegers(ours)
        for n in bounds(rnd, 1000):
            got, want = draws.below(n), int(numpy.integers(0, n))
            differ += got != want
            assert 0 <= got < n
            per_path[path_of(n)] += 1
    assert differ == 0
    assert sum(per_path.values()) == 200_000
    # every path ran often (the 64-bit one between 32-bit draws that hold a half)
    assert min(per_path.values()) >= 2_000, per_path


def test_the_rejections_are_numpys():
    """At n = 3 * 2**30 a quarter of the 32-bit draws is rejected: 20,000
    draws there, against NumPy's, leave both generators in the same state
    (the same number of outputs consumed, the rejected ones included)."""
    ours = np.random.Generator(np.random.PCG64(11))
    numpy = np.random.Generator(np.random.PCG64(11))
    draws = UniformIntegers(ours)
    n = 3 * 2 ** 30
    got = [draws.below(n) for _ in range(20_000)]
    want = [int(numpy.integers(0, n)) for _ in range(20_000)]
    assert got == want
    # the next outputs agree too: ours continues where NumPy's stream is
    assert [draws.below(2 ** 40) for _ in range(100)] == \
        [int(numpy.integers(0, 2 ** 40)) for _ in range(100)]


def test_bounds_outside_the_range_are_refused():
    draws = UniformIntegers(np.random.Generator(np.random.PCG64(0)))
    for n in (0, -1, 2 ** 63 + 1):
        with pytest.raises(ValueError, match="1 .. 2\\*\\*63"):
            draws.below(n)
    with pytest.raises(ConfigurationError, match="PCG64"):
        UniformIntegers(np.random.Generator(np.random.MT19937(0)))


def test_a_stream_of_uniform_integers_has_one_owner():
    """The draws run ahead of the generator's state: the simulation hands
    the stream out once, and refuses it to anyone else before or after."""
    sim = Simulation(seed=3)
    draws = sim.uniform_integers("net/a/backoff")
    want = np.random.Generator(np.random.PCG64(np.random.SeedSequence(
        entropy=3, spawn_key=spawn_key("net/a/backoff"))))
    assert [draws.below(32) for _ in range(50)] == [int(want.integers(0, 32)) for _ in range(50)]
    assert "net/a/backoff" in sim.seeds.keys            # recorded with the run's streams
    with pytest.raises(ConfigurationError, match="drawn by a UniformIntegers"):
        sim.rng("net/a/backoff")
    with pytest.raises(ConfigurationError, match="handed out already"):
        sim.uniform_integers("net/a/backoff")
    sim.rng("net/b/backoff")
    with pytest.raises(ConfigurationError, match="handed out already"):
        sim.uniform_integers("net/b/backoff")
