"""Sweep speed: the same runs one after the other in this process, then as a
sweep on a local pool of worker processes (default: 40 runs of thesis 6.4,
60 simulated s each, the thesis's length, 2 workers).

Prints both wall times and the speed-up (target: at least 1.8x on 2 cores),
and the pool's overhead per run: workers x the sweep's wall time over the sum
of the runs' own wall times (each measured by its worker around
``netsim.sweeps.worker.execute``: validation, set-up, simulation), minus 1. It is the
share of the workers' time not spent in runs: starting the processes,
dispatch over the pipes, journalling (fsync per run) and the tail of the
sweep where one worker waits for the other (target: under 5 %), printed after
the pool's one-time start (the fork server and its imports, until the first
run begins) and with it. Designs, Algorithm 4.1 and the moment-matched noise
come from the disk cache (``netsim.core.cache``) once any process has computed them:
one untimed run before both passes warms it, so neither pass has the advantage.
"""
from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

try:
    import _path  # noqa: F401  (benchmarks/dpc.py must not shadow the dpc package)
except ModuleNotFoundError:
    pass    # a sweep worker importing this script as __mp_main__: its path is clean already

from netsim.sweeps import execute, load_sweep, run_sweep

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("file", nargs="?",
                        default=str(ROOT / "experiments/thesis/6_4_robust_dpc.yaml"))
    parser.add_argument("--runs", type=int, default=40)
    parser.add_argument("--duration", type=float, default=60.0,
                        help="simulated s per run (default: the thesis's 60 s)")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        sweep_file = Path(tmp) / "bench.yaml"
        sweep_file.write_text(json.dumps({
            "name": "sweep benchmark", "base": str(Path(args.file).resolve()), "seed": 1,
            "replicates": args.runs, "set": {"duration_s": args.duration}}))
        sweep = load_sweep(sweep_file)
        tasks = sweep.tasks(sweep.execution_order())
        # one untimed run first: the design, Algorithm 4.1 and the noise go
        # to the disk cache, and the files to the OS's page cache, so that
        # both passes below find them warm (the sequential pass used to warm
        # them for the parallel one)
        warm = execute(tasks[0])
        assert warm["status"] == "ok", warm["error"]
        t0 = time.perf_counter()
        seq = [execute(t) for t in tasks]
        seq_wall = time.perf_counter() - t0
        assert all(r["status"] == "ok" for r in seq), [r["error"] for r in seq]
        t0, unix0 = time.perf_counter(), time.time()
        outcome = run_sweep(sweep_file, Path(tmp) / "out", workers=args.workers, progress=False)
        par_wall = time.perf_counter() - t0
        assert outcome.ok == args.runs, outcome
        entries = [json.loads(line) for line in
                   (Path(tmp) / "out" / "journal.jsonl").read_text().splitlines()]
    own_seq = sum(r["wall_s"] for r in seq)
    own_par = sum(e["wall_s"] for e in entries)
    overhead = args.workers * par_wall / own_par - 1
    # the pool's one-time start (fork server, imports) until the first run begins
    startup = min(e["started_unix_s"] for e in entries) - unix0
    per_run = args.workers * (par_wall - startup) / own_par - 1
    print(f"{args.runs} runs of {Path(args.file).name} ({args.duration:g} simulated s each): "
          f"sequential in one process {seq_wall:.2f} s, sweep on {args.workers} workers "
          f"{par_wall:.2f} s: speed-up {seq_wall / par_wall:.2f}x (target >= 1.8x on 2 cores)")
    print(f"runs' own time: {own_seq:.2f} s in one process, {own_par:.2f} s summed over the "
          f"workers; the pool's start (fork server, imports) {startup:.2f} s once; overhead "
          f"per run after it (dispatch, journal with fsync, the tail where one worker waits) "
          f"{100 * per_run:.1f} % of the run's own time (target < 5 %); with the start "
          f"{100 * overhead:.1f} %")


if __name__ == "__main__":
    main()
