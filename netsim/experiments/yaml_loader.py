"""YAML with node marks: the safe loader, plus the (line, column) of every
mapping key and list item, so that every problem can be located."""
from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from .issues import ExperimentError, Issue, Location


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
