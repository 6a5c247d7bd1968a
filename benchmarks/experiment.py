"""End-to-end speed of an experiment file with logging (default: thesis 6.4).

Runs the file with the MCAP log (without figures) and prints simulated seconds
per wall second of the run itself, and the share of its wall time spent in QP
solves (the agents' measured solve times), in logging (the logger's own
measured time), and in the rest (kernel, plant, networks, controllers'
Python). The set-up before the run (validation, design, Algorithm 4.1) is
reported apart. Target: at least 50x faster than real time.
"""
from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path

import _path  # noqa: F401  (benchmarks/dpc.py must not shadow the dpc package)

from netsim.runner import run_experiment

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("file", nargs="?",
                        default=str(ROOT / "experiments/thesis/6_4_robust_dpc.yaml"))
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        m = run_experiment(Path(args.file), tmp, args.seed, {("outputs", "figures"): False},
                           progress=False)
        side = Path(tmp) / "run.wallclock.jsonl"
        qp = sum(json.loads(line)["solve_time_s"] for line in side.read_text().splitlines()) \
            if side.exists() else 0.0
    run = m["run"]
    wall, sim_s, logging = run["wall_s"], run["simulated_s"], run["logging_wall_s"]
    rest = wall - qp - logging
    print(f"{run['experiment']}: {sim_s:g} simulated s in {wall:.2f} s with logging "
          f"({run['log_messages']} messages): {sim_s / wall:.1f}x real time (target >= 50x); "
          f"set-up (validation, design, Algorithm 4.1) {run['setup_wall_s']:.2f} s before")
    print(f"share of the run's wall time: QP solves {100 * qp / wall:.1f} %, logging "
          f"{100 * logging / wall:.1f} %, kernel + plant + controllers' Python "
          f"{100 * rest / wall:.1f} %")


if __name__ == "__main__":
    main()
