"""The QP backends solve the same problems: every QP of thesis runs (the
agents', Algorithm 4.1's, tube DPC's initial references with their
infeasible bisection steps) is re-solved by DAQP on the condensed problem,
as the runs use it, and by Clarabel on the sparse problem at a tight
tolerance (the reference); the plans agree to 1e-6 and so do the verdicts."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml

from dpc.mpc import design as design_module
from dpc.mpc import qp, tube_design
from dpc.mpc.qp_backends import DaqpQP, SparseMatVec, qp_backend_registry
from netsim.experiments.runner import run_experiment

THESIS = Path(__file__).resolve().parents[1] / "experiments" / "thesis"
#: Clarabel's tolerances for the reference plans, tightest first: at the run
#: tolerance (1e-8) an interior point stops up to 1e-4 (relative) away from
#: the optimum of these flat costs; at 1e-12 it is within 1e-8 of DAQP's vertex.
REFERENCE_TOLS = (1e-12, 1e-10, 1e-8)
PLAN_TOL = 1e-6


def _record(file: str, tmp: Path, extra=None) -> list[tuple]:
    """Every AgentQP solve of a run of ``file``: (problem, inputs)."""
    calls = []
    original = qp.AgentQP.solve

    def recording(self, x, x_ref, u_ref, coupling, goal=None, u_goal=None):
        calls.append(((self.agent, self.N, self.terminal, self.free_first_input),
                      tuple(None if a is None else np.array(a)
                            for a in (x, x_ref, u_ref, coupling, goal, u_goal))))
        return original(self, x, x_ref, u_ref, coupling, goal, u_goal)

    qp.AgentQP.solve = recording
    try:
        run_experiment(THESIS / file, tmp, 0, {("outputs", "figures"): False,
                                               ("outputs", "mcap"): False}, progress=False)
        if extra is not None:
            extra()
    finally:
        qp.AgentQP.solve = original
    return calls


def _compare(calls: list[tuple]) -> dict[str, float]:
    """Re-solve each problem with both backends; the largest differences."""
    models: dict[tuple, qp.AgentQP] = {}
    worst_plan = worst_cost = 0.0
    infeasible = loosened = 0

    def model(key: tuple, backend: str, tol: float) -> qp.AgentQP:
        k = (id(key[0]),) + key[1:] + (backend, tol)
        if k not in models:
            agent, N, terminal, free = key
            models[k] = qp.AgentQP(agent, N, terminal, free_first_input=free, backend=backend,
                                   tol=tol)
        return models[k]

    for key, args in calls:
        a = model(key, "daqp", 1e-8).solve(*args)
        for tol in REFERENCE_TOLS:
            # near the origin (plans of 1e-4 mm) a relative 1e-12 can be out
            # of reach: Clarabel then says so, and a looser reference decides
            r = model(key, "clarabel", tol).solve(*args)
            if r.status != "InsufficientProgress":
                break
            loosened += 1
        fast = model(key, "daqp", 1e-8)
        assert a.ok == r.ok, (a.status, r.status)
        if not a.ok:
            infeasible += 1
            assert a.status == r.status == "PrimalInfeasible"
            continue
        scale = max(1.0, float(np.max(np.abs(r.z))))
        worst_plan = max(worst_plan, float(np.max(np.abs(a.z - r.z))) / scale)
        worst_cost = max(worst_cost, abs(a.cost - r.cost) / max(1.0, abs(r.cost)))
        if args[4] is None:   # (a goal moves the terminal rows: rhs alone is not the problem)
            # DAQP's plan is feasible for the sparse problem itself, its equalities too
            assert fast.max_violation(a.z, fast.rhs(*args[:4])) <= 1e-6 * scale
    return {"plan": worst_plan, "cost": worst_cost, "infeasible": infeasible, "n": len(calls),
            "loosened": loosened}


def _tube_bisection(file: str):
    """Tube DPC's initial references from the run's start, recomputed (the
    run finds them memoised or on disk): a bisection over horizons, with
    infeasible ones."""
    def again() -> None:
        d = [d for d in design_module._DESIGNS.values() if isinstance(d, tube_design.TubeDesign)]
        x0 = yaml.safe_load((THESIS / file).read_text())["setup"]["x0_deviation"]
        tube_design.initial_references(d[-1], np.asarray(x0, float))
    return again


@pytest.mark.parametrize("file", ["6_3_dpc_delay_noise.yaml", "6_4_robust_dpc.yaml",
                                  "6_5_robust_path_tracking.yaml", "6_4_tube_dpc.yaml"])
def test_daqp_and_clarabel_give_the_same_plans_on_a_thesis_run(file, tmp_path):
    tube = "tube" in file
    out = _compare(_record(file, tmp_path, _tube_bisection(file) if tube else None))
    print(f"\n{file}: {out['n']} QPs, {out['infeasible']} infeasible by both, largest plan "
          f"difference {out['plan']:.1e} (relative to |z|), cost {out['cost']:.1e}; "
          f"reference loosened {out['loosened']} times")
    assert out["n"] > 300
    assert out["plan"] <= PLAN_TOL
    assert out["cost"] <= PLAN_TOL
    if tube:
        assert out["infeasible"] > 0    # the verdicts were compared on infeasible problems too


def test_an_infeasible_problem_is_reported_with_its_reason():
    """A state far outside every tube: DAQP says PrimalInfeasible, as Clarabel does."""
    from dpc.casestudy.designs import THESIS_SETTINGS
    from dpc.casestudy.model import carts_model
    from dpc.mpc.design import cached_design

    d = cached_design(carts_model(), THESIS_SETTINGS)
    a = d.agents[0]
    N = 5
    sols = [qp.AgentQP(a, N, backend=b).solve(np.full(a.n, 1e4), np.zeros((N, a.n)),
                                              np.zeros((N, a.m)), np.zeros((N, a.n)))
            for b in ("daqp", "clarabel")]
    assert [s.ok for s in sols] == [False, False]
    assert [s.status for s in sols] == ["PrimalInfeasible", "PrimalInfeasible"]


@pytest.mark.parametrize("terminal,x0", [(True, 1e4), (False, 150.0), (False, -120.0)])
def test_an_infeasible_problem_names_its_least_relaxation(terminal, x0):
    """least_relaxation's rows, let out by their amounts, make the problem
    feasible, and by 0.99 of them do not (a smaller L1 relaxation would
    contradict the least one): checked by HiGHS on the dense problem, an
    independent formulation; a feasible problem moves nothing."""
    from scipy.optimize import linprog

    from dpc.casestudy.designs import THESIS_SETTINGS
    from dpc.casestudy.model import carts_model
    from dpc.mpc.design import cached_design

    d = cached_design(carts_model(), THESIS_SETTINGS)
    a = d.agents[0]
    N = 3
    problem = qp.AgentQP(a, N, terminal=terminal)
    args = (np.full(a.n, x0), np.zeros((N, a.n)), np.zeros((N, a.m)), np.zeros((N, a.n)))
    assert not problem.solve(*args).ok
    moved = problem.least_relaxation(*args, d.model.layout.state_labels,
                                     d.model.layout.input_labels)
    assert moved and all(r.amount > 0 for r in moved)
    assert [r.amount for r in moved] == sorted((r.amount for r in moved), reverse=True)
    _, _, A, upper, _ = problem.dense_problem(*args)
    ne = problem.n_eq
    norms = np.linalg.norm(A[ne:], axis=1)

    def feasible(scale: float) -> bool:
        b = upper[ne:].copy()
        for r in moved:
            b[r.row] += scale * r.amount * norms[r.row]
        res = linprog(np.zeros(problem.nz), A_ub=A[ne:], b_ub=b, A_eq=A[:ne], b_eq=upper[:ne],
                      bounds=[(None, None)] * problem.nz, method="highs")
        return res.status == 0

    assert feasible(1.0 + 1e-6) and not feasible(0.99)
    first = moved[0].name
    assert first.startswith("(4.") and " at h = " in first, first
    # a feasible problem: nothing moves
    ok_args = (np.zeros(a.n),) + args[1:]
    assert problem.solve(*ok_args).ok and problem.least_relaxation(*ok_args) == []


def test_the_backend_is_a_design_setting_named_by_registry():
    from dpc.plugin.params import DesignModel

    assert qp_backend_registry.get("daqp") is DaqpQP
    assert DesignModel().settings().qp_backend == "daqp"
    assert DesignModel(qp_backend="clarabel").settings().qp_backend == "clarabel"
    with pytest.raises(ValueError, match="unknown QP backend 'osqp'"):
        DesignModel(qp_backend="osqp")


def test_sparse_matvec_is_scipys_product_bit_for_bit():
    """SparseMatVec skips scipy's dispatch, not its arithmetic: the same bits
    as ``M @ v`` (plans and logs stay byte-identical)."""
    from scipy import sparse

    rng = np.random.default_rng(0)
    for fmt in ("csr", "csc"):
        M = sparse.random(60, 40, density=0.2, format=fmt, random_state=1) * 1e3
        for _ in range(20):
            v = rng.standard_normal(40) * 10.0 ** rng.integers(-6, 6)
            assert np.array_equal(SparseMatVec(M)(v), M @ v)
    with pytest.raises(ValueError):
        SparseMatVec(sparse.random(3, 3, format="coo"))


@pytest.mark.parametrize("N,terminal,free", [(35, True, False), (5, False, True), (1, True, True)])
def test_the_qp_matrices_are_canonical_csc_and_the_dynamics_rows_are_the_model(N, terminal, free):
    """AgentQP builds its matrices from their nonzeros by one conversion each
    (``_Triplets``, 5-8x faster than filling ``lil_matrix`` blocks and stacking
    them, which 658 QPs of nine experiment files matched array for array):
    each must be the canonical CSC matrix of its values (sorted row indices,
    no stored zeros, what ``csc_matrix`` of the dense matrix gives), since a
    product sums a column in stored order and the runs' logs depend on it;
    and the equality rows must be the model's x_{h+1} - A x_h - B u_h,
    written out here from the agent's own A and B."""
    from scipy import sparse

    from dpc.casestudy.designs import THESIS_SETTINGS
    from dpc.casestudy.model import carts_model
    from dpc.mpc.design import cached_design

    d = cached_design(carts_model(), THESIS_SETTINGS)
    checked = 0
    for a in d.agents:
        problem = qp.AgentQP(a, N, terminal, free_first_input=free)
        for name in ("_Aeq", "_G", "A_all"):       # (H, a block_diag, keeps its zeros)
            M = getattr(problem, name)
            ref = sparse.csc_matrix(M.toarray())
            assert M.format == "csc" and M.shape == ref.shape, name
            for part in ("indptr", "indices", "data"):
                assert np.array_equal(getattr(M, part), getattr(ref, part)), (name, part)
            checked += 1
        n, m = a.n, a.m
        nx = n * (N + 1)
        eq = np.zeros((n * N, problem.nz))
        for h in range(N):
            eq[n * h:n * (h + 1), n * (h + 1):n * (h + 2)] = np.eye(n)
            eq[n * h:n * (h + 1), n * h:n * (h + 1)] = -a.A_ii
            eq[n * h:n * (h + 1), nx + m * h:nx + m * (h + 1)] = -a.B_ii
        assert np.array_equal(problem._Aeq.toarray(), eq)
        assert np.array_equal(problem.A_all.toarray()[:n * N], eq)
        assert np.array_equal(problem.A_all.toarray()[n * N:], problem._G.toarray())
    assert checked == 3 * len(d.agents) == 6
