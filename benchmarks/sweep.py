"""Sweep speed: the same runs one after the other in this process, then as a
sweep on a local pool of worker processes (default: 40 runs of thesis 6.4,
60 simulated s each, the thesis's length, 2 workers).

Both passes are timed back to back in each of ``--rounds`` rounds (3), in
turn first (a shared machine drifts within minutes: one pass after the
other measured the drift too); prints each round, then the medians and the
median of the rounds' speed-ups (target: at least 1.8x on 2 cores),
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
import statistics
import tempfile
import time
from pathlib import Path

try:
    import _path  # noqa: F401  (benchmarks/dpc.py must not shadow the dpc package)
except ModuleNotFoundError:
    pass    # a sweep worker importing this script as __mp_main__: its path is clean already

from netsim.sweeps import execute, load_sweep, run_sweep

ROOT = Path(__file__).resolve().parents[1]


def sequential(tasks: list) -> tuple[float, float]:
    """The runs one after the other in this process: (wall time, the runs'
    own wall times summed)."""
    t0 = time.perf_counter()
    seq = [execute(t) for t in tasks]
    wall = time.perf_counter() - t0
    assert all(r["status"] == "ok" for r in seq), [r["error"] for r in seq]
    return wall, sum(r["wall_s"] for r in seq)


def parallel(sweep_file: Path, out: Path, runs: int, workers: int) -> tuple[float, float, float]:
    """The same runs as a sweep: (wall time, the runs' own wall times summed
    over the workers, the pool's start until the first run began)."""
    t0, unix0 = time.perf_counter(), time.time()
    outcome = run_sweep(sweep_file, out, workers=workers, progress=False)
    wall = time.perf_counter() - t0
    assert outcome.ok == runs, outcome
    entries = [json.loads(line) for line in (out / "journal.jsonl").read_text().splitlines()]
    return wall, sum(e["wall_s"] for e in entries), \
        min(e["started_unix_s"] for e in entries) - unix0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("file", nargs="?",
                        default=str(ROOT / "experiments/thesis/6_4_robust_dpc.yaml"))
    parser.add_argument("--runs", type=int, default=40)
    parser.add_argument("--duration", type=float, default=60.0,
                        help="simulated s per run (default: the thesis's 60 s)")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--rounds", type=int, default=3,
                        help="rounds of both passes, their order alternating (medians)")
    args = parser.parse_args()
    rounds = []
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
        for k in range(args.rounds):
            # a shared machine drifts within minutes: each round times both
            # passes back to back, in turn first, and the ratio is the round's
            out = Path(tmp) / f"out{k}"
            if k % 2 == 0:
                seq_wall, own_seq = sequential(tasks)
                par_wall, own_par, startup = parallel(sweep_file, out, args.runs, args.workers)
            else:
                par_wall, own_par, startup = parallel(sweep_file, out, args.runs, args.workers)
                seq_wall, own_seq = sequential(tasks)
            rounds.append({"seq": seq_wall, "par": par_wall, "own_seq": own_seq,
                           "own_par": own_par, "startup": startup,
                           "speedup": seq_wall / par_wall,
                           "overhead": args.workers * par_wall / own_par - 1,
                           "per_run": args.workers * (par_wall - startup) / own_par - 1})
            r = rounds[-1]
            print(f"round {k + 1}: sequential {seq_wall:.2f} s, sweep {par_wall:.2f} s, "
                  f"speed-up {r['speedup']:.2f}x; runs' own time {own_seq:.2f} s in one "
                  f"process, {own_par:.2f} s over the workers")

    def med(key: str) -> float:
        return statistics.median(r[key] for r in rounds)

    print(f"{args.runs} runs of {Path(args.file).name} ({args.duration:g} simulated s each), "
          f"{args.rounds} rounds, medians: sequential in one process {med('seq'):.2f} s, sweep "
          f"on {args.workers} workers {med('par'):.2f} s: speed-up {med('speedup'):.2f}x "
          "(the median of the rounds' own; target >= 1.8x on 2 cores)")
    # the fork server starts with the first sweep of the process and serves the
    # later rounds: its start is the first round's, paid once
    first = rounds[0]
    print(f"runs' own time: {med('own_seq'):.2f} s in one process, {med('own_par'):.2f} s "
          f"summed over the workers; the pool's start (fork server, imports) "
          f"{first['startup']:.2f} s once (the first sweep's); overhead per run after it "
          f"(dispatch, journal with fsync, the tail where one worker waits) "
          f"{100 * med('per_run'):.1f} % of the run's own time (target < 5 %); the first "
          f"sweep's with its start {100 * first['overhead']:.1f} %")


if __name__ == "__main__":
    main()
