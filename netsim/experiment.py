"""Experiment files: YAML (safe loader) validated by pydantic models, with
every error located by file, line, column and field, all errors at once.

The generic part of a file is checked here: name, seed, duration, outputs,
and the networks by registry name with their parameters (each network is
built once in a scratch simulation, so a negative delay is caught by the
model's own check). The ``setup`` section belongs to a setup plug-in (the
case study registers its setups through the ``netsim.setups`` entry-point
group) and is checked by that plug-in's model.
"""
from __future__ import annotations

import inspect
from dataclasses import dataclass
from importlib.metadata import entry_points
from pathlib import Path
from typing import Annotated, Any, Callable

import yaml
from pydantic import AfterValidator, BaseModel, ConfigDict, Field, ValidationError

from .kernel import Simulation
from .networks import loss_registry, network_registry
from .registry import Registry

Location = tuple[int, int]   # 1-based line and column


@dataclass(frozen=True)
class Issue:
    """One problem in an experiment file."""

    file: str
    line: int
    column: int
    field: str
    message: str

    def __str__(self) -> str:
        return f"{self.file}:{self.line}:{self.column}: {self.field}: {self.message}"


class ExperimentError(ValueError):
    """An experiment file is invalid; ``issues`` lists every problem."""

    def __init__(self, issues: list[Issue]) -> None:
        self.issues = issues
        super().__init__("\n".join(str(i) for i in issues))


# -- YAML with node marks ------------------------------------------------------------
def load_yaml(path: str | Path) -> tuple[Any, dict[tuple, Location]]:
    """The document and, for every mapping key and list item, its (line, column)
    (the key's position, which is where a reader looks for the field)."""
    path = Path(path)
    text = path.read_text()
    try:
        node = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
        line, col = (mark.line + 1, mark.column + 1) if mark else (1, 1)
        problem = getattr(exc, "problem", None) or str(exc)
        issue = Issue(str(path), line, col, "(syntax)", f"bad YAML: {problem}")
        raise ExperimentError([issue]) from None
    marks: dict[tuple, Location] = {}
    if node is None:
        return {}, marks
    marks[()] = (node.start_mark.line + 1, node.start_mark.column + 1)
    data = _construct(node, (), marks)
    return data, marks


def _construct(node: yaml.Node, path: tuple, marks: dict[tuple, Location]) -> Any:
    if isinstance(node, yaml.MappingNode):
        out = {}
        for key_node, value_node in node.value:
            key = key_node.value
            marks[path + (key,)] = (key_node.start_mark.line + 1, key_node.start_mark.column + 1)
            out[key] = _construct(value_node, path + (key,), marks)
        return out
    if isinstance(node, yaml.SequenceNode):
        items = []
        for i, item in enumerate(node.value):
            marks[path + (i,)] = (item.start_mark.line + 1, item.start_mark.column + 1)
            items.append(_construct(item, path + (i,), marks))
        return items
    loader = yaml.SafeLoader("")
    return loader.construct_object(node, deep=True)


def locate(marks: dict[tuple, Location], loc: tuple) -> Location:
    """The mark of the deepest known prefix of ``loc``."""
    for n in range(len(loc), -1, -1):
        if tuple(loc[:n]) in marks:
            return marks[tuple(loc[:n])]
    return (1, 1)


def field_name(loc: tuple) -> str:
    return ".".join(str(p) for p in loc) or "(top level)"


def pydantic_issues(file: str, exc: ValidationError, marks: dict[tuple, Location],
                    prefix: tuple = ()) -> list[Issue]:
    issues = []
    for err in exc.errors():
        loc = prefix + tuple(err["loc"])
        line, col = locate(marks, loc)
        msg = err["msg"]
        if err["type"] == "extra_forbidden":
            msg = "unknown key"
        issues.append(Issue(file, line, col, field_name(loc), msg))
    return issues


# -- the generic experiment model -------------------------------------------------------
class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid")


def _check_exec_time(spec: Any) -> Any:
    from .exectime import exec_time_from_spec

    exec_time_from_spec(spec)     # ValueError -> a pydantic error at the field's line
    return spec


#: An execution time in a setup's parameters: seconds, or ``{model: name, ...}``
#: of :data:`netsim.exectime.exec_time_registry` (constant, uniform, gaussian,
#: measured); build it with :func:`netsim.exectime.exec_time_from_spec`.
ExecTimeSpec = Annotated[float | dict[str, Any], AfterValidator(_check_exec_time)]


class Outputs(Strict):
    """What a run writes."""

    mcap: bool = True
    figures: bool = True
    flush_period_s: float = Field(1.0, gt=0)
    wall_clock_in_log: bool = False
    """Put the wall-clock fields (QP solve times) into the MCAP itself; by
    default they go to ``run.wallclock.jsonl`` beside it, so that the same seed
    gives a byte-identical log."""


class ExperimentFile(Strict):
    """The top level of an experiment file."""

    name: str
    seed: int = Field(0, ge=0)
    duration_s: float = Field(gt=0)
    networks: dict[str, dict[str, Any]] = Field(default_factory=dict)
    setup: dict[str, Any]
    outputs: Outputs = Field(default_factory=Outputs)


# -- setup plug-ins -----------------------------------------------------------------------
class SetupError(RuntimeError):
    """A setup cannot be built for a stated reason (an infeasible design, an
    initial state outside the feasible region): reported, not a traceback."""


class Setup:
    """Contract of a setup plug-in: ``Params`` (a pydantic model of the
    ``setup`` section without ``kind``) and ``build``."""

    Params: type[BaseModel]

    def build(self, sim: Simulation, params: BaseModel, networks: dict[str, Any]) -> Any:
        raise NotImplementedError


setup_registry: Registry[Setup] = Registry("experiment setup")
_plugins_loaded = False


def load_plugins() -> None:
    """Import the setup plug-ins declared under the ``netsim.setups`` entry points."""
    global _plugins_loaded
    if _plugins_loaded:
        return
    _plugins_loaded = True
    for ep in entry_points(group="netsim.setups"):
        ep.load()


def _type_problems(fn: Callable, values: dict[str, Any]) -> list[tuple[tuple, str]]:
    """Values that do not fit ``fn``'s type hints (a string where a number
    belongs), as (location, pydantic's message); hints pydantic cannot check
    are left to the constructor."""
    import typing

    from pydantic import TypeAdapter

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
        except ValidationError as exc:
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
             ) -> tuple[ExperimentFile, Any, Any]:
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
    except ValidationError as exc:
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
            except ValidationError as exc:
                issues += pydantic_issues(file, exc, marks, ("setup",))
    if issues:
        raise ExperimentError(sorted(issues, key=lambda i: (i.line, i.column)))
    return exp, plugin, params


def parse_override(text: str) -> tuple[tuple, Any]:
    """``key.path=value`` (the value read as YAML) for ``--set``."""
    if "=" not in text:
        raise ValueError(f"--set needs key.path=value, got {text!r}")
    key, value = text.split("=", 1)
    loc = tuple(int(p) if p.isdigit() else p for p in key.strip().split("."))
    return loc, yaml.safe_load(value)


def set_path(data: Any, loc: tuple, value: Any) -> None:
    """Set ``data[loc[0]][loc[1]]... = value``, creating mappings on the way."""
    node = data
    for p in loc[:-1]:
        node = node.setdefault(p, {}) if isinstance(node, dict) else node[p]
    node[loc[-1]] = value
