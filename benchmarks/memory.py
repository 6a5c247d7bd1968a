"""Peak memory of a run against its length: the same experiment file run
for a short and a long duration (default: thesis 6.4 on the replica, 60 s and
1200 s, with the MCAP log, without figures), each in a fresh process.

Prints each run's peak resident set size (``ru_maxrss``) and the ratio long /
short. Target: at most 1.3x (records stream to the log; the trace keeps
only what the metrics read, ``Run.trace_needs``).
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CHILD = """
import json, resource, sys, tempfile
sys.path.insert(0, {root!r})
from netsim.experiments.runner import run_experiment
with tempfile.TemporaryDirectory() as tmp:
    m = run_experiment({file!r}, tmp, 0, {{("outputs", "figures"): False,
                                          ("duration_s",): {duration!r}}}, progress=False)
print(json.dumps({{"rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
                  "messages": m["run"]["log_messages"], "wall_s": m["run"]["wall_s"]}}))
"""


def peak(file: str, duration_s: float) -> dict:
    """Run ``file`` for ``duration_s`` in a new interpreter; its peak RSS."""
    code = CHILD.format(root=str(ROOT), file=file, duration=float(duration_s))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("file", nargs="?",
                        default=str(ROOT / "experiments/thesis/6_4_robust_dpc_replica.yaml"))
    parser.add_argument("--short", type=float, default=60.0, help="simulated s")
    parser.add_argument("--long", type=float, default=1200.0, help="simulated s")
    args = parser.parse_args()
    short, long = peak(args.file, args.short), peak(args.file, args.long)
    for d, r in ((args.short, short), (args.long, long)):
        print(f"{Path(args.file).name}, {d:g} simulated s: peak RSS {r['rss_mb']:.1f} MB "
              f"({r['messages']} log messages, run {r['wall_s']:.1f} s)")
    print(f"peak RSS {args.long:g} s / {args.short:g} s: {long['rss_mb'] / short['rss_mb']:.2f}x "
          f"(target <= 1.3x)")


if __name__ == "__main__":
    main()
