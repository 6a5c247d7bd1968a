"""Imported first by the benchmark scripts: ``benchmarks/dpc.py`` is named like
the package it measures, so this folder must leave the import path before
``import dpc``. Also the command line of the benchmarks that replay a
recorded run (here, as the one module every script has imported)."""
import argparse
import sys
from pathlib import Path

_here = Path(__file__).parent.resolve()
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != _here]
ROOT = _here.parent


def recorded_run_parser(doc: str) -> argparse.ArgumentParser:
    """A parser described by ``doc``'s first line, with the experiment
    ``file`` (default: thesis 6.4 on the replica) and ``--duration``."""
    parser = argparse.ArgumentParser(description=doc.splitlines()[0])
    parser.add_argument("file", nargs="?",
                        default=str(ROOT / "experiments/thesis/6_4_robust_dpc_replica.yaml"))
    parser.add_argument("--duration", type=float, default=None,
                        help="simulated s of the recorded run (default: the file's)")
    return parser
