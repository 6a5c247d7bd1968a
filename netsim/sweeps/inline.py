"""The executor of ``--workers 0``: every run in this process, one after the
other (a debugger works; a crash of a run ends the sweep)."""
from __future__ import annotations

from typing import Iterable

from .executor import OnResult
from .worker import execute


class InlinePool:
    """Runs the tasks one after the other in this process (``--workers 0``):
    for debugging; a crash of a run ends the sweep."""

    name = "inline"

    def run(self, tasks: Iterable[dict], on_result: OnResult) -> None:
        """Run the tasks in order, handing each result over as it finishes."""
        for task in tasks:
            result = execute(task)
            result["attempts"] = 1
            on_result(result)
