"""Speed of one agent's DPC step against cvxpy (parametrised, same solver)
and DAQP, on the same problems, in the same run.

The problems are the 2 x 300 i-DPC QPs of a nominal DPC closed loop from the
thesis's initial state (N from Algorithm 4.1). One step = build the step's
data (right-hand side), update the solver, solve, extract the plan.
Prints median and 95th percentile per step and the ratios.
Target: at least 3x faster than cvxpy.
"""
from __future__ import annotations

import argparse
import time

import _path  # noqa: F401  (must come before "import dpc")

import cvxpy as cp  # noqa: E402
import daqp  # noqa: E402
import numpy as np  # noqa: E402

import netsim as ns  # noqa: E402
from dpc.casestudy.designs import THESIS_SETTINGS  # noqa: E402
from dpc.casestudy.model import carts_model  # noqa: E402
from dpc.casestudy.params import THESIS_X0_DEVIATION  # noqa: E402
from dpc.mpc import design, qp  # noqa: E402
from dpc.plugin import carts_loop  # noqa: E402


#: cvxpy gets the solver settings ours uses, so only the modelling layer differs.
CLARABEL_SETTINGS = {"equilibrate_enable": False, "iterative_refinement_enable": False,
                     "tol_gap_abs": 1e-8, "tol_gap_rel": 1e-8,
                     "tol_feas": 1e-8}


def record_problems(steps: int) -> list[tuple]:
    """Run the closed loop and keep each agent QP's inputs."""
    calls = []
    original = qp.AgentQP.solve

    def recording(self, x, x_ref, u_ref, coupling, goal=None, u_goal=None):
        calls.append((self, np.array(x), np.array(x_ref), np.array(u_ref), np.array(coupling)))
        return original(self, x, x_ref, u_ref, coupling, goal, u_goal)

    d = design.design(carts_model(), THESIS_SETTINGS)
    qp.AgentQP.solve = recording
    try:
        sim = ns.Simulation(seed=0)
        loop = carts_loop.carts_dpc(sim, d, THESIS_X0_DEVIATION)
        sim.run(steps * d.model.tau_s + 1e-6)
    finally:
        qp.AgentQP.solve = original
    online = {id(a.qp) for a in loop.agents}
    return [c for c in calls if id(c[0]) in online]


def time_ours(problems) -> tuple[np.ndarray, list[float]]:
    times, costs = [], []
    for Q, x, xr, ur, c in problems:
        t0 = time.perf_counter()
        sol = Q.solve(x, xr, ur, c)
        _ = sol.u_plan[0] + Q.agent.K @ (x - sol.x_hat0)
        times.append(time.perf_counter() - t0)
        costs.append(sol.cost)
    return np.array(times), costs


def time_cvxpy(problems) -> tuple[np.ndarray, list[float]]:
    models = {}
    times, costs = [], []
    for Q, x, xr, ur, c in problems:
        if id(Q) not in models:
            z = cp.Variable(Q.nz)
            b_eq = cp.Parameter(Q.n_eq)
            b_in = cp.Parameter(Q.n_ineq)
            H = Q.H.toarray()
            L = np.linalg.cholesky(H + 1e-12 * np.eye(Q.nz))
            prob = cp.Problem(cp.Minimize(cp.sum_squares(L.T @ z)),
                              [Q._Aeq @ z == b_eq, Q._G @ z <= b_in])
            models[id(Q)] = (prob, z, b_eq, b_in)
            b = Q.rhs(x, xr, ur, c)
            b_eq.value, b_in.value = b[:Q.n_eq], b[Q.n_eq:]
            prob.solve(solver=cp.CLARABEL, **CLARABEL_SETTINGS)  # compile once, untimed
        prob, z, b_eq, b_in = models[id(Q)]
        t0 = time.perf_counter()
        b = Q.rhs(x, xr, ur, c)
        b_eq.value, b_in.value = b[:Q.n_eq], b[Q.n_eq:]
        prob.solve(solver=cp.CLARABEL, **CLARABEL_SETTINGS)
        zz = z.value
        _ = zz[Q.n * (Q.N + 1):Q.n * (Q.N + 1) + Q.m]
        times.append(time.perf_counter() - t0)
        costs.append(Q.cost_of(zz))
    return np.array(times), costs


def time_daqp(problems) -> tuple[np.ndarray, list[float]]:
    models = {}
    times, costs = [], []
    for Q, x, xr, ur, c in problems:
        H, f, A, upper, lower = Q.dense_problem(x, xr, ur, c)
        sense = np.zeros(len(upper), dtype=np.int32)
        sense[:Q.n_eq] = 5
        if id(Q) not in models:
            m = daqp.Model()
            m.setup(H, f, A, upper, lower, sense)
            models[id(Q)] = m
        m = models[id(Q)]
        t0 = time.perf_counter()
        b = Q.rhs(x, xr, ur, c)
        lo = lower.copy()
        lo[:Q.n_eq] = b[:Q.n_eq]
        m.update(bupper=b, blower=lo)
        zz, fval, flag, info = m.solve()
        times.append(time.perf_counter() - t0)
        costs.append(Q.cost_of(np.asarray(zz)))
    return np.array(times), costs


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=300)
    args = parser.parse_args()
    problems = record_problems(args.steps)
    Q = problems[0][0]
    print(f"{len(problems)} i-DPC QPs, N = {Q.N}: {Q.nz} variables, {Q.n_eq} equalities, "
          f"{Q.n_ineq} inequalities")
    ours, c0 = time_ours(problems)
    cvx, c1 = time_cvxpy(problems)
    dq, c2 = time_daqp(problems)
    gap_cvx = max(abs(a - b) / max(1, abs(a)) for a, b in zip(c0, c1))
    gap_dq = max(abs(a - b) / max(1, abs(a)) for a, b in zip(c0, c2))
    rows = (("netsim/dpc (Clarabel, updated)", ours), ("cvxpy (parametrised, Clarabel)", cvx),
            ("DAQP (model reused)", dq))
    for label, t in rows:
        print(f"{label:32s}: median {1e3 * np.median(t):7.3f} ms, "
              f"p95 {1e3 * np.percentile(t, 95):7.3f} ms")
    print(f"speed-up over cvxpy: median {np.median(cvx) / np.median(ours):.2f}x, "
          f"p95 {np.percentile(cvx, 95) / np.percentile(ours, 95):.2f}x (target >= 3x)")
    print(f"DAQP vs ours: DAQP is {np.median(ours) / np.median(dq):.2f}x faster at the median")
    print(f"largest relative cost difference: cvxpy {gap_cvx:.1e}, DAQP {gap_dq:.1e}")


if __name__ == "__main__":
    main()
