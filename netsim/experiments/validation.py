"""Checking an experiment file: all errors at once, each at its line.

The generic part of a file is checked here: name, seed, duration, outputs,
and the networks by registry name with their parameters
(:func:`~.components.check_component`: each network is built once in a
scratch simulation, so a negative delay is caught by the model's own check;
a network's ``file`` is resolved relative to the experiment file and must
exist and parse). The ``setup`` section belongs to a setup plug-in (see
:mod:`netsim.experiments.plugin`) and is checked by that plug-in's model,
with the names of the file's networks in the validation context, so that
its :data:`~.fields.NetworkRef` fields must name one of them.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any, Callable, Iterable, Mapping

from pydantic import ValidationError as PydanticValidationError

from ..core.kernel import Simulation
from ..core.node import Node
from ..errors import EXIT_USAGE, ValidationError
from ..networks.base import Network, network_registry
from ..networks.loss import loss_registry
from ..networks.radio import path_loss_registry
from .components import check_component
from .fields import NETWORKS
from .issues import (COMMAND_LINE, ExperimentError, Issue, field_name, locate,
                     on_the_command_line, pydantic_issues)
from .model import ExperimentFile
from .plugin import Setup, load_plugins, setup_registry
from .yaml_loader import load_yaml, load_yaml_text


def validate(path: str | Path, overrides: dict[tuple, Any] | None = None,
             loader: Callable[[str | Path], tuple[Any, dict]] = load_yaml,
             command_line: bool = False) -> tuple[ExperimentFile, Setup, Any]:
    """Check an experiment file; returns (experiment, setup plug-in, setup params)
    or raises :class:`ExperimentError` with every problem found.

    ``overrides`` (``--set``) apply to the file's data before it is checked;
    with ``command_line`` (they are the command line's), a problem in their
    values is located on the command line (:func:`~.issues.on_the_command_line`)
    and the error's exit status is usage (2), as ``netsim sweep`` has it.
    The returned experiment's networks have their file names resolved
    (absolute), so that they can be built from any working directory.
    """
    file = str(path)
    data, marks = loader(path)
    if not isinstance(data, dict):
        raise ExperimentError([Issue(file, 1, 1, "(top level)", "expected a mapping of fields")])
    issues: list[Issue] = []

    def issue(loc: tuple, message: str) -> None:
        line, col = locate(marks, loc)
        issues.append(Issue(file, line, col, field_name(loc), message))

    for loc, value in (overrides or {}).items():
        try:
            set_path(data, loc, value)
        except (TypeError, IndexError, KeyError, AttributeError) as exc:
            issue(loc, f"cannot set {field_name(loc)}={value!r} here: {type(exc).__name__}: {exc}")
    networks = data.get("networks")
    # each network as built once in a scratch simulation, for the setup's checks
    built: dict[str, Network] = {}

    def build(cls: type, params: dict[str, Any], name: str) -> Network:
        built[name] = net = cls(Simulation(), name, **params)
        return net

    if isinstance(networks, dict):
        base_dir = Path(file).resolve().parent
        for name, spec in networks.items():
            if not isinstance(spec, dict):
                continue      # the file model reports it
            problems, networks[name] = check_component(
                network_registry, spec, lambda cls, p, name=name: build(cls, p, name),
                base_dir=base_dir,
                nested={"loss": loss_registry, "path_loss": path_loss_registry})
            for loc, msg in problems:
                issue(("networks", name) + loc, msg)
    exp = None
    try:
        exp = ExperimentFile.model_validate(data)
    except PydanticValidationError as exc:
        issues += pydantic_issues(file, exc, marks)
    plugin, params = None, None
    setup = data.get("setup")
    if isinstance(setup, dict):
        load_plugins()
        kind = setup.get("kind")
        if not isinstance(kind, str) or kind not in setup_registry:
            issue(("setup", "kind"), ("missing 'kind'" if kind is None else
                                      f"unknown setup {kind!r}") + "; known: "
                  + ", ".join(setup_registry.names()))
        else:
            plugin = setup_registry.create(kind)
            body = {k: v for k, v in setup.items() if k != "kind"}
            # the names a NetworkRef may take (none if the section is missing;
            # unchecked if it is not a mapping: that is reported already)
            defined = list(networks or ()) if isinstance(networks, dict | None) else None
            try:
                params = plugin.Params.model_validate(body, context={NETWORKS: defined})
            except PydanticValidationError as exc:
                issues += pydantic_issues(file, exc, marks, ("setup",))
            else:
                for loc, message in plugin.unread(params, body, built):
                    issue(("setup",) + loc, message)
                for name in sorted(plugin.own_networks(params) & set(defined or ())):
                    issue(("networks", name), f"setup {kind!r} builds a network {name!r} "
                          "itself with these settings: rename this one, or name it where "
                          "the setup takes a network")
    if issues:
        if command_line and overrides:
            issues = on_the_command_line(issues, list(overrides))
        err = ExperimentError(sorted(issues, key=lambda i: (i.file, i.line, i.column)))
        if any(i.file == COMMAND_LINE for i in issues):
            err.exit_status = EXIT_USAGE     # a wrong --set: the command line is wrong
        raise err
    return exp, plugin, params


def input_files(networks: Mapping[str, Any]) -> list[Path]:
    """The files the validated ``networks`` read (an empirical delay's CSV:
    every ``file`` parameter, at any depth, resolved by :func:`validate`)."""
    found: list[Path] = []

    def walk(value: Any) -> None:
        if isinstance(value, Mapping):
            for key, v in value.items():
                if key == "file" and isinstance(v, (str, Path)):
                    found.append(Path(v))
                else:
                    walk(v)
        elif isinstance(value, list):
            for v in value:
                walk(v)

    walk(networks)
    return found


def check_network_nodes(path: str | Path, marks: dict[tuple, Any], sim: Simulation,
                        networks: dict[str, Network]) -> None:
    """Once a setup is built (its nodes exist): every node a network's
    parameters name (a TDMA schedule's slot owners) must be a node of ``sim``,
    else :class:`ExperimentError` at that name's line, listing the nodes. A
    slot owned by a misspelt node would otherwise be silently wasted. So must
    every component they read (:meth:`Network.built_problems`: a position
    read from a plant's state)."""
    nodes = sorted(n for n, c in sim.components.items() if isinstance(c, Node))
    issues = []
    for name, net in networks.items():
        for param, names in net.node_names().items():
            places = names.items() if isinstance(names, Mapping) else enumerate(names)
            for place, node in places:
                if node not in nodes:
                    loc = ("networks", name, param) + (place if isinstance(place, tuple)
                                                       else (place,))
                    issues.append(Issue(str(path), *locate(marks, loc), field_name(loc),
                                        f"no node {node!r} in this setup; nodes: "
                                        + (", ".join(nodes) or "(none)")))
        for where, message in net.built_problems():
            loc = ("networks", name) + where
            issues.append(Issue(str(path), *locate(marks, loc), field_name(loc), message))
    if issues:
        raise ExperimentError(issues)


def parse_override(text: str) -> tuple[tuple, Any]:
    """``key.path=value`` for ``--set``, the value read as YAML by a file's
    rules (:func:`~.yaml_loader.load_yaml_text`: ``0240`` and ``on`` are
    refused here as in a file, not read as 160 and true)."""
    if "=" not in text:
        raise ValidationError(f"--set needs key.path=value, got {text!r}")
    key, value = text.split("=", 1)
    loc = tuple(int(p) if p.isdigit() else p for p in key.strip().split("."))
    try:
        data, marks = load_yaml_text(value, f"--set {key.strip()}")
    except ExperimentError as exc:
        raise ValidationError(f"--set {text!r}: the value is not valid YAML here: "
                              f"{exc.issues[0].message}") from None
    return loc, data if marks else None     # (no node at all, "" or a comment: null)


def parse_overrides(texts: Iterable[str]) -> dict[tuple, Any]:
    """Every ``--set`` of ``texts`` (:func:`parse_override`), in the order they
    take effect: a path given again moves to its last place with its last
    value, so that applying them in turn is applying the command line in
    turn (``x.4=100 x=[...] x.4=50`` ends with 50)."""
    out: dict[tuple, Any] = {}
    for text in texts:
        loc, value = parse_override(text)
        out.pop(loc, None)
        out[loc] = value
    return out


def set_path(data: Any, loc: tuple, value: Any) -> None:
    """Set ``data[loc[0]][loc[1]]... = value``, creating mappings on the way
    (a number in the path is an index into a list, and a key of a mapping,
    whose keys are texts: a network named ``1``)."""
    node = data
    for p in loc[:-1]:
        if isinstance(node, dict):
            node = node.setdefault(str(p), {})
        else:
            node = node[p]
    node[str(loc[-1]) if isinstance(node, dict) else loc[-1]] = value
