"""Checking an experiment file: all errors at once, each at its line.

The generic part of a file is checked here: name, seed, duration, outputs,
and the networks by registry name with their parameters (each network is
built once in a scratch simulation, so a negative delay is caught by the
model's own check). The ``setup`` section belongs to a setup plug-in (see
:mod:`netsim.experiments.plugin`) and is checked by that plug-in's model.
"""
from __future__ import annotations

import inspect
import typing
from pathlib import Path
from typing import Any, Callable

import yaml
from pydantic import ConfigDict, TypeAdapter
from pydantic import ValidationError as PydanticValidationError

from ..core.kernel import Simulation
from ..networks.base import network_registry
from ..networks.loss import loss_registry
from .issues import ExperimentError, Issue, field_name, locate, pydantic_issues
from .model import ExperimentFile
from .plugin import Setup, load_plugins, setup_registry
from .yaml_loader import load_yaml
from ..errors import ValidationError


def _type_problems(fn: Callable, values: dict[str, Any]) -> list[tuple[tuple, str]]:
    """Values that do not fit ``fn``'s type hints (a string where a number
    belongs), as (location, pydantic's message); hints pydantic cannot check
    are left to the constructor."""
    try:
        hints = typing.get_type_hints(fn)
    except Exception:   # an unresolvable annotation: construction decides
        return []
    out = []
    for key, value in values.items():
        hint = hints.get(key)
        if hint is None:
            continue
        try:
            TypeAdapter(hint, config=ConfigDict(arbitrary_types_allowed=True)
                        ).validate_python(value)
        except PydanticValidationError as exc:
            err = exc.errors()[0]
            out.append(((key, *err["loc"]), err["msg"]))
        except Exception:
            continue
    return out


def _check_network(name: str, spec: dict[str, Any]) -> list[tuple[tuple, str]]:
    """Problems of one network spec, as (location, message)."""
    spec = dict(spec)
    model = spec.pop("model", None)
    if model is None:
        return [((), "missing 'model' (one of " + ", ".join(network_registry.names()) + ")")]
    if model not in network_registry:
        return [(("model",), f"unknown network {model!r}; known: "
                 + ", ".join(network_registry.names()))]
    cls = network_registry.get(model)
    allowed = set(inspect.signature(cls.__init__).parameters) - {"self", "sim", "name"}
    unknown = [k for k in spec if k not in allowed]
    if unknown:
        return [((k,), f"unknown parameter of network {model!r}; known: "
                 + ", ".join(sorted(allowed))) for k in unknown]
    wrong = _type_problems(cls.__init__, spec)
    loss = spec.get("loss")
    if isinstance(loss, dict) and loss.get("model") in loss_registry:
        wrong += [(("loss", *loc), msg) for loc, msg in _type_problems(
            loss_registry.get(loss["model"]).__init__, {k: v for k, v in loss.items()
                                                         if k != "model"})]
    if wrong:
        return wrong
    try:
        cls(Simulation(), name, **spec)
    except (TypeError, ValueError, KeyError) as exc:
        # name the offending parameter: its name, or its stem ("delay" of delay_s),
        # appears in the model's own message
        msg = str(exc)
        key = next((k for k in spec if k in msg), None) or \
            next((k for k in spec if k.split("_")[0] in msg), None)
        return [((key,) if key else (), str(exc).strip("'\""))]
    return []


def validate(path: str | Path, overrides: dict[tuple, Any] | None = None,
             loader: Callable[[str | Path], tuple[Any, dict]] = load_yaml
             ) -> tuple[ExperimentFile, Setup, Any]:
    """Check an experiment file; returns (experiment, setup plug-in, setup params)
    or raises :class:`ExperimentError` with every problem found."""
    file = str(path)
    data, marks = loader(path)
    for loc, value in (overrides or {}).items():
        set_path(data, loc, value)
    if not isinstance(data, dict):
        raise ExperimentError([Issue(file, 1, 1, "(top level)", "expected a mapping of fields")])
    issues: list[Issue] = []
    exp = None
    try:
        exp = ExperimentFile.model_validate(data)
    except PydanticValidationError as exc:
        issues += pydantic_issues(file, exc, marks)
    for name, spec in (data.get("networks") or {}).items():
        if not isinstance(spec, dict):
            continue
        for loc, msg in _check_network(name, spec):
            line, col = locate(marks, ("networks", name) + loc)
            issues.append(Issue(file, line, col, field_name(("networks", name) + loc), msg))
    plugin, params = None, None
    setup = data.get("setup")
    if isinstance(setup, dict):
        load_plugins()
        kind = setup.get("kind")
        if kind not in setup_registry:
            line, col = locate(marks, ("setup", "kind"))
            issues.append(Issue(file, line, col, "setup.kind", f"unknown setup {kind!r}; known: "
                                + ", ".join(setup_registry.names())))
        else:
            plugin = setup_registry.create(kind)
            body = {k: v for k, v in setup.items() if k != "kind"}
            try:
                params = plugin.Params.model_validate(body)
            except PydanticValidationError as exc:
                issues += pydantic_issues(file, exc, marks, ("setup",))
    if issues:
        raise ExperimentError(sorted(issues, key=lambda i: (i.line, i.column)))
    return exp, plugin, params


def parse_override(text: str) -> tuple[tuple, Any]:
    """``key.path=value`` (the value read as YAML) for ``--set``."""
    if "=" not in text:
        raise ValidationError(f"--set needs key.path=value, got {text!r}")
    key, value = text.split("=", 1)
    loc = tuple(int(p) if p.isdigit() else p for p in key.strip().split("."))
    return loc, yaml.safe_load(value)


def set_path(data: Any, loc: tuple, value: Any) -> None:
    """Set ``data[loc[0]][loc[1]]... = value``, creating mappings on the way."""
    node = data
    for p in loc[:-1]:
        node = node.setdefault(p, {}) if isinstance(node, dict) else node[p]
    node[loc[-1]] = value
