"""End-to-end speed of an experiment file with logging (default: thesis 6.4 on
the E-PUCK replica, ``experiments/thesis/6_4_robust_dpc_replica.yaml``).

Runs the file with the MCAP log (without figures) on one BLAS thread and
prints simulated seconds per wall second of the run itself, beside bare
SimPy's ping-pong rate measured right before and after each run
(``benchmarks/kernel.py``) and the real-time factor normalised to a machine
where that rate is 295k messages/s, each run by its own yardstick (median);
the run's floor: raw DAQP solving the run's own QPs (update and solve of the
condensed problems, ``benchmarks/dpc.py``) plus the plant's
integration, and the run's time over it; the share of its wall time spent in QP
solves (the agents' measured solve times), in the plant (every integration
goes through ``Plant.advance``, timed here), in logging (the logger's own
measured time), and in the rest (the kernel, networks, tasks and the
controllers' Python around the QP). The set-up before the run (validation,
design, Algorithm 4.1) is reported apart. ``--live`` also streams to Rerun (to
an .rrd file sink) and prints the slowdown against the run without it.
Figures are made once more, after the timed runs, and their time printed
apart. Targets: within 3x of the floor, and at least 100x real time
normalised, logging included.
"""
from __future__ import annotations

import argparse
import json
import statistics
import tempfile
import time
from pathlib import Path

import _path  # noqa: F401  (benchmarks/dpc.py must not shadow the dpc package)

import importlib.util  # noqa: E402

from netsim.core.threads import blas_threads  # noqa: E402
from netsim.experiments.runner import run_experiment  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
HERE = Path(__file__).resolve().parent
#: The ping-pong rate the real-time target is normalised to (messages/s).
REFERENCE_PINGPONG = 295_000.0


def _sibling(name: str):
    """Another benchmark script as a module (``dpc.py`` by file: its name is the package's)."""
    spec = importlib.util.spec_from_file_location(f"bench_{name}", HERE / f"{name}.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


bench_dpc = _sibling("dpc")
kernel = _sibling("kernel")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("file", nargs="?",
                        default=str(ROOT / "experiments/thesis/6_4_robust_dpc_replica.yaml"))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--repeat", type=int, default=5,
                        help="runs; the fastest is reported, and the median normalised factor")
    parser.add_argument("--live", action="store_true",
                        help="also time the run streamed live to Rerun (.rrd file sink)")
    args = parser.parse_args()
    # The yardstick is measured right before and right after each run, and each
    # run is normalised by its own: on a shared machine the ping-pong rate moves
    # by 2-3x within minutes, and a yardstick taken at another moment than the
    # run it scales says little.
    runs, normalised, yardsticks = [], [], []
    for _ in range(args.repeat):
        before = kernel.pingpong_rate(messages=50_000, repeat=1)
        run = timed_run(Path(args.file), args.seed)
        after = kernel.pingpong_rate(messages=50_000, repeat=1)
        pingpong = (before + after) / 2
        runs.append(run)
        yardsticks.append(pingpong)
        normalised.append(run["simulated_s"] / run["wall_s"] * REFERENCE_PINGPONG / pingpong)
    best = min(runs, key=lambda r: r["wall_s"])
    wall, sim_s = best["wall_s"], best["simulated_s"]
    qp, plant, logging = best["qp_s"], best["plant_s"], best["logging_wall_s"]
    rest = wall - qp - plant - logging
    rtf = sim_s / wall
    print(f"{best['experiment']}: {sim_s:g} simulated s in {wall:.2f} s with logging "
          f"({best['log_messages']} messages): {rtf:.1f}x real time; "
          f"set-up (validation, design, Algorithm 4.1) {best['setup_wall_s']:.2f} s before; "
          f"fastest of {args.repeat}")
    print(f"bare SimPy ping-pong around each run: {min(yardsticks):,.0f} to "
          f"{max(yardsticks):,.0f} messages/s; real-time factor normalised to 295k "
          f"messages/s, each run by its own yardstick: median "
          f"{statistics.median(normalised):.0f}x (runs {min(normalised):.0f} to "
          f"{max(normalised):.0f}x; target >= 100x)")
    floor = best["raw_daqp_s"] + plant
    print(f"floor: raw DAQP on the run's {best['qps']} QPs {best['raw_daqp_s']:.2f} s + plant "
          f"{plant:.2f} s = {floor:.2f} s; the run takes {wall / floor:.1f}x its floor "
          "(target <= 3x)")
    print(f"share of the run's wall time: QP solves {100 * qp / wall:.1f} %, plant "
          f"{100 * plant / wall:.1f} %, logging {100 * logging / wall:.1f} %, kernel + "
          f"networks + tasks + controllers' Python {100 * rest / wall:.1f} %")
    with tempfile.TemporaryDirectory() as tmp:
        m = run_experiment(Path(args.file), tmp, args.seed, progress=False)
    print(f"figures (apart, one more run with them): {m['run']['figures_wall_s']:.2f} s, "
          f"beside the run's {m['run']['wall_s']:.2f} s")
    if args.live:
        live = min((timed_run(Path(args.file), args.seed, live=True)
                    for _ in range(args.repeat)), key=lambda r: r["wall_s"])
        print(f"live to Rerun: {live['wall_s']:.2f} s, {live['live_rows']} rows streamed, "
              f"slowdown {100 * (live['wall_s'] / wall - 1):.1f} % (target <= 20 %)")


def timed_run(path: Path, seed: int, live: bool = False) -> dict:
    """One run without figures; its metrics' ``run`` section plus QP and plant
    seconds, and raw DAQP's time on the run's own QPs (re-solved after it)."""
    from dpc.mpc import qp as qp_module
    from netsim.plants import Plant

    spent = [0.0]
    advance = Plant.advance
    solve = qp_module.AgentQP.solve
    problems: list[tuple] = []

    def timed_advance(self: Plant) -> None:
        t0 = time.perf_counter()
        advance(self)
        spent[0] += time.perf_counter() - t0

    def recording(self, x, x_ref, u_ref, coupling, goal=None, u_goal=None):
        if self.terminal and not self.free_first_input and goal is None:
            problems.append(((self.agent, self.N), (x, x_ref, u_ref, coupling)))
        return solve(self, x, x_ref, u_ref, coupling, goal, u_goal)

    Plant.advance = timed_advance   # type: ignore[method-assign]
    qp_module.AgentQP.solve = recording   # type: ignore[method-assign]
    try:
        with tempfile.TemporaryDirectory() as tmp:
            m = run_experiment(path, tmp, seed, {("outputs", "figures"): False},
                               progress=False, live_rrd=Path(tmp) / "live.rrd" if live else None)
            side = Path(tmp) / "run.wallclock.jsonl"
            qp = sum(json.loads(line)["solve_time_s"] for line in
                     side.read_text().splitlines()) if side.exists() else 0.0
    finally:
        Plant.advance = advance   # type: ignore[method-assign]
        qp_module.AgentQP.solve = solve   # type: ignore[method-assign]
    raw, floor_s = bench_dpc.RawDaqp(), 0.0
    with blas_threads(1):
        for key, data in problems:
            prepared = raw.prepare(key, data)
            t0 = time.perf_counter()
            raw.step(prepared)
            floor_s += time.perf_counter() - t0
    return {**m["run"], "qp_s": qp, "plant_s": spent[0], "raw_daqp_s": floor_s,
            "qps": len(problems)}


if __name__ == "__main__":
    main()
