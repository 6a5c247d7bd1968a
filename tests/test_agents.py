"""M agents on a spring graph (issue 15, point 4): the per-agent design
(dpc/mpc/local.py) against the thesis's global one, its feasibility for
chains and rings up to 50 agents, and why the thesis's calE fails from
three agents on."""
from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from dpc.casestudy.designs import AGENTS_SETTINGS, ROBUST_SETTINGS, THESIS_SETTINGS
from dpc.casestudy.model import carts_model
from dpc.casestudy.params import CaseStudy, GraphSpec
from dpc.mpc import local
from dpc.mpc.design import design
from netsim import ConfigurationError
from netsim.core.threads import blas_threads


def _model(kind: str, M: int, **graph):
    return carts_model(CaseStudy(masses_kg=(0.2,) * M, graph=GraphSpec(kind=kind, **graph)))


def _design(model, settings):
    with blas_threads(1):
        return design(model, settings)


# -- the per-agent design is the thesis's for two agents --------------------------------------
@pytest.mark.parametrize("settings", [THESIS_SETTINGS, ROBUST_SETTINGS, AGENTS_SETTINGS],
                         ids=["nominal", "robust", "agents"])
def test_per_agent_design_is_the_global_one_for_two_agents(settings):
    """Each agent's neighbourhood is the whole system: K_aux and P0 are the
    global LMIs' own, bit for bit; l is the least solution of the rows,
    which the global LP (Clarabel, tolerance 1e-9) meets to 1e-9 relative;
    every set follows to 1e-9 of its size or calE's (E = calE - tube is a
    difference: robust DPC's velocity side is 0.78 of calE's 73 mm/s)."""
    per_agent = _design(carts_model(), settings)
    whole = _design(carts_model(), dataclasses.replace(settings, scope="global"))
    assert per_agent.feasible and whole.feasible
    assert per_agent.settings.scope == "agents" and whole.settings.scope == "global"
    np.testing.assert_array_equal(per_agent.kaux.K, whole.kaux.K)
    for a, g in zip(per_agent.agents, whole.agents):
        np.testing.assert_array_equal(a.P0, g.P0)
        np.testing.assert_array_equal(a.F_ii, g.F_ii)
    np.testing.assert_allclose(per_agent.l, whole.l, rtol=1e-9, atol=0)
    np.testing.assert_allclose(per_agent.M_P, whole.M_P, rtol=1e-12, atol=1e-15)
    assert per_agent.terminal_scale == pytest.approx(whole.terminal_scale, rel=1e-9)
    for a, g in zip(per_agent.agents, whole.agents):
        assert a.Z.A.shape == g.Z.A.shape
        np.testing.assert_allclose(a.Z.A, g.Z.A, rtol=1e-12, atol=1e-15)
        scale = float(np.max(g.cal_e.upper))
        for name in ("cal_e", "Z", "E", "X_hat", "U_hat", "X_f"):
            s, t = getattr(a, name), getattr(g, name)
            ext_s, ext_t = s.axis_extents()[1], t.axis_extents()[1]
            np.testing.assert_allclose(ext_s, ext_t, rtol=1e-9, atol=1e-9 * scale, err_msg=name)


def test_scaling_factors_are_the_least_solution_of_their_rows():
    """Two agents, hand-made rows: agent 1 needs 0.5 l2 + 1 <= 0.9 l1 and
    agent 2 0.4 l1 + 2 <= 0.9 l2; the least solution solves both with
    equality: l1 = (0.5 l2 + 1)/0.9, l2 = (0.4 l1 + 2)/0.9."""
    C = np.array([[0.0, 0.5], [0.4, 0.0]])
    sc = local.scaling_agents(C, [0, 1], np.array([1.0, 2.0]), margin=0.1)
    l1 = (1 / 0.9 + 0.5 * 2 / 0.81) / (1 - 0.5 * 0.4 / 0.81)
    l2 = (0.4 * l1 + 2) / 0.9
    assert sc.feasible
    np.testing.assert_allclose(sc.l, [l1, l2], rtol=1e-13)
    grow = local.scaling_agents(np.array([[0.0, 1.0], [1.0, 0.0]]), [0, 1], np.zeros(2), 0.05)
    assert not grow.feasible
    assert grow.growth == pytest.approx(1 / 0.95, rel=1e-6)


# -- why the thesis's calE fails from M = 3 ----------------------------------------------------
def test_thesis_cal_e_fails_for_an_agent_with_two_neighbours():
    """With the thesis's settings the middle cart of three cannot hold its
    two neighbours' tubes: its velocity facet needs 1.451 of calE (0.950
    allowed), 0.637 of it in the first step whatever K_aux (0.045 mm/s per
    mm or mm/s of each neighbour's 100 mm, 40 mm/s box, over 40 mm/s, over
    1 - alpha)."""
    d = _design(_model("chain", 3), THESIS_SETTINGS)
    assert not d.feasible
    head = d.problems[0]
    assert head.startswith("scaling factors l (4.6): no l fits the tubes in calE "
                           "(shape [100.0, 40.0, 100.0, 40.0])")
    assert "grows 1.28" in head
    assert d.problems[1] == ("agent 2: facet vx [mm/s]+: its neighbours' tubes take 1.451 of "
                             "calE with equal l (at most 0.950: over by 0.501); 0.637 of it in "
                             "the first step, whatever K_aux")
    # the first-step share by hand: both neighbours' A_ij map the box into velocity
    Ab, _ = d.model.blocks()
    first = sum(np.abs(Ab[1][j][1]) @ np.array([100, 40, 100, 40]) for j in (0, 2))
    assert first / 40 / 0.99 == pytest.approx(0.637, abs=5e-4)


# -- feasible for chains and rings up to 50 ----------------------------------------------------
@pytest.mark.parametrize("kind,M", [("chain", 2), ("chain", 5), ("chain", 10), ("chain", 20),
                                    ("chain", 50), ("ring", 5), ("ring", 10), ("ring", 20),
                                    ("ring", 50)])
def test_agents_design_is_feasible(kind, M):
    d = _design(_model(kind, M), AGENTS_SETTINGS)
    assert d.feasible, d.problems
    assert len(d.agents) == M
    assert d.kaux.rho_F < 1 and max(d.kaux.rho_Fii) < 1
    assert d.terminal.margin > 0
    np.testing.assert_array_equal(d.l, np.ones(M))   # no noise: the least l is l_min
    assert (d.M_P.sum(axis=1) + 1).max() < 0.95       # every agent's small gain
    ends = 1 if kind == "chain" else 2
    assert [len(n) for n in d.neighbours] == ([ends] + [2] * (M - 2) + [ends] if M > 2
                                              else [1, 1])


def test_a_ring_of_two_is_refused():
    with pytest.raises(ConfigurationError, match="a ring needs at least 3 carts, got 2"):
        _model("ring", 2)
