"""How far out the carts may start: the largest displacement along a pattern
of directions from which Algorithm 4.1 finds initial references for an
experiment file's design (docs/dpc.md, "M agents: sweeps"), by bisection:

    python -m dpc.plugin.admitted_box experiments/agents/ring_20.yaml \\
        cart1:along cart1:across alternating:xy

A pattern gives each cart a direction d_i (mm per mm of the size a); the
start is x(0) = a d_i for the positions, at rest, around the rest positions
(the file's ``start`` and ``random_start`` are not used). Patterns:

- ``cart<I>:<dir>``: cart I alone, the others at rest;
- ``all:<dir>``: every cart the same way;
- ``alternating:<dir>``: cart 1 along +dir, cart 2 along -dir, ...

with ``dir`` one of ``x`` (1, 0), ``y`` (0, 1), ``xy`` (1, 1) and ``x-y``
(1, -1) (the corners of a box of half-width a), ``along`` (the unit vector
to the cart's first neighbour in the spring list, the spring's direction),
``across`` (``along`` turned by +90 degrees) or ``outward`` (the unit vector
from the rest positions' centroid to the cart: radial on a ring).

Algorithm 4.1's admitted set need not be an interval along a ray; the
bisection assumes it is between the sizes it probes (a = 0, rest, is
admitted), and reports the largest size admitted and the smallest refused it
met, with Algorithm 4.1's horizon at the one and its reason at the other.
"""
from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from netsim.core.threads import blas_threads
from netsim.experiments import parse_override, validate

from ..casestudy.carts import CART_LAYOUT, SpringGraph
from ..mpc.design import Design, DesignError
from ..mpc.references import algorithm_4_1
from .params import CartsParams

#: The directions of a pattern's ``dir``, in the plane (unit or box corners).
AXES = {"x": (1.0, 0.0), "y": (0.0, 1.0), "xy": (1.0, 1.0), "x-y": (1.0, -1.0)}
GEOMETRIC = ("along", "across", "outward")


@dataclass
class Measured:
    """One pattern's bisection: ``admitted_mm`` the largest size admitted
    (Algorithm 4.1's ``horizon`` there), ``refused_mm`` the smallest refused
    (None: ``hi`` itself was admitted) and why."""

    pattern: str
    admitted_mm: float
    horizon: int
    refused_mm: float | None
    reason: str
    probes: int
    wall_s: float


def directions(pattern: str, graph: SpringGraph) -> np.ndarray:
    """The pattern's (M, 2) directions (module docstring)."""
    who, _, how = pattern.partition(":")
    M = graph.n_carts
    if how in AXES:
        each = np.tile(AXES[how], (M, 1))
    elif how in GEOMETRIC:
        rest = graph.equilibrium()
        each = np.zeros((M, 2))
        for i in range(M):
            if how == "outward":
                v = rest[i] - rest.mean(axis=0)
            else:
                v = rest[graph.neighbours(i)[0]] - rest[i]
                v = v if how == "along" else np.array([-v[1], v[0]])
            each[i] = v / np.hypot(*v)
    else:
        raise ValueError(f"pattern {pattern!r}: unknown direction {how!r}; known: "
                         + ", ".join([*AXES, *GEOMETRIC]))
    if who == "all":
        return each
    if who == "alternating":
        return each * np.where(np.arange(M) % 2 == 0, 1.0, -1.0)[:, None]
    if who.startswith("cart") and who[4:].isdigit() and 1 <= int(who[4:]) <= M:
        out = np.zeros((M, 2))
        out[int(who[4:]) - 1] = each[int(who[4:]) - 1]
        return out
    raise ValueError(f"pattern {pattern!r}: expected cart<1..{M}>, all or alternating "
                     "before the colon")


def start(d: np.ndarray, a: float) -> np.ndarray:
    """x(0), deviations at rest, of size ``a`` along directions ``d`` (M, 2)."""
    x = np.zeros(d.shape[0] * len(CART_LAYOUT.state_labels))
    n = len(CART_LAYOUT.state_labels)
    for i, (px, py) in enumerate(a * d):
        x[n * i + CART_LAYOUT.positions[0]] = px
        x[n * i + CART_LAYOUT.positions[1]] = py
    return x


def probe(design: Design, x0: np.ndarray) -> tuple[bool, int | str]:
    """(True, N) if Algorithm 4.1 finds references from ``x0``, else (False, its reason)."""
    try:
        return True, algorithm_4_1(design, x0).horizon
    except DesignError as err:
        return False, str(err)


def bisect(design: Design, graph: SpringGraph, pattern: str, hi: float = 256.0,
           tol: float = 0.5) -> Measured:
    """The pattern's admitted size, to ``tol`` mm, searched in [0, ``hi``]."""
    d = directions(pattern, graph)
    t0 = time.perf_counter()
    ok, what = probe(design, start(d, 0.0))
    if not ok:
        raise DesignError(f"{pattern}: the rest state itself is refused: {what}")
    lo, lo_n, probes = 0.0, int(what), 1
    ok, what = probe(design, start(d, hi))
    probes += 1
    if ok:
        return Measured(pattern, hi, int(what), None, "", probes, time.perf_counter() - t0)
    reason = str(what)
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        ok, what = probe(design, start(d, mid))
        probes += 1
        if ok:
            lo, lo_n = mid, int(what)
        else:
            hi, reason = mid, str(what)
    return Measured(pattern, lo, lo_n, hi, reason, probes, time.perf_counter() - t0)


def measure(experiment: str | Path, patterns: list[str], hi: float = 256.0, tol: float = 0.5,
            overrides: dict[tuple, Any] | None = None, echo: bool = False) -> list[Measured]:
    """:func:`bisect` of every pattern on the experiment file's design."""
    _, plugin, params = validate(experiment, overrides)
    if not isinstance(params, CartsParams):
        raise ValueError(f"{experiment}: not a dpc_carts experiment")
    graph = SpringGraph.of(params.case_study())
    for p in patterns:
        directions(p, graph)            # every pattern checked before the first costly probe
    with blas_threads(1):
        design = plugin.design(params)
        design.require_feasible()
        out = []
        for p in patterns:
            out.append(bisect(design, graph, p, hi, tol))
            if echo:
                print(row(out[-1]), flush=True)
    return out


HEADER = ("| pattern | admitted up to a, mm | refused from, mm | N there | probes | wall, s "
          "| why refused |\n| --- | --- | --- | --- | --- | --- | --- |")


def row(m: Measured) -> str:
    refused = f"{m.refused_mm:.1f}" if m.refused_mm is not None else "(none up to a)"
    return (f"| `{m.pattern}` | {m.admitted_mm:.1f} | {refused} | {m.horizon} | {m.probes} "
            f"| {m.wall_s:.0f} | {m.reason} |")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m dpc.plugin.admitted_box",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("experiment", type=Path, help="a dpc_carts experiment file")
    parser.add_argument("patterns", nargs="+", help="cart<I>:<dir>, all:<dir> or "
                        "alternating:<dir>; dir: x, y, xy, x-y, along, across, outward")
    parser.add_argument("--hi", type=float, default=256.0,
                        help="the largest size tried, mm (default 256)")
    parser.add_argument("--tol", type=float, default=0.5,
                        help="stop when admitted and refused are this close, mm (default 0.5)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY.PATH=VALUE",
                        help="override a field of the experiment, as netsim run's --set")
    args = parser.parse_args(argv)
    overrides = dict(parse_override(s) for s in args.set)
    print(HEADER, flush=True)
    measure(args.experiment, args.patterns, args.hi, args.tol, overrides, echo=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
