"""Checking a component a file names by registry: ``{model: <name>, <parameters>}``
(a network, its loss model, an execution time).

:func:`check_component` is the one place these are checked, so every registry
reports the same way: the model's name against the registry's names, each
parameter against the constructor's signature, its value against the
constructor's type hints read as file values (:func:`~.fields.file_hint`:
finite numbers, no bools), file names resolved relative to the file that
names them and required to exist, nested components (a network's ``loss``)
recursively, and finally the component built once, so that its own checks
(a negative delay) run at validation time and their messages are located at
the parameter they name.
"""
from __future__ import annotations

import inspect
import re
import typing
from pathlib import Path
from typing import Any, Callable, Mapping

from pydantic import ConfigDict, TypeAdapter
from pydantic import ValidationError as PydanticValidationError

from ..core.registry import Registry
from .fields import file_hint
from .issues import field_name

#: A problem inside a component's spec: (location in the spec, message).
Problem = tuple[tuple, str]
#: Builds a component from its class and parameters (a network also needs a
#: simulation and its name).
Build = Callable[[type, dict[str, Any]], object]

_HINT_CONFIG = ConfigDict(arbitrary_types_allowed=True)
_NOT_PARAMETERS = {"self", "sim", "name"}


def check_component(registry: Registry, spec: Any, build: Build | None = None, *,
                    base_dir: Path | None = None,
                    nested: Mapping[str, Registry] | None = None
                    ) -> tuple[list[Problem], Any]:
    """The problems of a ``{model: name, **parameters}`` spec, and the spec with
    its file names resolved.

    Parameters
    ----------
    registry
        Where ``model`` is looked up.
    spec
        The spec as read from the file.
    build
        Builds the component once the spec looks right (its constructor's own
        checks are part of validation); default ``cls(**parameters)``.
    base_dir
        Relative file names (parameters whose type hint admits ``Path``) are
        resolved against this folder, the one of the file that names them;
        None leaves them as they are.
    nested
        Parameters that are components themselves, by the registry they name
        (a network's ``loss``: :data:`netsim.networks.loss.loss_registry`).

    Returns
    -------
    problems : list of (location, message)
        Empty if the spec is valid; a location is relative to the spec.
    spec : dict
        The spec, file names resolved (the input itself if it is not a mapping).
    """
    kind = registry.kind
    known = ", ".join(registry.names())
    if not isinstance(spec, Mapping):
        return [((), f"expected a mapping {{model: <{kind}>, ...}}; {kind}s: {known}")], spec
    spec = dict(spec)
    model = spec.pop("model", None)
    if model is None:
        return [((), f"missing 'model' (one of {known})")], spec
    if not isinstance(model, str) or model not in registry:
        return [(("model",), f"unknown {kind} {model!r}; known: {known}")], {"model": model, **spec}
    cls = registry.get(model)
    signature = inspect.signature(cls.__init__)
    accepted = {n: p for n, p in signature.parameters.items() if n not in _NOT_PARAMETERS
                and p.kind not in (p.VAR_POSITIONAL, p.VAR_KEYWORD)}
    problems: list[Problem] = [((k,), f"unknown parameter of {kind} {model!r}; known: "
                                + ", ".join(sorted(accepted))) for k in spec if k not in accepted]
    problems += [((), f"missing parameter {n!r} of {kind} {model!r}")
                 for n, p in accepted.items() if p.default is p.empty and n not in spec]
    try:
        hints = typing.get_type_hints(cls.__init__)
    except Exception:   # noqa: BLE001 - an unresolvable annotation: construction decides
        hints = {}
    files = []
    for key, value in list(spec.items()):
        if key not in accepted:
            continue
        if nested and key in nested:
            if value is not None:
                inner, spec[key] = check_component(nested[key], value, base_dir=base_dir)
                problems += [((key, *loc), msg) for loc, msg in inner]
        elif _admits_path(hints.get(key)):
            files.append(key)
            problem, spec[key] = _file(value, base_dir)
            if problem:
                problems.append(((key,), problem))
        elif key in hints:
            inner, spec[key] = _as_hinted(hints[key], value)
            problems += [((key, *loc), msg) for loc, msg in inner]
    if not problems:
        problems = _built(build or _keywords, cls, spec, files)
    return problems, {"model": model, **spec}


def problems_text(problems: list[Problem]) -> str:
    """Problems as one message (for a field that holds a whole spec)."""
    return "; ".join(msg if not loc or msg.startswith(field_name(loc)) else
                     f"{field_name(loc)}: {msg}" for loc, msg in problems)


def _keywords(cls: type, params: dict[str, Any]) -> object:
    return cls(**params)


def _admits_path(hint: Any) -> bool:
    return hint is Path or Path in typing.get_args(hint)


def _file(value: Any, base_dir: Path | None) -> tuple[str | None, Any]:
    """A file name resolved against ``base_dir``, and a problem if it is not an
    existing file."""
    if value is None or not isinstance(value, (str, Path)):
        return (None if value is None else f"expected a file name, got {value!r}"), value
    path = Path(value)
    if base_dir is not None and not path.is_absolute():
        path = (base_dir / path).resolve()
    if path.is_dir():
        return f"a folder, not a file: {path}", str(path)
    if not path.is_file():
        return f"no such file: {path}", str(path)
    return None, str(path)


def _as_hinted(hint: Any, value: Any) -> tuple[list[Problem], Any]:
    """``value`` read as ``hint`` read as a file value (``"1.0e6"`` for a float
    is 1e6, so the constructor gets what was checked), or where it does not
    fit, with pydantic's message. The location is where in ``value`` the
    error is (keys and indices; union members' tags are not part of it); of
    a union's errors, those of the members that read deepest into the value
    are kept (a mapping given for ``[x, y] | {plant, ...}`` is judged as the
    mapping member)."""
    try:
        adapter = TypeAdapter(file_hint(hint), config=_HINT_CONFIG)
    except Exception:   # noqa: BLE001 - a hint pydantic cannot check: construction decides
        return [], value
    try:
        return [], adapter.validate_python(value)
    except PydanticValidationError as exc:
        located = [(_value_path(value, e["loc"]), e) for e in exc.errors()]
        deepest = max(len(e["loc"]) for _, e in located)
        kept = [(loc, e) for loc, e in located if len(e["loc"]) == deepest]
        # a member that took the value's shape and refused its content says more
        # than the members of another shape
        kept = [k for k in kept if not _shape_error(k[1])] or kept
        msgs = list(dict.fromkeys(e["msg"] for _, e in kept))
        loc = kept[0][0]
        return [(loc, msgs[0] if len(msgs) == 1 else
                 f"got {_at(value, loc)!r}: " + "; or ".join(msgs))], value


def _shape_error(error: Mapping[str, Any]) -> bool:
    """Whether pydantic refused a value for its type (not for its content)."""
    return error["type"].endswith("_type") or error["type"] == "is_instance_of"


def _at(value: Any, path: tuple) -> Any:
    for part in path:
        value = value[part]
    return value


def _value_path(value: Any, loc: tuple) -> tuple:
    """The keys and indices of pydantic's ``loc`` that are really in ``value``
    (the others name union members or model fields, which are not; a
    member's field that is in the value is a key of it)."""
    path = []
    for part in loc:
        if isinstance(value, Mapping) and part in value:
            value = value[part]
        elif isinstance(part, int) and isinstance(value, (list, tuple)) \
                and 0 <= part < len(value):
            value = value[part]
        else:
            continue
        path.append(part)
    return tuple(path)


def _built(build: Build, cls: type, spec: dict[str, Any], files: list[str]) -> list[Problem]:
    """Build the component; its own error, at the parameter its message names."""
    try:
        build(cls, spec)
    except (TypeError, ValueError, KeyError, ArithmeticError, OSError) as exc:
        # a KeyError's str() quotes its message
        msg = str(exc.args[0]) if isinstance(exc, KeyError) and exc.args else str(exc)
        # the offending parameter: a file the message names, else the parameter named
        # first (or its stem, "delay" of delay_s)
        key = next((k for k in files if spec[k] and str(spec[k]) in msg), None) \
            or _first_named(msg, list(spec)) \
            or _first_named(msg, list(spec), lambda k: k.split("_")[0])
        return [((key,) if key else (), msg)]
    return []


def _first_named(msg: str, keys: list[str], word: Callable[[str], str] = str) -> str | None:
    """The key whose name (or ``word`` of it) comes first in ``msg``, as a word."""
    found = [(m.start(), k) for k in keys
             for m in [re.search(rf"\b{re.escape(word(k))}\b", msg)] if m]
    return min(found)[1] if found else None
