"""``journal.jsonl``, the record of a sweep's finished runs that ``--resume``
continues from."""
from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from ..errors import SweepError
from .jsonio import json_default
from .runs import Run

#: The status of a finished run.
STATUSES = ("ok", "failed")
#: The fields of an executor's result that a journal entry keeps.
RESULT_FIELDS = ("status", "error", "attempts", "metrics", "wall_s", "worker", "finished_at",
                 "started_unix_s")


def journal_entry(run: Run, result: dict[str, Any]) -> dict[str, Any]:
    """The journal line of ``run`` from its executor's ``result``: the run's
    coordinates, the result, the traceback if any, and how to reproduce it."""
    entry = {"run_id": run.run_id, "point": run.point, "variant": run.variant,
             "replicate": run.replicate, "seed": run.seed, "params": run.params,
             **{k: result.get(k) for k in RESULT_FIELDS},
             "reproduce": run.reproduce()}
    if result.get("traceback"):
        entry["traceback"] = result["traceback"]
    return entry


class Journal:
    """``journal.jsonl``: one JSON line per finished run, appended, flushed and
    fsynced line by line. Only newline-terminated lines count: a line torn by
    a kill is ignored when read and cut off before the next append."""

    def __init__(self, path: Path) -> None:
        self.path = Path(path)
        self._f: Any = None

    def read(self) -> dict[str, dict[str, Any]]:
        """Finished runs by id (a later line for the same run wins).

        Raises
        ------
        SweepError
            A whole line (newline-terminated: the torn last one is not) that
            is not a run's entry (a JSON object with a ``run_id`` and a
            :data:`STATUSES` status): the journal is damaged there, and
            resuming or reporting around it would count runs differently.
        """
        if not self.path.exists():
            return {}
        entries = {}
        for n, line in enumerate(self.path.read_bytes().split(b"\n")[:-1], 1):
            try:
                entry = json.loads(line)
            except ValueError:
                entry = None
            if not (isinstance(entry, dict) and isinstance(entry.get("run_id"), str)
                    and entry.get("status") in STATUSES):
                raise SweepError(f"{self.path}:{n}: damaged: not a run's entry (a JSON object "
                                 f"with a run_id and a status, one of {', '.join(STATUSES)}); "
                                 "delete the line to run that run again on --resume")
            entries[entry["run_id"]] = entry
        return entries

    def open(self) -> None:
        """Open for appending, first cutting off a torn last line."""
        if self.path.exists():
            raw = self.path.read_bytes()
            cut = raw.rfind(b"\n") + 1
            if cut < len(raw):
                with open(self.path, "r+b") as f:
                    f.truncate(cut)
        self._f = open(self.path, "ab")

    def append(self, entry: dict[str, Any]) -> None:
        """Append one run's entry and fsync it."""
        self._f.write((json.dumps(entry, default=json_default) + "\n").encode())
        self._f.flush()
        os.fsync(self._f.fileno())

    def close(self) -> None:
        """Close the file (if open)."""
        if self._f is not None:
            self._f.close()
            self._f = None
