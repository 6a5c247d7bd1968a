"""Reading a sweep file: :func:`load_sweep` validates it (the file model, the
command line's ``--set``, variant names, paths, metrics, imports, then the
values against the experiments) and expands it into a :class:`Sweep`, or
raises :class:`~netsim.experiments.ExperimentError` with every problem at
once as ``file:line:column``."""
from __future__ import annotations

from pathlib import Path
from typing import Any

from pydantic import ValidationError as PydanticValidationError

from ..errors import EXIT_USAGE
from ..experiments import ExperimentError, Issue, load_yaml, locate, parse_override, pydantic_issues
from .checks import COMMAND_LINE, check_against_experiments
from .expansion import AddIssue, expand_parameters, make_points, make_runs
from .patterns import METRIC_PATTERN_RE, METRIC_RE, NAME_RE, PATH_RE
from .plugins import import_plugin
from .runs import Sweep
from .spec import SweepFile, VariantSpec

#: Stand-ins for invalid top-level fields, so that the other sections are
#: still checked (every problem at once).
_PLACEHOLDERS = {"name": "?", "seed": 0, "replicates": 1}


def load_sweep(path: str | Path, overrides: list[str] | None = None,
               replicates: int | None = None) -> Sweep:
    """Read, validate and expand a sweep file.

    Parameters
    ----------
    path
        The sweep file.
    overrides
        ``key.path=value`` texts, as ``--set``: they apply to every variant,
        after the variant's own ``set``.
    replicates
        Replaces the file's ``replicates``.

    Raises
    ------
    ExperimentError
        With every problem (file:line:column), before anything runs; its
        ``exit_status`` is the usage error's if a ``--set`` is one of them.
    """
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
    except PydanticValidationError as exc:
        # report these, and go on with the sections that are valid (every problem at once)
        issues = pydantic_issues(file, exc, marks)
        bad = {err["loc"][0] for err in exc.errors() if err["loc"]}
        patched = {k: v for k, v in data.items() if k not in bad}
        patched.update({k: v for k, v in _PLACEHOLDERS.items() if k in bad})
        try:
            spec = SweepFile.model_validate(patched) if "base" not in bad else None
        except PydanticValidationError:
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
            issues.append(Issue(COMMAND_LINE, 0, 0, "--set", str(exc)))
            continue
        key = ".".join(str(p) for p in loc)
        cli.pop(key, None)          # given again: its last place, as parse_overrides
        cli[key] = value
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
        if not NAME_RE.match(name):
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
    _check_parameter_overlap(list(spec.parameters), issue)
    for k in cli:
        if not PATH_RE.match(k) or k.split(".")[0] == "seed":
            issues.append(Issue(COMMAND_LINE, 0, 0, f"--set {k}",
                                "not a dotted path of the experiment (and not seed)"))
    for i, m in enumerate(spec.metrics):
        if not METRIC_RE.match(m):
            issue(("metrics", i), f"metrics.{i}",
                  f"{m!r}: a metric is a dotted path (* for any levels) or "
                  "max(...), min(...), sum(...), mean(...) of one")
    for i, m in enumerate(spec.wall_clock_metrics):
        if not METRIC_PATTERN_RE.match(m):      # (else it matches nothing, silently)
            issue(("wall_clock_metrics", i), f"wall_clock_metrics.{i}",
                  f"{m!r}: a pattern of metric paths is dotted names, * for any levels "
                  "(no aggregate: wall-clock metrics are kept out of the comparisons as "
                  "they are)")
        elif not m.replace("*", "").strip("."):
            # '*' made every metric a wall-clock one: the report had none to compare
            issue(("wall_clock_metrics", i), f"wall_clock_metrics.{i}",
                  f"{m!r} names no metric by name: it would take every metric out of the "
                  "comparisons")
    imports = []
    for i, entry in enumerate(spec.imports):
        target = str((here / entry).resolve()) if entry.endswith(".py") else entry
        try:
            import_plugin(target)
        except (Exception, SystemExit) as exc:   # noqa: BLE001 - the file's problem, even sys.exit
            issue(("imports", i), f"imports.{i}", f"cannot import {entry}: "
                  f"{type(exc).__name__}: {exc}")
            continue
        imports.append(target)
    n_issues = len(issues)
    grid, sampled = expand_parameters(spec, issue)
    points = make_points(spec, grid, sampled) if len(issues) == n_issues else []
    sweep = Sweep(path, spec, experiments, variant_sets, imports, grid, sampled, points)
    if len(imports) == len(spec.imports):       # else every setup kind may look unknown
        issues += check_against_experiments(sweep, marks)
    if issues:
        err = ExperimentError(sorted(issues, key=lambda i: (i.file, i.line, i.column)))
        if any(i.file == COMMAND_LINE for i in issues):
            err.exit_status = EXIT_USAGE     # a wrong --set: the command line is wrong
        raise err
    sweep.runs = make_runs(sweep)
    return sweep


def _check_parameter_overlap(keys: list[str], issue: AddIssue) -> None:
    """Two parameters must not set the same value: one path inside the other
    (``setup.x0_deviation`` and ``setup.x0_deviation.4``) let whichever was
    applied last win, and the summary recorded values that no run had."""
    for i, key in enumerate(keys):
        for other in keys[:i]:
            inner, outer = (key, other) if len(key) > len(other) else (other, key)
            if inner.startswith(outer + "."):
                issue(("parameters", key), f"parameters.{key}",
                      f"overlaps parameters.{other}: {inner} is part of {outer}, so one "
                      "would overwrite the other in every run; vary one of them")


def _check_path_syntax(loc: tuple, issue: AddIssue) -> None:
    """An override's or a parameter's key must be a dotted path, and not ``seed``."""
    key = loc[-1]
    name = ".".join(map(str, loc))
    if not PATH_RE.match(key):
        issue(loc, name, f"{key!r} is not a dotted path (like networks.uwb.mean_s)")
    elif key.split(".")[0] == "seed":
        issue(loc, name, "the sweep sets every run's seed (from seed and replicates); "
              "vary replicates instead")
