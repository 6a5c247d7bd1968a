"""Problems in an input file, each located by file, line, column and field."""
from __future__ import annotations

from dataclasses import dataclass

from pydantic import ValidationError as PydanticValidationError

from ..errors import ValidationError

Location = tuple[int, int]   # 1-based line and column
#: The "file" of a problem in a value the command line gave (``--set``).
COMMAND_LINE = "(command line)"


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


class ExperimentError(ValidationError):
    """An experiment file is invalid; ``issues`` lists every problem."""

    def __init__(self, issues: list[Issue]) -> None:
        self.issues = issues
        super().__init__("\n".join(str(i) for i in issues))


def locate(marks: dict[tuple, Location], loc: tuple) -> Location:
    """The mark of the deepest known prefix of ``loc``."""
    for n in range(len(loc), -1, -1):
        if tuple(loc[:n]) in marks:
            return marks[tuple(loc[:n])]
    return (1, 1)


def field_name(loc: tuple) -> str:
    """A location as a dotted field name (``networks.uwb.mean_s``)."""
    if not loc:
        return "(top level)"
    return ".".join(str(p) if str(p) else '""' for p in loc)   # (a key "" is named so)


def pydantic_issues(file: str, exc: PydanticValidationError, marks: dict[tuple, Location],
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


def on_the_command_line(issues: list[Issue], paths: list[tuple]) -> list[Issue]:
    """``issues`` with every one in a value the command line set (a field at
    or below one of ``paths``, the ``--set`` paths) located there, as
    ``(command line): --set PATH``: the file's line would be another
    value's, or its parent's."""
    names = [field_name(p) for p in paths]
    out = []
    for i in issues:
        name = next((n for n in names if i.field == n or i.field.startswith(n + ".")), None)
        if name is None:
            out.append(i)
        else:
            message = i.message if i.field == name else f"{i.field}: {i.message}"
            out.append(Issue(COMMAND_LINE, 0, 0, f"--set {name}", message))
    return out
