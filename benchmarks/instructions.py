"""Machine instructions per frame on each shared medium, netsim against its bare
SimPy model (``benchmarks/networks.py``'s pairs), counted by valgrind's
callgrind: a measure that does not move with the machine's load.

Run times on a shared machine move by 2x within minutes (bare SimPy's
ping-pong went from 87k to 194k messages/s in one session), so the time
ratio of ``networks.py`` needs many repetitions to tell a 3 % change from
noise. An instruction count is the same from run to run (with
``PYTHONHASHSEED`` fixed: string hashes change dict probes by up to 5 %),
and its ratio follows the time ratio within about 0.15 on the wired media
(802.11's time ratio is 0.6 to 0.7 above its instruction ratio: memory,
which instructions do not see). Each side runs twice to warm up, then
callgrind counts one run (``--instr-atstart=no``, switched on and off
around it with ``callgrind_control``). Needs valgrind; about 15 s a side.

Usage: ``python3 benchmarks/instructions.py [--frames N] [medium ...]``.
"""
from __future__ import annotations

import argparse
import os
import re
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent

#: The child: warm up, then count one run of one side of one medium.
CHILD = """
import os, subprocess, sys
sys.path.insert(0, {here!r})
import networks as N
medium, side, frames = N.MEDIA[{medium!r}], {side!r}, {frames}
run = (lambda: N.netsim_run(medium, frames)) if side == "netsim" else (lambda: medium.bare(frames))
run(); run()
subprocess.run(["callgrind_control", "-i", "on", str(os.getpid())], capture_output=True)
run()
subprocess.run(["callgrind_control", "-i", "off", str(os.getpid())], capture_output=True)
"""


def count(medium: str, side: str, frames: int) -> int:
    """Instructions callgrind counts for one run of ``side`` of ``medium``."""
    code = CHILD.format(here=str(HERE), medium=medium, side=side, frames=frames)
    out = subprocess.run(
        ["valgrind", "--tool=callgrind", "--instr-atstart=no", "--callgrind-out-file=/dev/null",
         sys.executable, "-c", code],
        capture_output=True, text=True, env=dict(os.environ, PYTHONHASHSEED="0"), check=True)
    found = re.search(r"Collected : (\d+)", out.stderr)
    if found is None:
        raise SystemExit(f"{medium} {side}: callgrind printed no count:\n{out.stderr[-2000:]}")
    return int(found.group(1))


def main() -> None:
    sys.path.insert(0, str(HERE))
    import networks

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", type=int, default=1000, help="frames per sender (of 4)")
    # (no choices: argparse 3.11 tests an empty list of them against the choices)
    parser.add_argument("media", nargs="*", help=f"default: all of {', '.join(networks.MEDIA)}")
    args = parser.parse_args()
    unknown = [m for m in args.media if m not in networks.MEDIA]
    if unknown:
        parser.error(f"unknown media {', '.join(unknown)}; choose from {', '.join(networks.MEDIA)}")
    total = 4 * args.frames
    for name in args.media or list(networks.MEDIA):
        bare, ours = (count(name, side, args.frames) / total for side in ("bare", "netsim"))
        print(f"{name:12s} bare SimPy {bare:8.0f}  netsim {ours:8.0f} instructions/frame   "
              f"netsim/bare {ours / bare:.3f}", flush=True)


if __name__ == "__main__":
    main()
