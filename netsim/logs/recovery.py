"""Making a killed run's log whole (``netsim recover``): every whole record
of the torn file rewritten into a complete MCAP, with its summary and footer,
which any MCAP reader opens (the ``mcap`` library's default reader needs the
footer that a killed writer never wrote)."""
from __future__ import annotations

import os
import shutil
from pathlib import Path
from typing import NamedTuple

from mcap.records import Attachment, Channel, Header, Message, Metadata, Schema
from mcap.writer import CompressionType, Writer

from .reader import check_log, records
from .writer import wall_clock_file


class Recovered(NamedTuple):
    """What :func:`recover_log` wrote."""

    out: Path
    messages: int


def recovered_path(path: str | Path) -> Path:
    """Where ``netsim recover`` writes by default: ``run.mcap`` ->
    ``run.recovered.mcap`` (the torn original stays as it was)."""
    return Path(path).with_suffix(".recovered.mcap")


def recover_log(path: str | Path, out: str | Path | None = None) -> Recovered:
    """Rewrite the whole records of the netsim log ``path`` (also one whose
    writer was killed) into ``out`` as a complete MCAP file.

    The header, schemas, channels, messages (the same log and publish times
    and sequence numbers), metadata and attachments are copied in file order,
    as :func:`~netsim.logs.reader.read_log` reads them; the torn tail (the
    chunk being written at the kill) is left out. The wall-clock side file,
    if any, is copied beside ``out``.

    Parameters
    ----------
    path
        The log.
    out
        The recovered log (default :func:`recovered_path`); written to a
        temporary file first, then moved into place.

    Raises
    ------
    LogError
        ``path`` is not a netsim log.
    """
    path = Path(path)
    check_log(path)
    out = Path(out) if out is not None else recovered_path(path)
    tmp = out.with_name(out.name + ".tmp")
    schemas: dict[int, int] = {}
    channels: dict[int, int] = {}
    messages = 0
    try:
        with tmp.open("wb") as fh:
            writer = Writer(fh, compression=CompressionType.ZSTD)
            for rec in records(path):
                if isinstance(rec, Header):
                    writer.start(profile=rec.profile, library=rec.library)
                elif isinstance(rec, Schema) and rec.id not in schemas:   # (repeated in a summary)
                    schemas[rec.id] = writer.register_schema(rec.name, rec.encoding, rec.data)
                elif isinstance(rec, Channel) and rec.id not in channels:
                    channels[rec.id] = writer.register_channel(
                        rec.topic, rec.message_encoding, schemas.get(rec.schema_id, 0),
                        dict(rec.metadata))
                elif isinstance(rec, Message):
                    writer.add_message(channels[rec.channel_id], log_time=rec.log_time,
                                       data=rec.data, publish_time=rec.publish_time,
                                       sequence=rec.sequence)
                    messages += 1
                elif isinstance(rec, Attachment):
                    writer.add_attachment(rec.create_time, rec.log_time, rec.name,
                                          rec.media_type, rec.data)
                elif isinstance(rec, Metadata):
                    writer.add_metadata(rec.name, dict(rec.metadata))
            writer.finish()
        os.replace(tmp, out)
    finally:
        tmp.unlink(missing_ok=True)
    side = wall_clock_file(path)
    if side.exists() and wall_clock_file(out) != side:
        shutil.copyfile(side, wall_clock_file(out))
    return Recovered(out, messages)
