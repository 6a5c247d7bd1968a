"""Reading netsim's MCAP logs back: what a file is (:func:`check_log`), its
messages, the run's metadata and the attached files, also from a log whose
writer was killed (every whole record up to the torn tail: :func:`records`)."""
from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator

from mcap.records import Attachment, Channel, Header, McapRecord, Message, Metadata
from mcap.stream_reader import StreamReader

from ..errors import LogError

#: The first (and last) bytes of every MCAP file.
MCAP_MAGIC = b"\x89MCAP0\r\n"
#: The ``library`` of the header record :class:`~netsim.logs.writer.McapLogger` writes.
NETSIM_LIBRARY = "netsim"


@dataclass(frozen=True)
class LogInfo:
    """What :func:`check_log` found.

    Attributes
    ----------
    library
        The header's ``library`` (``netsim``).
    complete
        The file ends with its summary and footer (its writer closed it);
        False for a log whose writer was killed, which only netsim's reader
        (and ``netsim recover``) can read.
    """

    library: str
    complete: bool


def check_log(path: str | Path) -> LogInfo:
    """Check that ``path`` is an MCAP log written by netsim.

    Raises
    ------
    LogError
        It is empty, not an MCAP file (the message shows how it begins), an
        MCAP file of another writer, or cut before its header.
    OSError
        It cannot be read (missing, a folder).
    """
    path = Path(path)
    with path.open("rb") as fh:
        head = fh.read(len(MCAP_MAGIC))
        if not head:
            raise LogError(f"{path}: empty file, not an MCAP log")
        if head != MCAP_MAGIC:
            raise LogError(f"{path}: not an MCAP log: {_describe(head + fh.read(56))}")
        fh.seek(0)
        try:
            header = next(StreamReader(fh, record_size_limit=None).records)
        except Exception as exc:   # noqa: BLE001 - whatever a torn header raises
            raise LogError(f"{path}: an MCAP file cut before its header "
                           f"({type(exc).__name__}): no log to read") from None
        if not isinstance(header, Header) or header.library != NETSIM_LIBRARY:
            library = header.library if isinstance(header, Header) else "?"
            raise LogError(f"{path}: an MCAP file, but not a netsim log (written by "
                           f"{library or 'an unnamed library'!r})")
        fh.seek(-len(MCAP_MAGIC), 2)
        complete = fh.tell() > len(MCAP_MAGIC) and fh.read() == MCAP_MAGIC
    return LogInfo(header.library, complete)


def _describe(head: bytes) -> str:
    """How a file that is not an MCAP log begins, for the error message."""
    try:
        text = head.decode("utf-8")
    except UnicodeDecodeError:
        return f"binary data beginning {head[:16].hex(' ')}"
    first = text.splitlines()[0] if text.strip() else text
    return f"text beginning {first[:48]!r}"


def records(path: str | Path) -> Iterator[McapRecord]:
    """Every whole record of the file, in file order, chunks opened; on a
    file whose writer was killed, up to the last whole chunk (a non-seeking
    read that stops at the first incomplete record).

    Raises
    ------
    LogError
        A record that cannot be read before the file's end: the log is
        damaged there (flipped or zeroed bytes), not cut; what it holds past
        that point cannot be trusted, so nothing is made of it silently.
    """
    path = Path(path)
    size = path.stat().st_size
    with path.open("rb") as fh:
        # (the chunks' CRCs checked: a flipped byte that still decompresses is damage too)
        reader = StreamReader(fh, validate_crcs=True, record_size_limit=None)
        try:
            yield from reader.records
        except Exception as exc:   # noqa: BLE001 - whatever a torn or damaged record raises
            # a read that reached the file's end is a torn tail (the writer was
            # killed): stop at the last whole record; one that failed before it is
            # damage, whose exception says nothing about truncation
            if fh.tell() < size:
                raise LogError(f"{path}: damaged at or before byte {fh.tell()} of {size} "
                               f"({type(exc).__name__}: {exc}): not a log netsim can "
                               "read") from None


def read_log(path: str | Path) -> Iterator[tuple[str, int, dict[str, Any]]]:
    """(topic, log_time_ns, payload) of every message, in file order; works on
    a file whose writer was killed (see :func:`records`; a message that is
    not JSON, or on a channel the log never declared, is damage:
    :class:`LogError`)."""
    topics: dict[int, str] = {}
    for record in records(path):
        if isinstance(record, Channel):
            topics[record.id] = record.topic
        elif isinstance(record, Message):
            try:
                yield topics[record.channel_id], record.log_time, json.loads(record.data)
            except (KeyError, ValueError) as exc:
                raise LogError(f"{path}: damaged: message {record.sequence} at "
                               f"{record.log_time} ns cannot be read "
                               f"({type(exc).__name__}: {exc})") from None


def read_metadata(path: str | Path) -> dict[str, str]:
    """The ``run`` metadata record."""
    for record in records(path):
        if isinstance(record, Metadata) and record.name == "run":
            return dict(record.metadata)
    return {}


def read_attachments(path: str | Path) -> dict[str, bytes]:
    """The attached files (the resolved experiment file, view descriptions, ...)."""
    return {r.name: bytes(r.data) for r in records(path) if isinstance(r, Attachment)}
