"""M agents on a spring graph: design time, and the cost of a run per
simulated second and per agent-step, for M = 2, 5, 10, 20, 50, each against
raw DAQP on the same QPs measured in the same run.

For each M: the design of chapter 4 for M carts on the graph (default a
chain) with :data:`dpc.casestudy.designs.AGENTS_SETTINGS`, computed afresh
(no cache; per-agent problems, docs/dpc.md "M agents and graphs"), then a
closed loop of nominal DPC on the discrete carts (one node per agent, the
references exchanged over an ideal network, no logging) from every fourth
cart displaced by (60, -60) mm, for ``--duration`` simulated seconds. Every
agent QP of the run is recorded and, after the run, re-solved by raw DAQP
(its update and solve of the condensed problem alone, the data computed
untimed, hot-started as the ``daqp`` backend: benchmarks/dpc.py's
``RawDaqp``): the floor of an agent-step. Times are CPU time
(``time.process_time``), one BLAS thread.

Prints per M: the design's CPU time, the horizon N, the run's CPU time per
simulated second (it should grow linearly in M: the ratio to M is printed),
the CPU time per agent-step and the floor's, their ratio, and the cost per
agent-step relative to M = 2's (target at M = 50: within 1.5x).
"""
from __future__ import annotations

import argparse
import importlib.util
import time
from pathlib import Path
from typing import Any

import _path  # noqa: F401  (must come before "import dpc")

import numpy as np  # noqa: E402

import netsim as ns  # noqa: E402
from dpc.casestudy.designs import AGENTS_SETTINGS  # noqa: E402
from dpc.casestudy.model import carts_model  # noqa: E402
from dpc.casestudy.params import CaseStudy, GraphSpec  # noqa: E402
from dpc.mpc.design import design  # noqa: E402
from dpc.plugin.carts_loop import carts_dpc  # noqa: E402
from netsim.core.threads import blas_threads  # noqa: E402

BENCH = Path(__file__).resolve().parent


def _bench_dpc() -> Any:
    """benchmarks/dpc.py (named like the package, so loaded from its file):
    its ``RawDaqp`` and ``recorded_qps``."""
    spec = importlib.util.spec_from_file_location("bench_dpc", BENCH / "dpc.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def start(M: int) -> np.ndarray:
    """x(0): every fourth cart (1, 5, 9, ...) at (60, -60) mm from rest."""
    x0 = np.zeros(4 * M)
    for i in range(0, M, 4):
        x0[4 * i], x0[4 * i + 2] = 60.0, -60.0
    return x0


def measure(M: int, kind: str, duration_s: float, bench: Any) -> dict[str, float]:
    """Design, run and floor of M agents (module docstring)."""
    case = CaseStudy(masses_kg=(0.2,) * M, graph=GraphSpec(kind=kind))
    model = carts_model(case)
    t0 = time.process_time()
    d = design(model, AGENTS_SETTINGS)
    t_design = time.process_time() - t0
    d.require_feasible()
    sim = ns.Simulation(seed=0)
    t0 = time.process_time()
    loop = carts_dpc(sim, d, start(M), plant="discrete", case=case)
    t_refs = time.process_time() - t0
    with bench.recorded_qps() as calls:
        t0 = time.process_time()
        sim.run(duration_s)
        t_run = time.process_time() - t0
    steps = sum(a.stats.steps for a in loop.agents)
    failures = sum(a.stats.qp_failures for a in loop.agents)
    raw, t_floor = bench.RawDaqp(), 0.0
    for key, data in calls:
        prepared = raw.prepare(key, data)
        t0 = time.process_time()
        raw.step(prepared)
        t_floor += time.process_time() - t0
    return {"M": M, "design_s": t_design, "refs_s": t_refs, "N": loop.init.horizon,
            "run_per_sim_s": t_run / duration_s, "steps": steps, "qps": len(calls),
            "failures": failures, "per_step_ms": 1e3 * t_run / steps,
            "floor_ms": 1e3 * t_floor / max(len(calls), 1)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[2, 5, 10, 20, 50])
    parser.add_argument("--graph", choices=("chain", "ring"), default="chain")
    parser.add_argument("--duration", type=float, default=10.0,
                        help="simulated s per run (default 10)")
    args = parser.parse_args()
    bench = _bench_dpc()
    print(f"nominal DPC, {args.graph} of M carts, AGENTS_SETTINGS, {args.duration:g} simulated "
          "s on the discrete carts; CPU time, one BLAS thread; floor: raw DAQP on the same QPs")
    print(f"{'M':>3} {'design s':>9} {'Alg4.1 s':>9} {'N':>3} {'run s/sim-s':>12} "
          f"{'per M':>7} {'ms/agent-step':>14} {'floor ms':>9} {'/floor':>7} {'vs M=2':>7}")
    rows = [measure(M, args.graph, args.duration, bench) for M in args.sizes]
    base = rows[0]
    for r in rows:
        print(f"{r['M']:3d} {r['design_s']:9.2f} {r['refs_s']:9.2f} {r['N']:3d} "
              f"{r['run_per_sim_s']:12.4f} {r['run_per_sim_s'] / r['M']:7.4f} "
              f"{r['per_step_ms']:14.3f} {r['floor_ms']:9.3f} "
              f"{r['per_step_ms'] / r['floor_ms']:7.2f} "
              f"{r['per_step_ms'] / base['per_step_ms']:7.2f}")
        if r["failures"]:
            print(f"    M = {r['M']}: {r['failures']} of {r['steps']} QPs infeasible")
    last = rows[-1]
    print(f"cost per agent-step at M = {last['M']} / M = {base['M']}: "
          f"{last['per_step_ms'] / base['per_step_ms']:.2f}x (target <= 1.5x); "
          f"run time per simulated s per agent at M = {last['M']} / M = {base['M']}: "
          f"{(last['run_per_sim_s'] / last['M']) / (base['run_per_sim_s'] / base['M']):.2f}x "
          "(linear growth: 1)")
    print(f"design time per agent at M = {last['M']} / M = {base['M']}: "
          f"{(last['design_s'] / last['M']) / (base['design_s'] / base['M']):.2f}x")


if __name__ == "__main__":
    with blas_threads(1):   # as runs are (netsim.core.threads)
        main()
