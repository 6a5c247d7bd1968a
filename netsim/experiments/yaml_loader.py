"""YAML with node marks: the safe loader, plus the (line, column) of every
mapping key and list item, so that every problem can be located.

Every input file (experiments, sweeps) is read here, and reading is total:
a file is either data or an :class:`~.issues.ExperimentError` naming the file
and the line, never a traceback, a hang or a silent choice. The rules:

- the file is a regular file of UTF-8 text (a binary file is refused,
  naming the file and where its first bad byte is; a device or a pipe is
  refused before it is read), and no string escapes to a lone surrogate;
- values are plain YAML: mappings, lists, strings, numbers, booleans, null
  and timestamps. Any other tag (``!foo``, ``!!python/name:os.system``,
  ``!!binary``, ``!!set``) is an error at its line, and so is a merge key
  ``<<``, which this loader does not expand;
- keys are plain scalars (their text is the key), each at most once per
  mapping: a duplicate is an error at its line, where a YAML library would
  silently keep the last one;
- aliases expand to at most :data:`ALIAS_VALUES` values in all, and an alias
  may not contain itself: a "billion laughs" file is refused at the alias
  that exceeds the budget instead of filling the memory;
- nesting deeper than Python's recursion allows is refused;
- values that YAML 1.1 reads otherwise than YAML 1.2 are refused at their
  line: a leading zero (``0240``, octal 160), colons (``1:30``, base 60
  for 90), and the booleans ``yes``, ``no``, ``on``, ``off`` (texts in 1.2).

A ``--set`` value is read by the same rules (:func:`load_yaml_text`).

A key or an item given by an alias (``*name``) is located where the alias is
written, not at its anchor: the loader keeps each alias's position
(:class:`_AliasMarks`) and the builder counts each node's uses in document
order.
"""
from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import yaml

from .issues import ExperimentError, Issue, Location, field_name

#: Values that aliases may expand to in one file (an experiment needs a few).
ALIAS_VALUES = 10_000

_YAML = "tag:yaml.org,2002:"
_PLAIN_TAGS = {_YAML + t for t in ("null", "bool", "int", "float", "str", "timestamp")}
_NUMBER_TAGS = {_YAML + "int", _YAML + "float"}
#: Numbers that YAML 1.1 (PyYAML) reads otherwise than YAML 1.2 and most
#: readers do: refused, so that a file means one thing (0240 was 160 mm).
_YAML11_NUMBERS = (
    (re.compile(r"^[-+]?0[0-7_]+$"), "octal: a leading zero"),
    (re.compile(r"^[-+]?[0-9][0-9_]*(:[0-5]?[0-9])+(\.[0-9_]*)?$"), "base 60: colons"),
)
_YAML11_FIX = "write the number without a leading zero or colons, or quote it for a text"


def load_yaml(path: str | Path) -> tuple[Any, dict[tuple, Location]]:
    """The document and, for every mapping key and list item, its (line, column)
    (the key's position, which is where a reader looks for the field).

    Raises
    ------
    ExperimentError
        The file cannot be read, is not UTF-8 text, is not valid YAML, or
        breaks one of the rules of this module; each issue at its line.
    """
    path = Path(path)
    file = str(path)
    if path.exists() and not path.is_file() and not path.is_dir():
        # /dev/zero never ends, a pipe without a writer never answers (a folder: the
        # system's own "Is a directory" below)
        raise ExperimentError([Issue(file, 1, 1, "(file)", "not a regular file (a device or "
                                     "a pipe): nothing to read as YAML")])
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise ExperimentError([Issue(file, 1, 1, "(file)", f"cannot read: "
                                     f"{exc.strerror or exc}")]) from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw.count(b"\n", 0, exc.start) + 1
        col = exc.start - (raw.rfind(b"\n", 0, exc.start) + 1) + 1
        raise ExperimentError([Issue(file, line, col, "(file)", f"not a UTF-8 text file "
                                     f"(byte 0x{raw[exc.start]:02x} at offset {exc.start})")]
                              ) from None
    return load_yaml_text(text, file)


def load_yaml_text(text: str, file: str) -> tuple[Any, dict[tuple, Location]]:
    """:func:`load_yaml` of ``text``, by the same rules, its issues located in
    ``file`` (a ``--set`` value: the option that gave it)."""
    loader = None
    try:
        loader = _AliasMarks(text)      # (its reader refuses a control character already)
        node = loader.get_single_node()
    except yaml.reader.ReaderError as exc:     # a control character: a binary file
        line = text.count("\n", 0, exc.position) + 1
        raise ExperimentError([Issue(file, line, 1, "(file)", "not a YAML text file: "
                                     f"character #x{exc.character:04x} is not allowed")]
                              ) from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None) or getattr(exc, "context_mark", None)
        line, col = (mark.line + 1, mark.column + 1) if mark else (1, 1)
        problem = getattr(exc, "problem", None) or str(exc)
        issue = Issue(file, line, col, "(syntax)", f"bad YAML: {problem}")
        raise ExperimentError([issue]) from None
    except RecursionError:
        raise ExperimentError([Issue(file, 1, 1, "(syntax)", "nested too deeply")]) from None
    finally:
        if loader is not None:
            loader.dispose()
    marks: dict[tuple, Location] = {}
    if node is None:
        return {}, marks
    marks[()] = _mark(node)
    assert loader is not None
    builder = _Builder(file, marks, loader.alias_marks)
    try:
        data = builder.value(node, (), None)
    except _Abort:
        pass
    except RecursionError:
        builder.issue(node, "nested too deeply")
    if builder.issues:
        raise ExperimentError(sorted(builder.issues, key=lambda i: (i.line, i.column)))
    return data, marks


def _mark(node: yaml.Node) -> Location:
    return node.start_mark.line + 1, node.start_mark.column + 1


class _AliasMarks(yaml.SafeLoader):
    """The safe loader's composer, keeping where each alias is written: an
    alias composes to its anchor's node itself, whose mark is the anchor's."""

    def __init__(self, text: str) -> None:
        super().__init__(text)
        #: id(node) -> the (line, column) of each alias of it, in document order
        self.alias_marks: dict[int, list[Location]] = {}

    def compose_node(self, parent: yaml.Node | None, index: Any) -> yaml.Node:
        if self.check_event(yaml.AliasEvent):
            mark = self.peek_event().start_mark
            node = super().compose_node(parent, index)
            self.alias_marks.setdefault(id(node), []).append((mark.line + 1, mark.column + 1))
            return node
        return super().compose_node(parent, index)


def _tag(node: yaml.Node) -> str:
    """A tag as written (``!!python/name:os.system``, ``!foo``)."""
    return "!!" + node.tag.removeprefix(_YAML) if node.tag.startswith(_YAML) else node.tag


class _Abort(Exception):
    """Stop building: the alias budget is spent (the issue is recorded)."""


class _Builder:
    """Builds the data of a composed document, recording the marks and the
    issues of the rules above."""

    def __init__(self, file: str, marks: dict[tuple, Location],
                 alias_marks: dict[int, list[Location]] | None = None) -> None:
        self.file = file
        self.marks = marks
        self.alias_marks = alias_marks or {}
        self.uses: dict[int, int] = {}     # node -> its uses met so far, in document order
        self.issues: list[Issue] = []
        self.seen: set[int] = set()        # nodes built once: meeting one again is an alias
        self.open: set[int] = set()        # nodes being built: meeting one is a recursive alias
        self.expanded = 0
        self.scalars = yaml.SafeLoader("")

    def issue(self, node: yaml.Node, message: str, field: str = "(syntax)",
              at: Location | None = None) -> None:
        line, col = at or _mark(node)
        self.issues.append(Issue(self.file, line, col, field, message))

    def where(self, node: yaml.Node, site: tuple | None) -> Location:
        """Where this use of ``node`` is written: its own mark the first time
        the document has it, then its aliases' in turn. Inside an alias's
        expansion (``site``) nothing is written again: the node's own mark."""
        aliases = self.alias_marks.get(id(node))
        if site is not None or not aliases:
            return _mark(node)
        k = self.uses.get(id(node), 0)
        self.uses[id(node)] = k + 1
        return _mark(node) if k == 0 else aliases[min(k - 1, len(aliases) - 1)]

    def value(self, node: yaml.Node, path: tuple, site: tuple | None) -> Any:
        """The data of ``node`` at ``path``; ``site`` is the path where the alias
        being expanded is used (None outside aliases)."""
        field = field_name(path)
        key = id(node)
        if key in self.open:
            self.issue(node, "an alias that contains itself", field)
            return None
        if site is None and key in self.seen:
            site = path
        self.seen.add(key)
        if site is not None:
            self.expanded += 1
            if self.expanded > ALIAS_VALUES:
                self.issues.append(Issue(self.file, *self.marks[site], field_name(site),
                                         f"aliases expand to more than {ALIAS_VALUES} "
                                         "values; write them out"))
                raise _Abort
        if isinstance(node, yaml.ScalarNode):
            return self.scalar(node, field)
        expected = _YAML + ("map" if isinstance(node, yaml.MappingNode) else "seq")
        if node.tag != expected:
            self.issue(node, f"tag {_tag(node)} is not allowed (plain YAML values only)", field)
            return None
        self.open.add(key)
        try:
            if isinstance(node, yaml.MappingNode):
                return self.mapping(node, path, site)
            return self.sequence(node, path, site)
        finally:
            self.open.discard(key)

    def scalar(self, node: yaml.ScalarNode, field: str) -> Any:
        if node.tag not in _PLAIN_TAGS:
            self.issue(node, f"tag {_tag(node)} is not allowed (plain YAML values only)", field)
            return None
        if node.tag == _YAML + "bool" and node.style is None \
                and node.value.lower() not in ("true", "false"):
            # YAML 1.1's yes/no/on/off: strings in YAML 1.2 and most readers
            self.issue(node, f"{node.value} reads as "
                       f"{self.scalars.construct_object(node, deep=True)} in YAML 1.1, which "
                       "reads this file, and as a text in YAML 1.2: write true or false, or "
                       "quote it for a text", field)
            return None
        if node.tag in _NUMBER_TAGS and node.style is None:
            for form, meaning in _YAML11_NUMBERS:
                if form.match(node.value):
                    read = self.scalars.construct_object(node, deep=True)
                    self.issue(node, f"{node.value} reads as {read} ({meaning}) in YAML 1.1, "
                               f"which reads this file, and otherwise in YAML 1.2: "
                               f"{_YAML11_FIX}", field)
                    return None
        try:
            value = self.scalars.construct_object(node, deep=True)
        except Exception:   # noqa: BLE001 - !!int abc, 2021-13-45: the text does not fit its tag
            self.issue(node, f"{node.value!r} is not a valid {_tag(node)}", field)
            return None
        if isinstance(value, str):
            try:
                value.encode("utf-8")
            except UnicodeEncodeError as exc:   # "\ud800": no text has it (printing it crashed)
                self.issue(node, f"not Unicode text: a lone surrogate "
                           f"\\u{ord(value[exc.start]):04x} (an escape of half a character)",
                           field)
                return None
        return value

    def mapping(self, node: yaml.MappingNode, path: tuple, site: tuple | None) -> dict:
        out: dict[str, Any] = {}
        first: dict[str, Location] = {}
        for key_node, value_node in node.value:
            if not isinstance(key_node, yaml.ScalarNode) or key_node.tag not in _PLAIN_TAGS:
                what = ("merge keys (<<) are not expanded; write the keys out"
                        if key_node.tag == _YAML + "merge" else "a key must be a plain scalar")
                self.issue(key_node, what, field_name(path), self.where(key_node, site))
                self.where(value_node, site)        # (uses in document order: the value's)
                continue
            key = key_node.value
            here = self.where(key_node, site)
            if key in first:
                self.issue(key_node, f"duplicate key (first at line {first[key][0]})",
                           field_name(path + (key,)), here)
                self.where(value_node, site)        # (a use of the value, unread)
                continue
            first[key] = here
            self.marks.setdefault(path + (key,), here)
            self.where(value_node, site)
            out[key] = self.value(value_node, path + (key,), site)
        return out

    def sequence(self, node: yaml.SequenceNode, path: tuple, site: tuple | None) -> list:
        items = []
        for i, item in enumerate(node.value):
            self.marks.setdefault(path + (i,), self.where(item, site))
            # an alias item's own mark is its anchor's: the list is where it is used
            used = site or (path if id(item) in self.seen else None)
            items.append(self.value(item, path + (i,), used))
        return items
