"""Reading netsim's MCAP logs back: messages, the run's metadata and the
attached files, also from a log whose writer was killed."""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any, Iterator

from mcap.reader import NonSeekingReader


def read_log(path: str | Path) -> Iterator[tuple[str, int, dict[str, Any]]]:
    """(topic, log_time_ns, payload) of every message, in file order; works on
    a file whose writer was killed (no summary: a non-seeking read that stops
    at the first incomplete record)."""
    with Path(path).open("rb") as fh:
        reader = NonSeekingReader(fh, record_size_limit=None)
        try:
            for _schema_rec, channel, message in reader.iter_messages(log_time_order=False):
                yield channel.topic, message.log_time, json.loads(message.data)
        except Exception as exc:   # a truncated tail: stop at the last whole chunk
            if not _is_truncation(exc):
                raise


def _is_truncation(exc: Exception) -> bool:
    name = type(exc).__name__
    return name in ("EndOfFile", "RecordLengthLimitExceeded", "InvalidMagic") or \
        "end of file" in str(exc).lower() or isinstance(exc, (EOFError, ValueError))


def read_metadata(path: str | Path) -> dict[str, str]:
    """The ``run`` metadata record."""
    with Path(path).open("rb") as fh:
        for record in NonSeekingReader(fh).iter_metadata():
            if record.name == "run":
                return dict(record.metadata)
    return {}


def read_attachments(path: str | Path) -> dict[str, bytes]:
    """The attached files (the resolved experiment file, view descriptions, ...)."""
    with Path(path).open("rb") as fh:
        try:
            return {a.name: bytes(a.data) for a in NonSeekingReader(fh).iter_attachments()}
        except Exception as exc:
            if not _is_truncation(exc):
                raise
            return {}
