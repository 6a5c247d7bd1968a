"""Speed of one agent step of output-feedback tube DPC against today's robust
DPC (chapter 5 with the largest feasible bound), in the same run, on the same
QP solver (Clarabel, as both call it).

A step is a whole ``compute`` of the agent: its state source (the observer,
or the predictor (5.2)), the neighbours' references, the QP, the plan's
bookkeeping. Each controller runs its own thesis file (tube DPC
``6_4_tube_dpc.yaml`` from 240 mm, N = 39; robust DPC ``6_4_robust_dpc.yaml``
from 120 mm, the start it can take, N = 35), 60 s, no log; the two are
interleaved for ``--repeats`` rounds and each step's CPU time
(``time.process_time``) is kept. Prints the medians and their ratio.
Target: tube DPC within 2x of robust DPC per step.
"""
from __future__ import annotations

import argparse
import time
from pathlib import Path

import _path  # noqa: F401  (must come before "import dpc")

import numpy as np  # noqa: E402

from dpc.mpc.agent import DPCAgent  # noqa: E402
from netsim.experiments.runner import run_experiment  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
FILES = {"tube_dpc": ROOT / "experiments/thesis/6_4_tube_dpc.yaml",
         "robust_dpc": ROOT / "experiments/thesis/6_4_robust_dpc.yaml"}


def steps_of(path: Path, out: Path) -> list[float]:
    """CPU seconds of every agent step of one run of ``path``."""
    times: list[float] = []
    original = DPCAgent.compute

    def timed(self, t_s, inputs):
        t0 = time.process_time()
        try:
            return original(self, t_s, inputs)
        finally:
            times.append(time.process_time() - t0)

    DPCAgent.compute = timed   # type: ignore[method-assign]
    try:
        run_experiment(path, out, overrides={("outputs", "mcap"): False,
                                             ("outputs", "figures"): False}, progress=False,
                       force=True)     # its scratch folders, reused by every invocation
    finally:
        DPCAgent.compute = original   # type: ignore[method-assign]
    return times


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--out", type=Path, default=Path("/tmp/netsim_tube_step"))
    args = parser.parse_args()
    for name, path in FILES.items():       # warm: designs, references, caches
        steps_of(path, args.out / f"warm_{name}")
    samples: dict[str, list[float]] = {name: [] for name in FILES}
    for r in range(args.repeats):
        for name, path in FILES.items():
            samples[name] += steps_of(path, args.out / f"{name}_{r}")
    med = {}
    for name, t in samples.items():
        a = np.asarray(t) * 1e3
        med[name] = float(np.median(a))
        print(f"{name:11s}: {a.size} steps, median {med[name]:.3f} ms, "
              f"p95 {np.percentile(a, 95):.3f} ms (CPU time per agent step)")
    ratio = med["tube_dpc"] / med["robust_dpc"]
    print(f"tube DPC / robust DPC per step: {ratio:.2f}x (target <= 2x)")


if __name__ == "__main__":
    main()
