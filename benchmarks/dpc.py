"""Speed of one agent's DPC step on the same problems, in the same run:
netsim/dpc (each QP backend), cvxpy posing the same problem, and raw DAQP.

The problems are every i-DPC QP of a run of an experiment file (default:
thesis 6.4 on the E-PUCK replica, N = 35), recorded once, then re-solved by
each contender in turn, problem by problem (interleaved, so a load change
on the machine hits them alike); each keeps its own solver state across the
sequence, as an agent does. Times are CPU time (``time.process_time``) of:

- netsim/dpc: :meth:`AgentQP.solve` and the input (4.12): the step's data,
  the backend's update, the solve, the plan;
- cvxpy: the same sparse problem (``quad_form`` with ``psd_wrap`` of the
  same H, the same equalities and inequalities) with the step's data as
  parameters, compiled once, on Clarabel with our Clarabel backend's settings;
- raw DAQP: only DAQP's own update and solve of the condensed problem, its
  data computed beforehand (untimed), with the tolerance our DAQP backend
  uses and hot-started likewise: the floor of the ``daqp`` backend.

Prints medians and 95th percentiles, the ratios, and the largest plan
differences. Targets: one step at least 5x faster than cvxpy, and within
2x of raw DAQP.
"""
from __future__ import annotations

import tempfile
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Iterator

from _path import recorded_run_parser  # (must come before "import dpc")

import cvxpy as cp  # noqa: E402
import daqp  # noqa: E402
import numpy as np  # noqa: E402

from dpc.mpc import qp  # noqa: E402
from netsim.core.threads import blas_threads  # noqa: E402
from netsim.experiments.runner import run_experiment  # noqa: E402

#: cvxpy gets the settings of our Clarabel backend, so only the modelling layer differs.
CLARABEL_SETTINGS = {"equilibrate_enable": False, "iterative_refinement_enable": False,
                     "tol_gap_abs": 1e-8, "tol_gap_rel": 1e-8, "tol_feas": 1e-8}
#: Our DAQP backend's tolerance (AgentQP's default tol), given to raw DAQP too.
DAQP_TOL = 1e-8


@contextmanager
def recorded_qps() -> Iterator[list[tuple]]:
    """Inside the block, each online agent QP's (agent, N) and inputs are
    appended to the list it yields (Algorithm 4.1's are not)."""
    calls: list[tuple] = []
    original = qp.AgentQP.solve

    def recording(self, x, x_ref, u_ref, coupling, goal=None, u_goal=None):
        if self.terminal and not self.free_first_input and goal is None:
            calls.append(((self.agent, self.N), tuple(np.array(a) for a in
                                                      (x, x_ref, u_ref, coupling))))
        return original(self, x, x_ref, u_ref, coupling, goal, u_goal)

    qp.AgentQP.solve = recording
    try:
        yield calls
    finally:
        qp.AgentQP.solve = original


def record_problems(path: Path, duration_s: float | None) -> list[tuple]:
    """Run the file; keep each online agent QP's (agent, N) and inputs."""
    overrides = {("outputs", "figures"): False, ("outputs", "mcap"): False}
    if duration_s is not None:
        overrides[("duration_s",)] = duration_s
    with recorded_qps() as calls, tempfile.TemporaryDirectory() as tmp:
        run_experiment(path, tmp, 0, overrides, progress=False)
    return calls


class Ours:
    """netsim/dpc's agent step with one backend."""

    def __init__(self, backend: str) -> None:
        self.backend = backend
        self.models: dict[int, qp.AgentQP] = {}

    def prepare(self, key, args):
        if id(key[0]) not in self.models:
            self.models[id(key[0])] = qp.AgentQP(key[0], key[1], backend=self.backend)
        return self.models[id(key[0])], args

    def step(self, prepared) -> np.ndarray:
        Q, (x, xr, ur, c) = prepared
        sol = Q.solve(x, xr, ur, c)
        _ = sol.u_plan[0] + Q.agent.K @ (x - sol.x_hat0)
        return sol.z


class Cvxpy:
    """The sparse problem in cvxpy: z'Hz as quad_form(z, psd_wrap(H))."""

    def __init__(self) -> None:
        self.models: dict[int, tuple] = {}

    def prepare(self, key, args):
        if id(key[0]) not in self.models:
            Q = qp.AgentQP(key[0], key[1], backend="clarabel")   # its data only
            z = cp.Variable(Q.nz)
            b_eq, b_in = cp.Parameter(Q.n_eq), cp.Parameter(Q.n_ineq)
            prob = cp.Problem(cp.Minimize(cp.quad_form(z, cp.psd_wrap(Q.H))),
                              [Q._Aeq @ z == b_eq, Q._G @ z <= b_in])
            self.models[id(key[0])] = (Q, prob, z, b_eq, b_in)
            self.step((self.models[id(key[0])], args))   # compile once, untimed
        return self.models[id(key[0])], args

    def step(self, prepared) -> np.ndarray:
        (Q, prob, z, b_eq, b_in), (x, xr, ur, c) = prepared
        b = Q.rhs(x, xr, ur, c)
        b_eq.value, b_in.value = b[:Q.n_eq], b[Q.n_eq:]
        prob.solve(solver=cp.CLARABEL, **CLARABEL_SETTINGS)
        zz = z.value
        _ = zz[Q.n * (Q.N + 1):Q.n * (Q.N + 1) + Q.m]
        return zz


class RawDaqp:
    """DAQP's update and solve alone, on the condensed problem of the daqp
    backend (its data computed in ``prepare``, untimed), and the plan z made
    from DAQP's answer by the backend's own products."""

    def __init__(self) -> None:
        self.models: dict[int, tuple] = {}

    def prepare(self, key, args):
        if id(key[0]) not in self.models:
            Q = qp.AgentQP(key[0], key[1], backend="daqp")
            B = Q._backend
            m = daqp.Model()
            m.settings = {"primal_tol": DAQP_TOL}
            m.setup(2.0 * B._St @ Q.H.toarray() @ B._S, np.zeros(B._S.shape[1]),
                    np.asarray(B._G @ B._S), np.zeros(Q.n_ineq), np.full(Q.n_ineq, -1e30),
                    np.zeros(Q.n_ineq, dtype=np.int32))
            self.models[id(key[0])] = (Q, B, m)
        Q, B, m = self.models[id(key[0])]
        b = Q.rhs(*args)
        d = B._T @ b[:Q.n_eq]
        return m, B._SH2 @ d, b[Q.n_eq:] - B._G @ d, B, d

    def step(self, prepared) -> np.ndarray:
        m, f, bupper, B, d = prepared
        m.update(f=f, bupper=bupper)
        v, _, _, _ = m.solve()
        # z as the backend makes it (the same products: the state rows of S and
        # d, the inputs v's own), so that both sides time the same work
        v, nx = np.asarray(v), B._nx
        z = np.empty(B._S.shape[0])
        np.add(B._S_x @ v, d[:nx], out=z[:nx])
        z[nx:] = v[B._n:]
        return z


def main() -> None:
    parser = recorded_run_parser(__doc__)
    parser.add_argument("--steps", type=int, default=None,
                        help="use only the first this many problems")
    args = parser.parse_args()
    problems = record_problems(Path(args.file), args.duration)[:args.steps]
    Q = qp.AgentQP(problems[0][0][0], problems[0][0][1])
    print(f"{len(problems)} i-DPC QPs of {Path(args.file).name}, N = {Q.N}: {Q.nz} variables, "
          f"{Q.n_eq} equalities, {Q.n_ineq} inequalities (condensed for DAQP: "
          f"{Q.n + Q.m * Q.N} variables); CPU time, interleaved problem by problem")
    contenders = {"netsim/dpc, daqp backend (default)": Ours("daqp"),
                  "netsim/dpc, clarabel backend": Ours("clarabel"),
                  "cvxpy, same problem, Clarabel": Cvxpy(),
                  "raw DAQP, update + solve only": RawDaqp()}
    times: dict[str, list[float]] = {k: [] for k in contenders}
    plans: dict[str, list[np.ndarray]] = {k: [] for k in contenders}
    for key, data in problems:
        for label, c in contenders.items():
            prepared = c.prepare(key, data)
            t0 = time.process_time()
            z = c.step(prepared)
            times[label].append(time.process_time() - t0)
            plans[label].append(z)
    med = {k: float(np.median(v)) for k, v in times.items()}
    for label, t in times.items():
        print(f"{label:38s}: median {1e3 * med[label]:7.3f} ms, "
              f"p95 {1e3 * np.percentile(t, 95):7.3f} ms")
    ours, clar = med["netsim/dpc, daqp backend (default)"], med["netsim/dpc, clarabel backend"]
    cvx, raw = med["cvxpy, same problem, Clarabel"], med["raw DAQP, update + solve only"]
    print(f"speed-up over cvxpy (same problem): {cvx / ours:.2f}x at the median (target >= 5x)")
    print(f"daqp backend / raw DAQP: {ours / raw:.2f}x at the median (target <= 2x); "
          f"daqp backend vs clarabel backend: {clar / ours:.2f}x faster")
    ref = plans["netsim/dpc, daqp backend (default)"]
    for label in list(contenders)[1:]:
        gap = max(float(np.max(np.abs(a - b))) / max(1.0, float(np.max(np.abs(a))))
                  for a, b in zip(ref, plans[label]))
        print(f"largest plan difference, daqp backend vs {label}: {gap:.1e} (relative to |z|)")


if __name__ == "__main__":
    with blas_threads(1):   # as runs are (netsim.core.threads)
        main()
