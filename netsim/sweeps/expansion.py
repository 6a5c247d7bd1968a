"""From a sweep file's parameters to its runs: grid values and groups, the
sampled design, their points (a Cartesian product of axes) and the run table
(point x variant x replicate, with ids, seeds and overrides)."""
from __future__ import annotations

import itertools
from typing import Any, Callable

from .runs import Run, Sweep
from .seeds import run_seed, sample
from .spec import SampleSpec, SweepFile

#: Records a problem: (location in the sweep file, field name, message).
AddIssue = Callable[[tuple, str, str], None]
#: Grid parameters: path -> (values, group or None).
Grid = dict[str, tuple[list[Any], str | None]]


def expand_parameters(spec: SweepFile, issue: AddIssue) -> tuple[Grid, dict[str, list[Any]]]:
    """The grid parameters' values and groups, and the sampled parameters'
    values; groups of unequal lengths and samples that cannot be drawn
    jointly go to ``issue``."""
    grid: Grid = {}
    samples: dict[str, SampleSpec] = {}
    for path, p in spec.parameters.items():
        if p.sample is not None:
            samples[path] = p.sample
        else:
            grid[path] = (p.grid(), p.group)
    groups: dict[str, list[str]] = {}
    for path, (_, group) in grid.items():
        if group is not None:
            groups.setdefault(group, []).append(path)
    for group, members in groups.items():
        lengths = [len(grid[m][0]) for m in members]
        if len(set(lengths)) > 1:
            for m in members:
                issue(("parameters", m), f"parameters.{m}",
                      f"group {group!r} varies its parameters together: they need as many "
                      f"values each (here {', '.join(map(str, lengths))})")
    sampled: dict[str, list[Any]] = {}
    if samples:
        first = next(iter(samples.values()))
        for path, s in samples.items():
            if (s.n, s.method) != (first.n, first.method):
                issue(("parameters", path, "sample"), f"parameters.{path}.sample",
                      f"sampled parameters are drawn jointly: n and method must be the same "
                      f"for all (the first has n={first.n}, method={first.method})")
        sampled = sample(samples, spec.seed, first.n, first.method)
    return grid, sampled


def make_points(spec: SweepFile, grid: Grid, sampled: dict[str, list[Any]]
                ) -> list[dict[str, Any]]:
    """Grid axes (one per ungrouped parameter, one per group) in the file's
    order, then the sampled design as one more axis: their product."""
    axes: list[list[dict[str, Any]]] = []
    seen_groups: dict[str, list[dict[str, Any]]] = {}
    for path, (values, group) in grid.items():
        if group is None:
            axes.append([{path: v} for v in values])
        elif group in seen_groups:
            for d, v in zip(seen_groups[group], values):
                d[path] = v
        else:
            seen_groups[group] = [{path: v} for v in values]
            axes.append(seen_groups[group])
    if sampled:
        n = len(next(iter(sampled.values())))
        axes.append([{p: vals[i] for p, vals in sampled.items()} for i in range(n)])
    points = []
    for combo in itertools.product(*axes):
        point: dict[str, Any] = {}
        for d in combo:
            point.update(d)
        points.append(point)
    return points


def make_runs(sweep: Sweep) -> list[Run]:
    """Every (point, variant, replicate) of ``sweep``, ids zero-padded so that
    they sort in that order; overrides: the sweep's ``set``, the variant's,
    then the point's values."""
    n_p, n_r = len(sweep.points), sweep.spec.replicates
    wp, wr = max(3, len(str(n_p - 1))), max(3, len(str(n_r - 1)))
    seeds = [run_seed(sweep.spec.seed, r) for r in range(n_r)]
    runs = []
    for p, point in enumerate(sweep.points):
        for v, exp in sweep.experiments.items():
            overrides = list(sweep.spec.set.items()) + list(sweep.variant_sets[v].items()) \
                + list(point.items())
            for r in range(n_r):
                runs.append(Run(f"p{p:0{wp}d}-{v}-r{r:0{wr}d}", p, v, r, seeds[r], str(exp),
                                overrides, dict(point)))
    return runs
