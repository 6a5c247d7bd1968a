"""Imported first by the benchmark scripts: ``benchmarks/dpc.py`` is named like
the package it measures, so this folder must leave the import path before
``import dpc``."""
import sys
from pathlib import Path

_here = Path(__file__).parent.resolve()
sys.path[:] = [p for p in sys.path if Path(p or ".").resolve() != _here]
