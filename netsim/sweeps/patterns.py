"""The path syntax of sweep files, summaries and reports: dotted paths into
an experiment (``setup.x0_deviation.4``), metric expressions
(``max(agents.*.overshoot_mm)``) and the globs they use."""
from __future__ import annotations

import re

#: A dotted path of an experiment file (``networks.uwb.mean_s``).
PATH_RE = re.compile(r"^[A-Za-z_]\w*(\.\w+)*$")
#: A variant name (it is part of run ids).
NAME_RE = re.compile(r"^[A-Za-z0-9_]+$")
#: A metric: a dotted-path pattern, or ``max/min/sum/mean(pattern)``.
METRIC_RE = re.compile(r"^(?:(max|min|sum|mean)\(([\w.*]+)\)|([\w.*]+))$")
#: A pattern of metric paths (``*`` for any levels), without an aggregate.
METRIC_PATTERN_RE = re.compile(r"^[\w*]+(\.[\w*]+)*$")


def dotted(path: str) -> tuple:
    """``setup.x0_deviation.4`` -> ("setup", "x0_deviation", 4)."""
    return tuple(int(p) if p.isdigit() else p for p in path.split("."))


def path_glob(pattern: str) -> re.Pattern:
    """A dotted-path pattern: a level ``*`` stands for one or more whole levels,
    a ``*`` inside a level for any characters but a dot (``run.*wall_s``)."""
    parts = [r"[^.]+(?:\.[^.]+)*" if p == "*" else
             "[^.]*".join(re.escape(q) for q in p.split("*")) for p in pattern.split(".")]
    return re.compile("^" + r"\.".join(parts) + "$")
