"""A sweep checked against its experiments before anything runs: every
override and every parameter value applied to the variants' experiment files
and validated by the experiment's own model, each problem reported at the
sweep file's line that caused it."""
from __future__ import annotations

import copy
import json
from pathlib import Path
from typing import Any, Callable

import numpy as np

from ..experiments.issues import COMMAND_LINE, ExperimentError, Issue, locate
from ..experiments import load_yaml, validate
from .patterns import dotted
from .runs import Sweep
from .spec import VariantSpec

#: Distinct values of a parameter validated one by one (more: a spread of them).
CHECK_VALUES_MAX = 64
#: The "file" of an issue caused by the command line's ``--set``.


def check_against_experiments(sweep: Sweep, marks: dict) -> list[Issue]:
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
        where = (COMMAND_LINE, 0, 0) if loc is None else (file, *locate(marks, loc))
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
        every = {k: val for _, k, val in layers}
        if attempt(exp, every) is None:
            # valid together: each layer alone may not be (a network and the
            # field that names it, set by two lines), and then none is at fault
            layers, common = [], every
        for loc, k, val in layers:
            # each line on top of the valid ones before it (a network the
            # variant defines is there for the field that names it)
            key = (str(exp), json.dumps(common, default=str, sort_keys=True), k,
                   json.dumps(val, default=str))
            if key not in checked:
                checked[key] = attempt(exp, {**common, k: val})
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


def _cached_loader(cache: dict[str, tuple[Any, dict]]
                   ) -> Callable[[str | Path], tuple[Any, dict]]:
    """``load_yaml`` reading each file once (a fresh copy of its data per call:
    validation writes the overrides into it)."""
    def loader(path: str | Path) -> tuple[Any, dict]:
        key = str(path)
        if key not in cache:
            cache[key] = load_yaml(path)
        data, marks = cache[key]
        return copy.deepcopy(data), marks
    return loader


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
    if len(items) <= CHECK_VALUES_MAX:
        return items
    idx = np.unique(np.linspace(0, len(items) - 1, CHECK_VALUES_MAX).round().astype(int))
    return [items[i] for i in idx]
