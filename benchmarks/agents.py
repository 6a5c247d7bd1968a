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
(``time.process_time``), one BLAS thread. The runs are timed in
``--repeat`` rounds, every M once per round in turn (each run built afresh,
untimed; the same seed gives the same run); in a round an M runs until its
runs add up to ``--min-cpu`` seconds, and the cost per agent-step is the
median over rounds. (With one run of each M, one after the other, the
M = 50 / M = 2 ratio moved between 0.9x and 1.7x from one try to the next:
a run of 2 carts takes a few tens of milliseconds.)

Prints per M: the design's CPU time, the horizon N, the run's CPU time per
simulated second (it should grow linearly in M: the ratio to M is printed),
the CPU time per agent-step and the floor's, their ratio, the cost per
agent-step relative to M = 2's (target at M = 50: within 1.5x), and the
number of runs timed.
"""
from __future__ import annotations

import argparse
import importlib.util
import statistics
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


class Case:
    """One M: its design (timed once), and timed runs of it, each built
    afresh (untimed; the same seed gives the same run)."""

    def __init__(self, M: int, kind: str, duration_s: float) -> None:
        self.M, self.duration_s = M, duration_s
        self.case = CaseStudy(masses_kg=(0.2,) * M, graph=GraphSpec(kind=kind))
        model = carts_model(self.case)
        t0 = time.process_time()
        self.design = design(model, AGENTS_SETTINGS)
        self.design_s = time.process_time() - t0
        self.design.require_feasible()
        self.rounds: list[float] = []      # CPU s per agent-step, one per round
        self.runs = 0
        self.first: tuple[Any, float, list] | None = None

    def run(self) -> tuple[float, int]:
        """One run: its CPU time and agent-steps."""
        sim = ns.Simulation(seed=0)
        t0 = time.process_time()
        loop = carts_dpc(sim, self.design, start(self.M), plant="discrete", case=self.case)
        t_built = time.process_time() - t0
        with bench.recorded_qps() as recorded:
            t0 = time.process_time()
            sim.run(self.duration_s)
            t_run = time.process_time() - t0
        self.runs += 1
        if self.first is None:      # the first run's references, QPs and counts
            self.first = (loop, t_built, recorded)
        return t_run, sum(a.stats.steps for a in loop.agents)

    def round(self, min_cpu_s: float) -> None:
        """Runs until they add up to ``min_cpu_s`` (at least one): one
        measurement of the CPU time per agent-step."""
        cpu, steps = 0.0, 0
        while steps == 0 or cpu < min_cpu_s:
            t, n = self.run()
            if n == 0:      # (more runs would not change that: refuse, not loop)
                raise SystemExit(f"M = {self.M}: a run of {self.duration_s:g} s makes no "
                                 "agent-step; give a longer --duration")
            cpu, steps = cpu + t, steps + n
        self.rounds.append(cpu / steps)

    def result(self) -> dict[str, float]:
        assert self.first is not None
        loop, t_refs, calls = self.first
        steps = sum(a.stats.steps for a in loop.agents)
        failures = sum(a.stats.qp_failures for a in loop.agents)
        raw, t_floor = bench.RawDaqp(), 0.0
        for key, data in calls:
            prepared = raw.prepare(key, data)
            t0 = time.process_time()
            raw.step(prepared)
            t_floor += time.process_time() - t0
        per_step_s = statistics.median(self.rounds)
        return {"M": self.M, "design_s": self.design_s, "refs_s": t_refs,
                "N": loop.init.horizon, "run_per_sim_s": per_step_s * steps / self.duration_s,
                "steps": steps, "qps": len(calls), "failures": failures,
                "per_step_ms": 1e3 * per_step_s,
                "floor_ms": 1e3 * t_floor / max(len(calls), 1), "runs": self.runs}


bench = _bench_dpc()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[2, 5, 10, 20, 50])
    parser.add_argument("--graph", choices=("chain", "ring"), default="chain")
    parser.add_argument("--duration", type=float, default=10.0,
                        help="simulated s per run (default 10)")
    parser.add_argument("--repeat", type=int, default=5,
                        help="rounds: every M measured once per round, in turn")
    parser.add_argument("--min-cpu", type=float, default=0.2,
                        help="runs of an M in one round add up to this CPU time (s)")
    args = parser.parse_args()
    if not args.duration > 0 or args.repeat < 1 or not args.min_cpu >= 0:
        parser.error("--duration must be > 0, --repeat >= 1 and --min-cpu >= 0")
    print(f"nominal DPC, {args.graph} of M carts, AGENTS_SETTINGS, {args.duration:g} simulated "
          "s on the discrete carts; CPU time, one BLAS thread; floor: raw DAQP on the same QPs")
    print(f"{'M':>3} {'design s':>9} {'Alg4.1 s':>9} {'N':>3} {'run s/sim-s':>12} "
          f"{'per M':>7} {'ms/agent-step':>14} {'floor ms':>9} {'/floor':>7} {'vs M=2':>7} "
          f"{'runs':>5}")
    cases = [Case(M, args.graph, args.duration) for M in args.sizes]
    for _ in range(args.repeat):     # interleaved: a load change hits every M alike
        for case in cases:
            case.round(args.min_cpu)
    rows = [case.result() for case in cases]
    base = rows[0]
    for r in rows:
        print(f"{r['M']:3d} {r['design_s']:9.2f} {r['refs_s']:9.2f} {r['N']:3d} "
              f"{r['run_per_sim_s']:12.4f} {r['run_per_sim_s'] / r['M']:7.4f} "
              f"{r['per_step_ms']:14.3f} {r['floor_ms']:9.3f} "
              f"{r['per_step_ms'] / r['floor_ms']:7.2f} "
              f"{r['per_step_ms'] / base['per_step_ms']:7.2f} {r['runs']:5d}")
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
