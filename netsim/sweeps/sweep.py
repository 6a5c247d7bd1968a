"""``netsim sweep``: Monte-Carlo sweeps over experiment files.

A sweep file names a base experiment, variants of it (other controllers, on
the same seeds: paired), parameters by dotted path (grid values, ranges,
random or Latin-hypercube samples) and a number of replicates. It is checked
like an experiment file, every problem at once as ``file:line:column``, and
every parameter's values and every variant's overrides are applied to the
base experiment and validated by the experiment's own model before any run
starts.

A run is (parameter point p, variant v, replicate r). Its seed is
``SeedSequence(sweep_seed, spawn_key=(r,)).generate_state(1)[0]``: a function
of the sweep seed and the replicate index only, never of the order of
execution or the number of workers. Variants and parameter points share the
seeds of a replicate (common random numbers), which is what makes the
comparisons paired.

The output folder holds ``sweep.yaml`` (the resolved sweep: absolute paths,
every value written out; itself a sweep file giving the same runs),
``manifest.json`` (versions, git revision, seed, sessions), ``journal.jsonl``
(one fsynced JSON line per finished run, append-only: ``--resume`` skips
what it holds), ``summary.parquet`` (one row per run) and, with
``--keep-logs``, ``runs/<run_id>/{run.mcap,metrics.json}``.
"""
from __future__ import annotations

import copy
import hashlib
import itertools
import json
import math
import os
import platform
import re
import shlex
import sys
import time
from dataclasses import dataclass, field
from importlib import metadata as importlib_metadata
from pathlib import Path
from typing import Any, Literal

import numpy as np
import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from ..experiments import (ExperimentError, Issue, load_yaml, locate, parse_override,
                         pydantic_issues, validate)
from .pool import (DaskPool, InlinePool, LocalPool, PoolError, RunProgress, import_plugin,
                   now_iso)
from ..core.seeding import spawn_key

#: Metrics measured on the wall clock (they differ between two runs of the same
#: seed): their summary columns are ``wall.<path>`` instead of ``metric.<path>``.
WALL_CLOCK_METRICS = ("run.*wall_s", "*.qp_time.*_ms", "qp.time.*_ms", "*.qp.time.*_ms")
#: Metrics left out of the summary (the seed has its own column).
SKIPPED_METRICS = ("run.seed",)
SAMPLED_GROUP = "sampled"
_SAMPLING_KEY = "netsim.sweep/sampling"
_CHECK_VALUES_MAX = 64      # distinct values of a parameter validated one by one


# -- the sweep file model -------------------------------------------------------------------
class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


class RangeSpec(Strict):
    """``num`` evenly spaced values from ``start`` to ``stop`` (both included)."""

    start: float
    stop: float
    num: int = Field(ge=1)
    scale: Literal["linear", "log"] = "linear"

    @model_validator(mode="after")
    def _log_positive(self) -> "RangeSpec":
        if self.scale == "log" and (self.start <= 0 or self.stop <= 0):
            raise ValueError("a log range needs start > 0 and stop > 0")
        return self

    def values(self) -> list[float]:
        if self.scale == "log":
            v = np.geomspace(self.start, self.stop, self.num)
        else:
            v = np.linspace(self.start, self.stop, self.num)
        return [float(f"{x:.12g}") for x in v]     # 0.15, not 0.15000000000000002


class SampleSpec(Strict):
    """``n`` values drawn in [low, high]: independently (``uniform``) or as a
    Latin hypercube (``lhs``). All sampled parameters of a sweep are drawn
    jointly (one design over all of them), so they share ``n`` and ``method``."""

    low: float
    high: float
    n: int = Field(ge=1)
    method: Literal["uniform", "lhs"] = "lhs"
    scale: Literal["linear", "log"] = "linear"
    integer: bool = False

    @model_validator(mode="after")
    def _bounds(self) -> "SampleSpec":
        if not self.high > self.low:
            raise ValueError("high must be greater than low")
        if self.scale == "log" and self.low <= 0:
            raise ValueError("a log-scale sample needs low > 0")
        return self


class ParameterSpec(Strict):
    """One varied field: exactly one of ``values``, ``range``, ``sample``.
    Grid parameters (values, range) form a Cartesian product, except those
    sharing a ``group``, which vary together (zipped: as many values each)."""

    values: list[Any] | None = Field(None, min_length=1)
    range: RangeSpec | None = None
    sample: SampleSpec | None = None
    group: str | None = Field(None, pattern=r"^\w+$")

    @model_validator(mode="after")
    def _one_kind(self) -> "ParameterSpec":
        given = [k for k in ("values", "range", "sample") if getattr(self, k) is not None]
        if len(given) != 1:
            raise ValueError("give exactly one of values, range, sample"
                             + (f" (got {', '.join(given)})" if given else ""))
        if self.sample is not None and self.group is not None:
            raise ValueError("sampled parameters are drawn jointly already; group is for "
                             "values and ranges")
        return self

    def grid(self) -> list[Any]:
        return list(self.values) if self.values is not None else self.range.values()


class VariantSpec(Strict):
    """A variant: another experiment file instead of the base, and overrides
    by dotted path (``set: {setup.controller: robust_dpc}``)."""

    experiment: str | None = None
    set: dict[str, Any] = Field(default_factory=dict)


class SweepFile(Strict):
    """The top level of a sweep file."""

    name: str
    description: str | None = None
    base: str
    seed: int = Field(ge=0)
    replicates: int = Field(ge=1)
    retries: int = Field(1, ge=0)
    timeout_s: float | None = Field(None, gt=0)
    imports: list[str] = Field(default_factory=list)
    set: dict[str, Any] = Field(default_factory=dict)
    variants: dict[str, VariantSpec | None] = Field(default_factory=dict)
    parameters: dict[str, ParameterSpec] = Field(default_factory=dict)
    metrics: list[str] = Field(default_factory=list)
    wall_clock_metrics: list[str] = Field(default_factory=list)


_PATH_RE = re.compile(r"^[A-Za-z_]\w*(\.\w+)*$")
_NAME_RE = re.compile(r"^[A-Za-z0-9_]+$")
METRIC_RE = re.compile(r"^(?:(max|min|sum|mean)\(([\w.*]+)\)|([\w.*]+))$")


_PLACEHOLDERS = {"name": "?", "seed": 0, "replicates": 1}


class SweepError(RuntimeError):
    """The output folder does not fit this sweep."""


# -- runs -----------------------------------------------------------------------------------
def run_seed(sweep_seed: int, replicate: int) -> int:
    """The seed of every run of replicate ``replicate``."""
    return int(np.random.SeedSequence(sweep_seed, spawn_key=(replicate,)).generate_state(1)[0])


def dotted(path: str) -> tuple:
    """``setup.x0_deviation.4`` -> ("setup", "x0_deviation", 4)."""
    return tuple(int(p) if p.isdigit() else p for p in path.split("."))


@dataclass
class Run:
    """One run of a sweep."""

    run_id: str
    point: int
    variant: str
    replicate: int
    seed: int
    experiment: str                    # absolute path
    overrides: list[tuple[str, Any]]   # dotted path, value; applied in order
    params: dict[str, Any]

    def reproduce(self) -> str:
        """The ``netsim run`` command that repeats this run alone."""
        sets = " ".join(f"--set {shlex.quote(f'{k}={json.dumps(v)}')}"
                        for k, v in self.overrides)
        return f"netsim run {shlex.quote(self.experiment)} --seed {self.seed} {sets}".strip()


@dataclass
class Sweep:
    """A validated sweep file, expanded into its runs."""

    file: Path
    spec: SweepFile
    experiments: dict[str, Path]        # variant -> experiment file
    variant_sets: dict[str, dict[str, Any]]
    imports: list[str]                  # module names and absolute .py paths
    grid: dict[str, tuple[list[Any], str | None]]   # path -> (values, group)
    sampled: dict[str, list[Any]]
    points: list[dict[str, Any]]
    runs: list[Run] = field(default_factory=list)

    @property
    def variants(self) -> list[str]:
        return list(self.experiments)

    @property
    def parameters(self) -> list[str]:
        return list(self.grid) + list(self.sampled)

    @property
    def wall_clock_patterns(self) -> list[str]:
        return list(WALL_CLOCK_METRICS) + list(self.spec.wall_clock_metrics)

    def execution_order(self) -> list[Run]:
        """Replicate by replicate: a partial sweep already holds balanced, paired
        results at every point (the order never changes a run's seed)."""
        rank = {v: i for i, v in enumerate(self.variants)}
        return sorted(self.runs, key=lambda r: (r.replicate, r.point, rank[r.variant]))

    def tasks(self, runs: list[Run], log_root: Path | None = None) -> list[dict[str, Any]]:
        """The tasks of :func:`netsim.sweeps.pool.execute` for ``runs`` (with a log
        folder per run under ``log_root``, or none)."""
        return [{"run_id": r.run_id, "experiment": r.experiment, "seed": r.seed,
                 "overrides": [[list(dotted(k)), v] for k, v in r.overrides],
                 "imports": self.imports,
                 "log_dir": str(log_root / r.run_id) if log_root else None} for r in runs]

    def file_hashes(self) -> dict[str, str]:
        files = {str(p) for p in self.experiments.values()}
        files |= {i for i in self.imports if i.endswith(".py")}
        return {f: hashlib.sha256(Path(f).read_bytes()).hexdigest() for f in sorted(files)}

    @property
    def fingerprint(self) -> str:
        """A digest of every run (id, experiment contents, overrides, seed) and
        of imported plug-in files: equal for two sweeps that run the same."""
        hashes = self.file_hashes()
        rows = [[r.run_id, hashes[r.experiment], r.overrides, r.seed] for r in self.runs]
        rows.append(sorted(v for k, v in hashes.items() if k.endswith(".py")))
        blob = json.dumps(rows, sort_keys=True, default=str).encode()
        return hashlib.sha256(blob).hexdigest()

    def resolved(self) -> dict[str, Any]:
        """The sweep as a sweep file with absolute paths and every value
        written out (sampled values as a group): loading it gives the same runs."""
        s = self.spec
        params: dict[str, Any] = {}
        for path, (values, group) in self.grid.items():
            params[path] = {"values": values, **({"group": group} if group else {})}
        for path, values in self.sampled.items():
            params[path] = {"values": values, "group": SAMPLED_GROUP}
        out: dict[str, Any] = {"name": s.name}
        if s.description:
            out["description"] = s.description
        out.update(base=str(self.experiments[self.variants[0]]), seed=s.seed,
                   replicates=s.replicates, retries=s.retries)
        if s.timeout_s is not None:
            out["timeout_s"] = s.timeout_s
        out.update(imports=self.imports, set=dict(s.set),
                   variants={v: {"experiment": str(p), "set": self.variant_sets[v]}
                             for v, p in self.experiments.items()},
                   parameters=params, metrics=list(s.metrics),
                   wall_clock_metrics=list(s.wall_clock_metrics))
        return out


# -- loading and validation -----------------------------------------------------------------
def load_sweep(path: str | Path, overrides: list[str] | None = None,
               replicates: int | None = None) -> Sweep:
    """Read, validate and expand a sweep file; ``overrides`` (``key.path=value``,
    as ``--set``) apply to every variant, after the variant's own ``set``;
    ``replicates`` replaces the file's. Raises :class:`ExperimentError` with
    every problem (file:line:column) before anything runs."""
    path = Path(path)
    file = str(path)
    data, marks = load_yaml(path)
    if not isinstance(data, dict):
        raise ExperimentError([Issue(file, 1, 1, "(top level)", "expected a mapping of fields")])
    if replicates is not None:
        data["replicates"] = replicates
    issues: list[Issue] = []
    try:
        spec = SweepFile.model_validate(data)
    except ValidationError as exc:
        # report these, and go on with the sections that are valid (every problem at once)
        issues = pydantic_issues(file, exc, marks)
        bad = {err["loc"][0] for err in exc.errors() if err["loc"]}
        patched = {k: v for k, v in data.items() if k not in bad}
        patched.update({k: v for k, v in _PLACEHOLDERS.items() if k in bad})
        try:
            spec = SweepFile.model_validate(patched) if "base" not in bad else None
        except ValidationError:
            spec = None
        if spec is None:
            raise ExperimentError(sorted(issues, key=lambda i: (i.line, i.column))) from None

    def issue(loc: tuple, fld: str, msg: str) -> None:
        line, col = locate(marks, loc)
        issues.append(Issue(file, line, col, fld, msg))

    cli: dict[str, Any] = {}
    for text in overrides or []:
        try:
            loc, value = parse_override(text)
        except ValueError as exc:
            issues.append(Issue("(command line)", 0, 0, "--set", str(exc)))
            continue
        cli[".".join(str(p) for p in loc)] = value
    here = path.resolve().parent

    def experiment_file(rel: str, loc: tuple) -> Path | None:
        p = (here / rel).resolve()
        if not p.is_file():
            issue(loc, ".".join(map(str, loc)), f"no such experiment file: {p}")
            return None
        return p

    base = experiment_file(spec.base, ("base",))
    experiments: dict[str, Path] = {}
    variant_sets: dict[str, dict[str, Any]] = {}
    for name, v in (spec.variants or {"base": None}).items():
        v = v or VariantSpec()
        if not _NAME_RE.match(name):
            issue(("variants", name), f"variants.{name}",
                  "a variant name is letters, digits and _ (it is part of run ids)")
        exp = experiment_file(v.experiment, ("variants", name, "experiment")) \
            if v.experiment is not None else base
        if exp is not None:
            experiments[name] = exp
        variant_sets[name] = {**v.set, **cli}
    sets_seen = [("set", k) for k in spec.set] + \
        [("variants", n, "set", k) for n, v in spec.variants.items() if v for k in v.set]
    for loc in sets_seen + [("parameters", k) for k in spec.parameters]:
        _check_path_syntax(loc, issue)
    for k in cli:
        if not _PATH_RE.match(k) or k.split(".")[0] == "seed":
            issues.append(Issue("(command line)", 0, 0, f"--set {k}",
                                "not a dotted path of the experiment (and not seed)"))
    for i, m in enumerate(spec.metrics):
        if not METRIC_RE.match(m):
            issue(("metrics", i), f"metrics.{i}",
                  f"{m!r}: a metric is a dotted path (* for any levels) or "
                  "max(...), min(...), sum(...), mean(...) of one")
    imports = []
    for i, entry in enumerate(spec.imports):
        target = str((here / entry).resolve()) if entry.endswith(".py") else entry
        try:
            import_plugin(target)
        except Exception as exc:   # noqa: BLE001 - any import failure is the file's problem
            issue(("imports", i), f"imports.{i}", f"cannot import {entry}: "
                  f"{type(exc).__name__}: {exc}")
            continue
        imports.append(target)
    n_issues = len(issues)
    grid, sampled = _expand_parameters(spec, issue)
    points = _points(spec, grid, sampled) if len(issues) == n_issues else []
    sweep = Sweep(path, spec, experiments, variant_sets, imports, grid, sampled, points)
    if len(imports) == len(spec.imports):       # else every setup kind may look unknown
        issues += _check_against_experiments(sweep, marks)
    if issues:
        raise ExperimentError(sorted(issues, key=lambda i: (i.file, i.line, i.column)))
    sweep.runs = _runs(sweep)
    return sweep


def _check_path_syntax(loc: tuple, issue: Any) -> None:
    key = loc[-1]
    name = ".".join(map(str, loc))
    if not _PATH_RE.match(key):
        issue(loc, name, f"{key!r} is not a dotted path (like networks.uwb.mean_s)")
    elif key.split(".")[0] == "seed":
        issue(loc, name, "the sweep sets every run's seed (from seed and replicates); "
              "vary replicates instead")


def _expand_parameters(spec: SweepFile, issue: Any
                       ) -> tuple[dict[str, tuple[list[Any], str | None]], dict[str, list[Any]]]:
    grid: dict[str, tuple[list[Any], str | None]] = {}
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
        sampled = _sample(samples, spec.seed, first.n, first.method)
    return grid, sampled


def _sample(samples: dict[str, SampleSpec], seed: int, n: int, method: str
            ) -> dict[str, list[Any]]:
    """One joint design of ``n`` points over every sampled parameter, from a
    stream of the sweep seed reserved for sampling (not a replicate's)."""
    rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=spawn_key(_SAMPLING_KEY)))
    d = len(samples)
    if method == "lhs":
        from scipy.stats import qmc
        try:
            u = qmc.LatinHypercube(d=d, rng=rng).random(n)
        except TypeError:      # scipy < 1.15
            u = qmc.LatinHypercube(d=d, seed=rng).random(n)
    else:
        u = rng.random((n, d))
    out = {}
    for j, (path, s) in enumerate(samples.items()):
        if s.scale == "log":
            col = np.exp(np.log(s.low) + u[:, j] * (np.log(s.high) - np.log(s.low)))
        else:
            col = s.low + u[:, j] * (s.high - s.low)
        out[path] = [int(round(x)) for x in col] if s.integer else [float(x) for x in col]
    return out


def _points(spec: SweepFile, grid: dict, sampled: dict) -> list[dict[str, Any]]:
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


def _runs(sweep: Sweep) -> list[Run]:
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


def _cached_loader(cache: dict[str, tuple[Any, dict]]) -> Any:
    def loader(path: str | Path) -> tuple[Any, dict]:
        key = str(path)
        if key not in cache:
            cache[key] = load_yaml(path)
        data, marks = cache[key]
        return copy.deepcopy(data), marks
    return loader


def _check_against_experiments(sweep: Sweep, marks: dict) -> list[Issue]:
    """Apply every override and every parameter value to the variants'
    experiment files and validate them with the experiment model; a problem
    is reported at the sweep file's line that caused it."""
    file = str(sweep.file)
    loader = _cached_loader({})
    issues: dict[tuple, Issue] = {}

    def attempt(exp: Path, over: dict[str, Any]) -> list[Issue] | None:
        try:
            validate(exp, {dotted(k): v for k, v in over.items()}, loader=loader)
        except ExperimentError as exc:
            return exc.issues
        except (TypeError, IndexError, KeyError, AttributeError) as exc:
            return [Issue(str(exp), 0, 0, "(path)", f"cannot set this path: {exc}")]
        return None

    # one issue per sweep line and inner problem, naming every value and file that had it
    found: dict[tuple, tuple[list[str], list[str]]] = {}

    def report(loc: tuple | None, fld: str, inner: list[Issue], what: str, exp: Path) -> None:
        where = ("(command line)", 0, 0) if loc is None else (file, *locate(marks, loc))
        for i in inner:
            whats, files = found.setdefault((*where, fld, i.field, i.message), ([], []))
            if what not in whats:
                whats.append(what)
            if exp.name not in files:
                files.append(exp.name)

    checked: dict[tuple, list[Issue] | None] = {}
    for v, exp in sweep.experiments.items():
        own = attempt(exp, {})
        if own is not None:
            for i in own:
                issues.setdefault((i.file, i.line, i.column, i.field, i.message), i)
            continue
        common: dict[str, Any] = {}
        ok = True
        layers = [(("set", k), k, val) for k, val in sweep.spec.set.items()]
        variant = sweep.spec.variants.get(v) or VariantSpec()
        layers += [(("variants", v, "set", k), k, val) for k, val in variant.set.items()]
        layers += [(None, k, val) for k, val in sweep.variant_sets[v].items()
                   if k not in variant.set or variant.set[k] != val]
        for loc, k, val in layers:
            key = (str(exp), k, json.dumps(val, default=str))
            if key not in checked:
                checked[key] = attempt(exp, {k: val})
            inner = checked[key]
            if inner is not None:
                ok = False
                fld = ".".join(map(str, loc)) if loc else f"--set {k}"
                report(loc, fld, inner, f"{k}={val!r}", exp)
            else:
                common[k] = val      # the parameters are checked on top of the valid ones
        if ok:
            inner = attempt(exp, common)
            if inner is not None:
                ok = False
                report(("variants", v), f"variants.{v}", inner, "the overrides together", exp)
        bad_param = not ok
        for path in sweep.parameters:
            values = sweep.grid[path][0] if path in sweep.grid else sweep.sampled[path]
            for val in _some(_distinct(values)):
                inner = attempt(exp, {**common, path: val})
                if inner is not None:
                    bad_param = True
                    report(("parameters", path), f"parameters.{path}", inner,
                           f"value {val!r}", exp)
        if bad_param:
            continue
        for point in _some(sweep.points):
            inner = attempt(exp, {**common, **point})
            if inner is not None:
                report(("parameters",), "parameters", inner, f"point {point}", exp)
    for (f, line, col, fld, ifield, imsg), (whats, files) in found.items():
        whats = [whats[0]] + [w.removeprefix("value ") for w in whats[1:]]
        issues.setdefault((f, line, col, fld, imsg), Issue(
            f, line, col, fld, f"{ifield}: {imsg} ({', '.join(whats)} in {', '.join(files)})"))
    return list(issues.values())


def _distinct(values: list[Any]) -> list[Any]:
    seen, out = set(), []
    for v in values:
        key = json.dumps(v, sort_keys=True, default=str)
        if key not in seen:
            seen.add(key)
            out.append(v)
    return out


def _some(items: list[Any]) -> list[Any]:
    """All of ``items``, or the first, the last and evenly spaced ones between."""
    if len(items) <= _CHECK_VALUES_MAX:
        return items
    idx = np.unique(np.linspace(0, len(items) - 1, _CHECK_VALUES_MAX).round().astype(int))
    return [items[i] for i in idx]


# -- the journal ----------------------------------------------------------------------------
class Journal:
    """``journal.jsonl``: one JSON line per finished run, appended, flushed and
    fsynced line by line. Only newline-terminated lines count: a line torn by
    a kill is ignored when read and cut off before the next append."""

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self._f: Any = None

    def read(self) -> dict[str, dict[str, Any]]:
        """Finished runs by id (a later line for the same run wins)."""
        if not self.path.exists():
            return {}
        entries = {}
        for line in self.path.read_bytes().split(b"\n")[:-1]:
            try:
                entry = json.loads(line)
            except ValueError:
                continue
            if isinstance(entry, dict) and "run_id" in entry:
                entries[entry["run_id"]] = entry
        return entries

    def open(self) -> None:
        if self.path.exists():
            raw = self.path.read_bytes()
            cut = raw.rfind(b"\n") + 1
            if cut < len(raw):
                with open(self.path, "r+b") as f:
                    f.truncate(cut)
        self._f = open(self.path, "ab")

    def append(self, entry: dict[str, Any]) -> None:
        self._f.write((json.dumps(entry, default=_json_default) + "\n").encode())
        self._f.flush()
        os.fsync(self._f.fileno())

    def close(self) -> None:
        if self._f is not None:
            self._f.close()
            self._f = None


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    return str(value)


# -- the summary ----------------------------------------------------------------------------
def flatten(tree: Any, prefix: str = "") -> dict[str, Any]:
    """Nested dicts and lists to ``a.b.0.c`` keys; numbers only (bools as 0/1,
    None as NaN; strings are left out)."""
    out: dict[str, Any] = {}
    if isinstance(tree, dict):
        items = tree.items()
    elif isinstance(tree, (list, tuple)):
        items = enumerate(tree)
    else:
        if isinstance(tree, bool):
            out[prefix] = int(tree)
        elif isinstance(tree, (int, float)) or tree is None:
            out[prefix] = float("nan") if tree is None else tree
        return out
    for k, v in items:
        out.update(flatten(v, f"{prefix}.{k}" if prefix else str(k)))
    return out


def _glob(pattern: str) -> re.Pattern:
    """A dotted-path pattern: a level ``*`` stands for one or more whole levels,
    a ``*`` inside a level for any characters but a dot (``run.*wall_s``)."""
    parts = [r"[^.]+(?:\.[^.]+)*" if p == "*" else
             "[^.]*".join(re.escape(q) for q in p.split("*")) for p in pattern.split(".")]
    return re.compile("^" + r"\.".join(parts) + "$")


def summary_rows(sweep: Sweep, entries: dict[str, dict[str, Any]]) -> list[dict[str, Any]]:
    """One row per journalled run of ``sweep``, sorted by run id."""
    wall = [_glob(p) for p in sweep.wall_clock_patterns]
    skipped = set(SKIPPED_METRICS)
    rows = []
    for run in sorted(sweep.runs, key=lambda r: r.run_id):
        e = entries.get(run.run_id)
        if e is None:
            continue
        row: dict[str, Any] = {"run_id": run.run_id, "point": run.point, "variant": run.variant}
        for p in sweep.parameters:
            row[f"param.{p}"] = run.params.get(p)
        row.update(replicate=run.replicate, seed=run.seed, status=e["status"],
                   error=_first_line(e.get("error")), attempts=e.get("attempts"))
        for k, v in flatten(e.get("metrics") or {}).items():
            if k in skipped:
                continue
            row[("wall." if any(g.match(k) for g in wall) else "metric.") + k] = v
        row.update({"wall.run_s": e.get("wall_s"), "wall.worker": e.get("worker"),
                    "wall.finished_at": e.get("finished_at")})
        rows.append(row)
    return rows


def _first_line(text: str | None) -> str | None:
    if not text:
        return None
    lines = text.strip().splitlines()
    return lines[0] + (f" (+{len(lines) - 1} lines)" if len(lines) > 1 else "")


def _column(values: list[Any]) -> Any:
    import pyarrow as pa

    present = [v for v in values if v is not None]
    if present and all(isinstance(v, bool) for v in present):
        return pa.array(values, pa.bool_())
    if present and all(isinstance(v, int) and not isinstance(v, bool) for v in present):
        return pa.array(values, pa.int64())
    if present and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in present):
        return pa.array([None if v is None else float(v) for v in values], pa.float64())
    if all(v is None or isinstance(v, str) for v in values):
        return pa.array(values, pa.string())
    return pa.array([None if v is None else json.dumps(v) for v in values], pa.string())


def summary_table(rows: list[dict[str, Any]]) -> Any:
    """The rows as a pyarrow table: the run's columns, then ``metric.*`` and
    ``wall.*`` columns in sorted order (null where a run lacks one)."""
    import pyarrow as pa

    head = []
    for row in rows:
        for k in row:
            if not k.startswith(("metric.", "wall.")) and k not in head:
                head.append(k)
    if not head:
        head = ["run_id", "point", "variant", "replicate", "seed", "status", "error", "attempts"]
    tail = sorted({k for row in rows for k in row if k.startswith("metric.")}) + \
        sorted({k for row in rows for k in row if k.startswith("wall.")})
    return pa.table({k: _column([row.get(k) for row in rows]) for k in head + tail})


def write_summary(path: Path, rows: list[dict[str, Any]]) -> None:
    import pyarrow.parquet as pq

    tmp = path.with_suffix(".parquet.tmp")
    pq.write_table(summary_table(rows), tmp)
    os.replace(tmp, path)


def deterministic_columns(names: list[str]) -> list[str]:
    """Columns that depend only on the sweep file and the seeds (not ``wall.*``)."""
    return [n for n in names if not n.startswith("wall.")]


def compare_summaries(a: str | Path, b: str | Path) -> list[str]:
    """Differences between two ``summary.parquet`` files on their deterministic
    columns (empty: the same runs with the same results)."""
    import pyarrow.parquet as pq

    ta, tb = pq.read_table(a), pq.read_table(b)
    ca, cb = deterministic_columns(ta.column_names), deterministic_columns(tb.column_names)
    if ca != cb:
        return [f"columns differ: only in {a}: {sorted(set(ca) - set(cb))}, "
                f"only in {b}: {sorted(set(cb) - set(ca))}"]
    ra, rb = ta.select(ca).to_pylist(), tb.select(cb).to_pylist()
    if len(ra) != len(rb):
        return [f"{len(ra)} rows against {len(rb)}"]
    diffs = []
    for x, y in zip(ra, rb):
        for k in ca:
            u, v = x[k], y[k]
            same = u == v or (isinstance(u, float) and isinstance(v, float)
                              and math.isnan(u) and math.isnan(v))
            if not same:
                diffs.append(f"{x['run_id']}: {k}: {u!r} != {v!r}")
    return diffs


# -- running a sweep ------------------------------------------------------------------------
@dataclass
class SweepOutcome:
    """What one invocation of :func:`run_sweep` did."""

    out: Path
    total: int
    ok: int
    failed: int
    ran: int
    skipped: int
    wall_s: float
    complete: bool


def package_versions() -> dict[str, str]:
    from ..experiments.runner import versions

    out = versions()
    for name in ("pyarrow", "dask", "distributed", "pyyaml"):
        try:
            out[name] = importlib_metadata.version(name)
        except importlib_metadata.PackageNotFoundError:
            pass
    return out


def _manifest(sweep: Sweep, out: Path) -> dict[str, Any]:
    from ..experiments.runner import git_revision

    return {"sweep": sweep.spec.name, "sweep_file": str(sweep.file.resolve()),
            "seed": sweep.spec.seed, "replicates": sweep.spec.replicates,
            "runs": len(sweep.runs), "points": len(sweep.points), "variants": sweep.variants,
            "parameters": sweep.parameters, "started": now_iso(),
            "git_revision": git_revision(), "versions": package_versions(),
            "python": sys.version.split()[0], "platform": platform.platform(),
            "files": sweep.file_hashes(), "fingerprint": sweep.fingerprint,
            "wall_clock_columns": ["wall.run_s", "wall.worker", "wall.finished_at"]
            + [f"wall.{p}" for p in sweep.wall_clock_patterns],
            "seeding": "seed of replicate r = SeedSequence(seed, spawn_key=(r,))"
                       ".generate_state(1)[0], shared by every variant and point",
            "sessions": [], "complete": False}


def _write_json(path: Path, data: Any) -> None:
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text(json.dumps(data, indent=2, default=_json_default))
    os.replace(tmp, path)


def default_workers() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:      # pragma: no cover - not Linux
        return os.cpu_count() or 1


def _preload() -> list[str]:
    from importlib.metadata import entry_points

    return [ep.module for ep in entry_points(group="netsim.setups")]


def _lock(out: Path) -> Any:
    """Hold ``DIR/.lock`` while the sweep writes there (released by the kernel
    when this process ends, however it ends)."""
    import fcntl

    f = open(out / ".lock", "w")
    try:
        fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        f.close()
        raise SweepError("another netsim sweep is writing to this folder") from None
    return f


def run_sweep(file: str | Path, out: str | Path, *, workers: int | None = None,
              scheduler: Any = None, resume: bool = False, retry_failed: bool = False,
              keep_logs: bool = False, overrides: list[str] | None = None,
              replicates: int | None = None, progress: bool = True) -> SweepOutcome:
    """Run (or with ``resume``, continue) a sweep into ``out``; see the module
    docstring. ``workers``: local processes (default: one per core; 0: in this
    process); ``scheduler``: a Dask scheduler address (or ``Client``) instead."""
    sweep = load_sweep(file, overrides, replicates)      # every error before anything runs
    out = Path(out)
    journal = Journal(out / "journal.jsonl")
    manifest_path = out / "manifest.json"
    if journal.path.exists() or manifest_path.exists():
        if not resume:
            raise SweepError("already holds a sweep: --resume continues it, or choose "
                             "another --out")
        manifest = json.loads(manifest_path.read_text()) if manifest_path.exists() else None
        if manifest is not None and manifest["fingerprint"] != sweep.fingerprint:
            changed = [f for f, h in sweep.file_hashes().items()
                       if manifest.get("files", {}).get(f, h) != h]
            raise SweepError(
                "holds a different sweep: " + (f"changed since it started: {', '.join(changed)}"
                                               if changed else
                                               f"{manifest['runs']} runs there, "
                                               f"{len(sweep.runs)} here, or other values")
                + " (resume with the same file, --set and --replicates)")
    else:
        manifest = None
    if scheduler is not None:            # connect before anything is written
        pool: Any = DaskPool(scheduler, sweep.spec.timeout_s)
    elif workers == 0:
        pool = InlinePool()
    else:
        n = workers or default_workers()
        pool = LocalPool(n, sweep.spec.retries, sweep.spec.timeout_s, sweep.imports,
                         _preload() + [i for i in sweep.imports if not i.endswith(".py")])
    out.mkdir(parents=True, exist_ok=True)
    lock = _lock(out)
    if manifest is None:
        manifest = _manifest(sweep, out)
        head = (f"# netsim sweep: {sweep.file} resolved on {now_iso()}\n"
                f"# {len(sweep.points)} points x {len(sweep.variants)} variants x "
                f"{sweep.spec.replicates} replicates = {len(sweep.runs)} runs\n")
        (out / "sweep.yaml").write_text(head + yaml.safe_dump(sweep.resolved(), sort_keys=False))
    done = {k: e for k, e in journal.read().items() if k in {r.run_id for r in sweep.runs}}
    todo = [r for r in sweep.execution_order()
            if r.run_id not in done or (retry_failed and done[r.run_id]["status"] != "ok")]
    session = {"started": now_iso(), "executor": pool.name, "to_run": len(todo),
               "resume": resume}
    manifest["sessions"].append(session)
    _write_json(manifest_path, manifest)
    runs = {r.run_id: r for r in sweep.runs}
    tasks = sweep.tasks(todo, (out / "runs").resolve() if keep_logs else None)
    kept = {k: e for k, e in done.items() if k not in {t["run_id"] for t in tasks}}
    bar = RunProgress(len(sweep.runs), len(kept), enabled=progress)
    bar.failed = sum(e["status"] != "ok" for e in kept.values())
    ran = 0

    def on_result(result: dict[str, Any]) -> None:
        nonlocal ran
        run = runs[result["run_id"]]
        entry = {"run_id": run.run_id, "point": run.point, "variant": run.variant,
                 "replicate": run.replicate, "seed": run.seed, "params": run.params,
                 **{k: result.get(k) for k in ("status", "error", "attempts", "metrics",
                                               "wall_s", "worker", "finished_at",
                                               "started_unix_s")},
                 "reproduce": run.reproduce()}
        if result.get("traceback"):
            entry["traceback"] = result["traceback"]
        journal.append(entry)
        done[run.run_id] = entry
        ran += 1
        bar.update(entry["status"])

    t0 = time.perf_counter()
    complete = False
    journal.open()
    try:
        pool.run(tasks, on_result)
        complete = all(r.run_id in done for r in sweep.runs)
    finally:
        journal.close()
        bar.close()
        write_summary(out / "summary.parquet", summary_rows(sweep, done))
        wall = time.perf_counter() - t0
        failed = sum(e["status"] != "ok" for e in done.values())
        session.update(finished=now_iso(), wall_s=round(wall, 3), ran=ran, complete=complete)
        manifest.update(complete=complete, done=len(done), failed=failed)
        _write_json(manifest_path, manifest)
        lock.close()
    return SweepOutcome(out, len(sweep.runs), len(done) - failed, failed, ran,
                        len(sweep.runs) - len(tasks), wall, complete)


def describe(sweep: Sweep) -> str:
    """What ``--dry-run`` prints: the expansion, without running anything."""
    lines = [f"{sweep.file}: {sweep.spec.name}",
             f"  {len(sweep.points)} points x {len(sweep.variants)} variants "
             f"({', '.join(sweep.variants)}) x {sweep.spec.replicates} replicates "
             f"= {len(sweep.runs)} runs; sweep seed {sweep.spec.seed}"]
    for path in sweep.parameters:
        values = sweep.grid[path][0] if path in sweep.grid else sweep.sampled[path]
        shown = ", ".join(f"{v:.6g}" if isinstance(v, float) else str(v) for v in values[:8])
        more = f", ... ({len(values)} values)" if len(values) > 8 else ""
        how = "sampled" if path in sweep.sampled else (
            f"group {sweep.grid[path][1]}" if sweep.grid[path][1] else "grid")
        lines.append(f"  {path} ({how}): {shown}{more}")
    for v, exp in sweep.experiments.items():
        sets = ", ".join(f"{k}={val!r}" for k, val in sweep.variant_sets[v].items())
        lines.append(f"  variant {v}: {exp}" + (f" with {sets}" if sets else ""))
    seeds = ", ".join(str(run_seed(sweep.spec.seed, r)) for r in range(
        min(3, sweep.spec.replicates)))
    lines.append(f"  seeds of replicates 0, 1, 2: {seeds}")
    return "\n".join(lines)


def main(args: Any) -> int:
    """``netsim sweep`` (called by :mod:`netsim.cli`)."""
    if not args.dry_run and not args.out:
        print("netsim sweep: --out DIR is required (or --dry-run)", file=sys.stderr)
        return 2
    try:
        if args.dry_run:
            print(describe(load_sweep(args.file, args.set, args.replicates)))
            return 0
        outcome = run_sweep(args.file, args.out, workers=args.workers,
                            scheduler=args.scheduler, resume=args.resume,
                            retry_failed=args.retry_failed, keep_logs=args.keep_logs,
                            overrides=args.set, replicates=args.replicates,
                            progress=not args.quiet)
    except ExperimentError as exc:
        print(str(exc), file=sys.stderr)
        return 1
    except SweepError as exc:
        print(f"{args.out}: {exc}", file=sys.stderr)
        return 1
    except PoolError as exc:
        print(f"{args.file}: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"\ninterrupted; the finished runs are in {args.out}/journal.jsonl and "
              f"summary.parquet; --resume continues", file=sys.stderr)
        return 130
    o = outcome
    print(f"{args.file}: {o.ok} ok, {o.failed} failed of {o.total} runs ({o.ran} run now, "
          f"{o.skipped} done before) in {o.wall_s:.1f} s -> {o.out}/summary.parquet")
    return 0
