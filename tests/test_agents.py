"""M agents on a spring graph (issue 15, point 4): the per-agent design
(dpc/mpc/local.py) against the thesis's global one, its feasibility for
chains and rings up to 50 agents, and why the thesis's calE fails from
three agents on."""
from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from dpc.casestudy.carts import SpringGraph
from dpc.casestudy.designs import AGENTS_SETTINGS, ROBUST_SETTINGS, THESIS_SETTINGS
from dpc.casestudy.model import carts_model
from dpc.casestudy.params import CaseStudy, GraphSpec
from dpc.mpc import local
from dpc.mpc.design import design
from netsim import ConfigurationError
from netsim.experiments import ExperimentError, validate
from netsim.experiments.runner import run_experiment
from netsim.core.threads import blas_threads


ROOT = Path(__file__).resolve().parents[1]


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


# -- grids: up to four neighbours an agent -------------------------------------------------
def _lattice_neighbours(n: int) -> list[list[int]]:
    """The neighbours of each cart of an n x n grid numbered row by row, from
    the lattice alone: the carts left, right, above and below."""
    out = []
    for r in range(n):
        for c in range(n):
            out.append(sorted(rr * n + cc for rr, cc in ((r - 1, c), (r + 1, c), (r, c - 1),
                                                         (r, c + 1))
                              if 0 <= rr < n and 0 <= cc < n))
    return out


#: What the grids' designs measured (AGENTS_SETTINGS): the thesis's M^P
#: (sufficient only) is Hurwitz up to 3 x 3 and not from 4 x 4 on, where the
#: per-facet test decides; its largest real eigenvalue.
GRID_MP_EIG = {2: -0.2809, 3: -0.0094, 4: 0.1202, 5: 0.1923}


@pytest.mark.parametrize("n", [2, 3, 4, 5])
def test_grid_designs_are_feasible(n):
    """n x n grids with AGENTS_SETTINGS: every agent's neighbours are its
    lattice neighbours (2 at a corner, 3 on an edge, 4 inside: (n - 2)^2 of
    them); a horizontal spring couples the x axis only and a vertical one y
    only (a spring at its rest length has no stiffness across it); the design
    is feasible with l = 1 although an agent with four neighbours has
    sum_j mu_ij = 1.365 (0.719 with two, 1.042 with three): mu_ij is the
    support's maximum over the facets, the per-facet rows are what must hold
    (below 0.95), and from 4 x 4 on the thesis's M^P test fails."""
    M = n * n
    d = _design(_model("grid", M, rows=n), AGENTS_SETTINGS)
    assert d.feasible, d.problems
    expected = _lattice_neighbours(n)
    assert [sorted(nb) for nb in d.neighbours] == expected
    counts = [len(nb) for nb in expected]
    assert counts.count(4) == (n - 2) ** 2 and counts.count(2) == 4
    assert counts.count(3) == 4 * (n - 2)
    Ab, _ = d.model.blocks()
    x_axis, y_axis = [0, 1], [2, 3]   # (x, vx), (y, vy)
    for i, nb in enumerate(expected):
        for j in nb:
            across = y_axis if abs(i - j) == 1 else x_axis   # same row: a horizontal spring
            assert np.all(Ab[i][j][np.ix_(across, range(4))] == 0), (i, j)
            assert np.all(Ab[i][j][np.ix_(range(4), across)] == 0), (i, j)
            assert np.any(Ab[i][j] != 0), (i, j)
    np.testing.assert_array_equal(d.l, np.ones(M))
    assert d.kaux.rho_F <= 0.8 and max(d.kaux.rho_Fii) < 0.8
    assert d.terminal.margin > 0 and d.terminal_scale == pytest.approx(1.0)
    mu = d.M_P.sum(axis=1) + 1.0      # sum_j mu_ij (M^P's diagonal is -1)
    for k, want in ((2, 0.7191), (3, 1.0418), (4, 1.3645)):
        got = [mu[i] for i in range(M) if counts[i] == k]
        assert len(got) == counts.count(k)
        if got:
            np.testing.assert_allclose(got, want, atol=2e-4, err_msg=f"{k} neighbours")
    eig = float(np.max(np.real(np.linalg.eigvals(d.M_P))))
    assert eig == pytest.approx(GRID_MP_EIG[n], abs=2e-4)
    hurwitz_note = [t for t in d.notes if t.startswith("M^P =")]
    assert bool(hurwitz_note) == (eig >= 0) == (n >= 4)


def test_a_ring_of_two_is_refused():
    with pytest.raises(ConfigurationError, match="a ring needs at least 3 carts, got 2"):
        _model("ring", 2)


# -- the file format --------------------------------------------------------------------------
HEAD = "name: t\nduration_s: 1\nsetup:\n  kind: dpc_carts\n"


def _params(tmp_path, body: str):
    path = tmp_path / "agents.yaml"
    path.write_text(HEAD + body)
    return validate(path)[2]


def test_graphs_parse_into_their_springs(tmp_path):
    """chain, ring, grid and explicit edges: the springs and rest positions
    of each, and every spring at its rest length there."""
    cases = {
        "  graph: {kind: chain, agents: 4}\n": [(0, 1), (1, 2), (2, 3)],
        "  graph: {kind: ring, agents: 4}\n": [(0, 1), (1, 2), (2, 3), (3, 0)],
        "  graph: {kind: grid, agents: 6, rows: 2}\n":
            [(0, 1), (1, 2), (3, 4), (4, 5), (0, 3), (1, 4), (2, 5)],
        "  graph:\n    kind: edges\n    agents: 3\n    edges: [[1, 2], [1, 3]]\n"
        "    positions: [[0, 0], [300, 0], [0, 400]]\n": [(0, 1), (0, 2)],
    }
    for body, springs in cases.items():
        p = _params(tmp_path, body)
        case = p.case_study()
        graph = SpringGraph.of(case)
        assert [(s.i, s.j) for s in graph.springs] == springs, body
        assert case.n_agents == p.graph.agents == len(p.x0()) // 4
        rest = graph.equilibrium()
        for s in graph.springs:
            assert np.hypot(*(rest[s.j] - rest[s.i])) == pytest.approx(s.params.l0_mm), body
    grid = SpringGraph.of(_params(tmp_path, "  graph: {kind: grid, agents: 6, rows: 2}\n")
                          .case_study())
    np.testing.assert_allclose(grid.equilibrium()[4], [500.0, -500.0])
    edges = SpringGraph.of(_params(tmp_path, list(cases)[3]).case_study())
    assert [s.params.l0_mm for s in edges.springs] == [300.0, 400.0]


def test_a_file_without_graph_is_the_thesis_system(tmp_path):
    p = _params(tmp_path, "")
    assert p.graph.agents == 2 and p.case_study() == CaseStudy()
    assert p.x0() == [0, 0, 0, 0, 240, 0, -240, 0]


def test_start_and_masses_per_agent(tmp_path):
    p = _params(tmp_path, "  graph: {kind: chain, agents: 3}\n"
                          "  start: [[10, -10], [0, 0], [5, 6]]\n"
                          "  case: {masses_kg: [0.2, 0.3, 0.25]}\n")
    assert p.x0() == [10, 0, -10, 0, 0, 0, 0, 0, 5, 0, 6, 0]
    assert p.case_study().masses_kg == (0.2, 0.3, 0.25)


BAD = {
    "edge_agent": ("  graph:\n    kind: edges\n    agents: 3\n    edges: [[1, 2], [2, 7]]\n"
                   "    positions: [[0, 0], [1, 0], [2, 0]]\n",
                   8, "setup.graph.edges", "edge 2 [2, 7]: agent 7 is not one of the 3 agents"),
    "not_connected": ("  graph:\n    kind: edges\n    agents: 4\n    edges: [[1, 2], [3, 4]]\n"
                      "    positions: [[0, 0], [1, 0], [2, 0], [3, 0]]\n",
                      5, "setup.graph", "agents 3, 4 are not joined to agent 1"),
    "self_edge": ("  graph:\n    kind: edges\n    agents: 2\n    edges: [[1, 1]]\n"
                  "    positions: [[0, 0], [1, 0]]\n",
                  8, "setup.graph.edges", "joins agent 1 to itself"),
    "edges_without_positions": ("  graph:\n    kind: edges\n    agents: 2\n    edges: [[1, 2]]\n",
                                5, "setup.graph", "needs edges and the agents' rest positions"),
    "ring_of_two": ("  graph: {kind: ring, agents: 2}\n", 5, "setup.graph",
                    "a ring needs at least 3 agents, got 2"),
    "grid_rows": ("  graph: {kind: grid, agents: 5, rows: 2}\n", 5, "setup.graph",
                  "rows that divide the 5 agents"),
    "start_length": ("  graph: {kind: chain, agents: 3}\n  start: [[1, 2], [3, 4]]\n", 6,
                     "setup.start", "one (x, y) per agent (3), got 2"),
    "x0_length": ("  graph: {kind: chain, agents: 3}\n"
                  "  x0_deviation: [0, 0, 0, 0, 240, 0, -240, 0]\n",
                  6, "setup.x0_deviation", "12 values"),
    "masses_length": ("  graph: {kind: chain, agents: 3}\n  case:\n    masses_kg: [0.2, 0.2]\n",
                      7, "setup.case.masses_kg", "one mass per agent (3), got 2"),
    "goals_length": ("  graph: {kind: chain, agents: 3}\n  goals:\n    times_s: [0]\n"
                     "    positions: [[[0, 0], [0, 0]]]\n",
                     8, "setup.goals.positions", "entry 0: one (x, y) per agent (3), got 2"),
    "positions_length": ("  graph:\n    kind: edges\n    agents: 3\n    edges: [[1, 2], [2, 3]]\n"
                         "    positions: [[0, 0], [1, 0]]\n",
                         9, "setup.graph.positions", "one (x, y) per agent (3), got 2"),
    "unknown_kind": ("  graph: {kind: star, agents: 3}\n", 5, "setup.graph.kind", "chain"),
}


@pytest.mark.parametrize("name", sorted(BAD))
def test_bad_graphs_are_refused_at_their_line(tmp_path, name):
    body, line, field, words = BAD[name]
    path = tmp_path / f"{name}.yaml"
    path.write_text(HEAD + body)
    with pytest.raises(ExperimentError) as err:
        validate(path)
    found = [i for i in err.value.issues if i.field == field and words in i.message]
    assert found, err.value.issues
    assert found[0].line == line, found
    assert str(found[0]).startswith(f"{path}:{line}:")


# -- a short run of five agents ---------------------------------------------------------------
def test_five_agents_keep_their_constraints(tmp_path):
    """experiments/agents/chain_5.yaml for 6 s (30 steps of tau = 0.2 s per
    agent): every agent's true state checked against its tube at each of its
    30 plans, none outside; no bound violated; no infeasible QP."""
    m = run_experiment(ROOT / "experiments/agents/chain_5.yaml", tmp_path / "out",
                       overrides={("duration_s",): 6.0, ("outputs", "figures"): False},
                       progress=False)
    assert len(m["agents"]) == 5
    assert m["qp"]["solves"] == m["qp"]["steps"] == 5 * 30
    assert m["qp"]["infeasible"] == m["qp"]["fallbacks"] == 0
    for name, a in m["agents"].items():
        assert a["tube"]["checked"] == 30 and a["tube"]["unchecked"] == 0, name
        assert a["tube"]["exits"] == 0, name
        for kind in ("position", "velocity", "force"):
            assert a["violations"][kind]["count"] == 0, (name, kind)
            assert a["violations"][kind]["samples"] > 0, (name, kind)
        assert a["missing_references"] == 0, name
    assert m["max_violation"] == {"position_mm": 0.0, "velocity_mm_s": 0.0, "force_mN": 0.0}


# -- delays and losses on the links between agents --------------------------------------------
class _Agent:
    def __init__(self):
        self.F_ii = 0.5 * np.eye(1)
        self.A_ij = {1: np.eye(1)}


def test_neighbour_references_count_late_and_lost_updates():
    """By hand: agent 0 with neighbour 1, horizon 2, initial references 1.0
    for steps 0 and 1. Step 2's update comes in time, step 3's is lost, step
    4's comes after step 3 needed it (late)."""
    from dpc.mpc.references import InitialReferences, NeighbourReferences

    class D:
        agents = [_Agent(), _Agent()]

    refs = NeighbourReferences(D(), 0, InitialReferences(2, [np.ones((2, 1))] * 2,
                                                         [np.zeros((2, 1))] * 2))
    refs.receive(1, 2, np.array([2.0]))
    np.testing.assert_array_equal(refs.window(1, 2)[1][:, 0], [1.0, 2.0])   # steps 1, 2
    # step 3's update is lost: step 2 (k = 2) needs 2, 3 -> 3 extrapolated from 2
    np.testing.assert_array_equal(refs.window(2, 2)[1][:, 0], [2.0, 1.0])
    # step 4 needed at k = 3 before its update: extrapolated from the guess of 3
    np.testing.assert_array_equal(refs.window(3, 2)[1][:, 0], [1.0, 0.5])
    refs.receive(1, 4, np.array([4.0]))                                       # late
    np.testing.assert_array_equal(refs.window(4, 2)[1][:, 0], [4.0, 2.0])    # 5 guessed
    c = refs.counts()
    assert (c["received"], c["extrapolated"], c["late"], c["never_arrived"]) == (2, 3, 1, 2)
    assert c["stale_steps"] == 3          # k = 2, 3 and 4 used a guess
    assert c["by_neighbour"] == {"agent2": {"received": 2, "extrapolated": 3, "late": 1,
                                            "never_arrived": 2}}


def test_neighbour_references_keep_only_the_steps_a_window_can_ask_for():
    """Windows k = 0 .. 9 of horizon 2 keep steps k - 1 .. k + 1 of the
    neighbour's references (k only grows: older ones are never asked again);
    an update for a long past step is counted but not kept."""
    from dpc.mpc.references import InitialReferences, NeighbourReferences

    class D:
        agents = [_Agent(), _Agent()]

    refs = NeighbourReferences(D(), 0, InitialReferences(2, [np.ones((2, 1))] * 2,
                                                         [np.zeros((2, 1))] * 2))
    for k in range(10):
        refs.window(k, 2)
        assert sorted(refs.known[1]) == list(range(max(0, k - 1), k + 2))
    refs.receive(1, 3, np.array([3.0]))          # step 3 was guessed at k = 2: late
    assert sorted(refs.known[1]) == [8, 9, 10]
    c = refs.counts()
    assert (c["received"], c["extrapolated"], c["late"]) == (1, 9, 1)


def test_lossy_links_are_counted_in_the_metrics(tmp_path):
    """chain_5_lossy_links.yaml for 4 s (20 steps per agent): every step an
    agent sends its update to each neighbour (8 links of the chain's 4
    springs, 160 updates); what arrived is at most what the network
    delivered, and the losses and late arrivals show up as extrapolated
    references."""
    m = run_experiment(ROOT / "experiments/agents/chain_5_lossy_links.yaml", tmp_path / "out",
                       overrides={("duration_s",): 4.0, ("outputs", "figures"): False},
                       progress=False)
    net = m["packets"]["links"]
    assert net["sent"] == 160
    assert net["dropped"] > 0 and net["delivered"] + net["dropped"] <= 160
    refs = [a["references"] for a in m["agents"].values()]
    assert sum(r["received"] for r in refs) <= net["delivered"]
    assert sum(r["late"] for r in refs) > 0 and sum(r["never_arrived"] for r in refs) > 0
    for r, a in zip(refs, m["agents"].values()):
        assert r["extrapolated"] == r["late"] + r["never_arrived"] == a["missing_references"]
        assert set(r["by_neighbour"]) <= {f"agent{j}" for j in range(1, 6)}
        assert sum(n["received"] for n in r["by_neighbour"].values()) == r["received"]
        assert a["tube"]["checked"] == 20


# -- a start drawn per run (setup.random_start) -----------------------------------------------
def test_random_start_draws_from_the_run_seed(tmp_path):
    """The draw is the run's stream ``setup.random_start``: the same seed the
    same start, another seed another; uniform draws stay inside the box
    around ``start``, corner draws sit on its corners (|d| = half-width on
    both axes); x0() without a generator refuses."""
    from netsim import Simulation
    from dpc.plugin.setups import RANDOM_START_STREAM

    body = ("  graph: {kind: chain, agents: 4}\n  start: [[10, 0], [0, 0], [0, 0], [0, -5]]\n"
            "  random_start: {half_mm: [30, 20]}\n")
    p = _params(tmp_path, body)
    with pytest.raises(ValueError, match="needs its generator"):
        p.x0()
    xs = [np.array(p.x0(Simulation(seed=s).rng(RANDOM_START_STREAM))).reshape(4, 4)
          for s in (7, 7, 8)]
    np.testing.assert_array_equal(xs[0], xs[1])
    assert not np.array_equal(xs[0], xs[2])
    start = np.array([[10, 0], [0, 0], [0, 0], [0, -5]], float)
    draws = np.array([p.x0(Simulation(seed=s).rng(RANDOM_START_STREAM)) for s in range(50)]
                     ).reshape(50, 4, 4)
    d = draws[:, :, [0, 2]] - start
    assert np.all(draws[:, :, [1, 3]] == 0)                   # at rest
    assert np.all(np.abs(d) <= [30, 20]) and np.abs(d).max(axis=(0, 1)) == \
        pytest.approx([30, 20], rel=0.1)                       # 200 draws fill the box
    corners = _params(tmp_path, body.replace("20]}", "20], corners: true}"))
    c = np.array([corners.x0(Simulation(seed=s).rng(RANDOM_START_STREAM)) for s in range(50)]
                 ).reshape(50, 4, 4)[:, :, [0, 2]] - start
    np.testing.assert_allclose(np.abs(c), np.broadcast_to([30, 20], c.shape), rtol=0, atol=1e-12)
    signs = {tuple(v) for v in np.sign(c).reshape(-1, 2)}
    assert signs == {(1, 1), (1, -1), (-1, 1), (-1, -1)}


@pytest.mark.parametrize("body,line,sub,words", [
    ("  random_start: {half_mm: [-1, 5]}\n", 5, "half_mm", "half-widths must be >= 0"),
    ("  random_start: {half_mm: [0, 0]}\n", 5, "half_mm", "one of them > 0"),
    ("  x0_deviation: [0, 0, 0, 0, 0, 0, 0, 0]\n  random_start: {half_mm: [1, 1]}\n", 6, "",
     "give random_start or x0_deviation, not both"),
])
def test_bad_random_starts_are_refused_at_their_line(tmp_path, body, line, sub, words):
    path = tmp_path / "bad.yaml"
    path.write_text(HEAD + body)
    with pytest.raises(ExperimentError) as err:
        validate(path)
    field = "setup.random_start" + (f".{sub}" if sub else "")
    found = [i for i in err.value.issues if i.field == field and words in i.message]
    assert found and found[0].line == line, err.value.issues


def test_a_run_starts_where_its_seed_draws(tmp_path):
    """A 0.4 s run of chain_5.yaml with a random start around the rest
    positions: the metrics' initial positions are the draw of the run's seed."""
    from netsim import Simulation
    from dpc.plugin.setups import RANDOM_START_STREAM

    over = {("duration_s",): 0.4, ("outputs", "figures"): False,
            ("setup", "start"): None, ("setup", "random_start"): {"half_mm": [60, 60]}}
    m = run_experiment(ROOT / "experiments/agents/chain_5.yaml", tmp_path / "out", seed=11,
                       overrides=over, progress=False)
    _, _, p = validate(ROOT / "experiments/agents/chain_5.yaml", over)
    want = np.array(p.x0(Simulation(seed=11).rng(RANDOM_START_STREAM))).reshape(5, 4)
    got = [[a["axes"]["x"]["initial_mm"], a["axes"]["y"]["initial_mm"]]
           for a in m["agents"].values()]
    np.testing.assert_allclose(got, want[:, [0, 2]], rtol=0, atol=1e-9)
    assert not np.allclose(got, [[100, -100], [0, 0], [-80, 60], [0, 0], [120, 80]])
    assert m["qp"]["infeasible"] == 0


def test_the_agents_sweep_files_validate():
    """The M-agent sweeps of docs/dpc.md ("M agents: sweeps") validate, every
    variant applied to its experiment file (the sweeps themselves are run by
    hand: minutes each)."""
    from netsim.cli import main

    files = sorted((ROOT / "experiments" / "sweeps").glob("agents_*.yaml"))
    assert [f.name for f in files] == ["agents_chain5_adversarial.yaml",
                                       "agents_chain5_links.yaml",
                                       "agents_chain5_no_links.yaml",
                                       "agents_chain5_noise.yaml",
                                       "agents_chain5_outside.yaml",
                                       "agents_chain5_starts.yaml", "agents_ring20_corners.yaml",
                                       "agents_ring20_starts.yaml",
                                       "agents_tube_chain.yaml",
                                       "agents_tube_chain5_corners.yaml"]
    for f in files:
        assert main(["sweep", str(f), "--dry-run"]) == 0, f


# -- robust DPC (chapter 5) for M > 2 ---------------------------------------------------------
def test_robust_design_for_three_carts_needs_the_agents_cal_e():
    """6.4's robust settings (calE (100 mm, 40 mm/s)) fail on a chain of three
    for the reason nominal DPC's do (the middle cart's vx facet, 1.451 of
    calE); with the M-agent calE (20 mm, 40 mm/s) and decay 0.8 the design is
    feasible, l above 1 being the noise's share (|w| <= 2 mm, |v| <= 0.5 mm),
    the end carts alike."""
    bad = _design(_model("chain", 3), ROBUST_SETTINGS)
    assert not bad.feasible
    assert bad.problems[1].startswith("agent 2: facet vx [mm/s]+: its neighbours' tubes take "
                                      "1.451 of calE")
    ok = _design(_model("chain", 3), dataclasses.replace(
        ROBUST_SETTINGS, cal_e_shape=AGENTS_SETTINGS.cal_e_shape,
        kaux_decay=AGENTS_SETTINGS.kaux_decay))
    assert ok.feasible, ok.problems
    np.testing.assert_allclose(ok.l, [1.3733, 1.5947, 1.3733], atol=2e-4)
    assert ok.l[0] == pytest.approx(ok.l[2], rel=1e-5)   # mirror images, to the LMIs' tolerance
    assert ok.terminal_scale == pytest.approx(0.6712, abs=2e-4)


def test_the_agents_sweep_table_counts_by_run():
    """dpc.plugin.agents_sweep's cells from two hand-made runs (and a failed
    one): totals, the runs where a count is not zero, the worst run."""
    from dpc.plugin.agents_sweep import column

    def run(infeasible, exits, v_excess, final, x0):
        r = {"status": "ok", "metric.qp.infeasible": infeasible, "metric.qp.fallbacks": 0,
             "metric.max_violation.position_mm": 0.0,
             "metric.max_violation.velocity_mm_s": v_excess,
             "metric.max_violation.force_mN": 0.0, "metric.settling_time_s": 4.0,
             "wall.run.wall_s": 1.0, "wall.run.setup_wall_s": 0.5}
        for i, (e, f, x) in enumerate(zip(exits, final, x0), start=1):
            a = f"metric.agents.agent{i}."
            r.update({a + "tube.exits": e, a + "tube.checked": 10, a + "tube.unchecked": 0,
                      a + "tube.used": 0.5, a + "steady.max_mm": f,
                      a + "references.extrapolated": 1, a + "references.never_arrived": 0,
                      a + "axes.x.initial_mm": x, a + "axes.y.initial_mm": 0.0})
        return r

    rows = [run(3, [1, 2], 0.0, [1e-9, 2e-9], [90, -10]),
            run(0, [0, 0], 1.5, [5e-9, 1e-9], [20, -95]),
            {"status": "failed", "error": "SetupError: Algorithm 4.1"}]
    c = column(rows)
    assert c["runs ok / failed"] == "2 / 1" and c["failed runs"] == \
        "1 x SetupError: Algorithm 4.1"
    assert c["QP infeasible (all agents)"] == "3 (runs > 0: 1; worst 3)"
    assert c["tube exits (sum over agents)"] == "3 (runs > 0: 1; worst 3)"
    assert c["tube checks / unchecked"] == "40 / 0"
    assert c["velocity bound exceeded"] == "runs > 0: 1; worst 1.5 mm/s"
    assert c["final error: largest abs p from 20 s, mm"] == "median 3.5e-09; worst 5e-09"
    assert c["largest start abs p0, mm"] == "90-95"
    assert c["wall per run, s (median; of it set-up)"] == "1.50; 0.50"
