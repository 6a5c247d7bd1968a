"""End-to-end speed of an experiment file with logging (default: thesis 6.4 on
the E-PUCK replica, ``experiments/thesis/6_4_robust_dpc_replica.yaml``).

Runs the file with the MCAP log (without figures) and prints simulated seconds
per wall second of the run itself, and the share of its wall time spent in QP
solves (the agents' measured solve times), in the plant (every integration
goes through ``Plant.advance``, timed here), in logging (the logger's own
measured time), and in the rest (the kernel, networks, tasks and the
controllers' Python around the QP). The set-up before the run (validation,
design, Algorithm 4.1) is reported apart. ``--live`` also streams to Rerun (to
an .rrd file sink) and prints the slowdown against the run without it.
Target: at least 50x faster than real time, logging included.
"""
from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import _path  # noqa: F401  (benchmarks/dpc.py must not shadow the dpc package)

from netsim.experiments.runner import run_experiment

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("file", nargs="?",
                        default=str(ROOT / "experiments/thesis/6_4_robust_dpc_replica.yaml"))
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--repeat", type=int, default=3, help="runs; the fastest is reported")
    parser.add_argument("--live", action="store_true",
                        help="also time the run streamed live to Rerun (.rrd file sink)")
    args = parser.parse_args()
    best = min((timed_run(Path(args.file), args.seed) for _ in range(args.repeat)),
               key=lambda r: r["wall_s"])
    wall, sim_s = best["wall_s"], best["simulated_s"]
    qp, plant, logging = best["qp_s"], best["plant_s"], best["logging_wall_s"]
    rest = wall - qp - plant - logging
    print(f"{best['experiment']}: {sim_s:g} simulated s in {wall:.2f} s with logging "
          f"({best['log_messages']} messages): {sim_s / wall:.1f}x real time (target >= 50x); "
          f"set-up (validation, design, Algorithm 4.1) {best['setup_wall_s']:.2f} s before; "
          f"fastest of {args.repeat}")
    print(f"share of the run's wall time: QP solves {100 * qp / wall:.1f} %, plant "
          f"{100 * plant / wall:.1f} %, logging {100 * logging / wall:.1f} %, kernel + "
          f"networks + tasks + controllers' Python {100 * rest / wall:.1f} %")
    if args.live:
        live = min((timed_run(Path(args.file), args.seed, live=True)
                    for _ in range(args.repeat)), key=lambda r: r["wall_s"])
        print(f"live to Rerun: {live['wall_s']:.2f} s, {live['live_rows']} rows streamed, "
              f"slowdown {100 * (live['wall_s'] / wall - 1):.1f} % (target <= 20 %)")


def timed_run(path: Path, seed: int, live: bool = False) -> dict:
    """One run without figures; its metrics' ``run`` section plus QP and plant seconds."""
    from netsim.plants import Plant

    spent = [0.0]
    advance = Plant.advance

    def timed_advance(self: Plant) -> None:
        t0 = time.perf_counter()
        advance(self)
        spent[0] += time.perf_counter() - t0

    Plant.advance = timed_advance   # type: ignore[method-assign]
    try:
        with tempfile.TemporaryDirectory() as tmp:
            m = run_experiment(path, tmp, seed, {("outputs", "figures"): False},
                               progress=False, live_rrd=Path(tmp) / "live.rrd" if live else None)
            side = Path(tmp) / "run.wallclock.jsonl"
            qp = sum(json.loads(line)["solve_time_s"] for line in
                     side.read_text().splitlines()) if side.exists() else 0.0
    finally:
        Plant.advance = advance   # type: ignore[method-assign]
    return {**m["run"], "qp_s": qp, "plant_s": spent[0]}


if __name__ == "__main__":
    main()
