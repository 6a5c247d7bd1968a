"""Replaying an MCAP log in Rerun: to an ``.rrd`` file or a spawned viewer."""
from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from ..errors import LogError
from ..logs.reader import check_log, read_attachments, read_log
from ..logs.writer import wall_clock_file
from .converter import ARENA_ATTACHMENT, RerunConverter
from .panels import PANELS_ATTACHMENT, Layout
from .prefix import RunTag


def wall_clock_rows(path: str | Path) -> list[tuple[str, int, dict[str, Any]]]:
    """The wall-clock fields of a log (QP solve times), from its side file."""
    side = wall_clock_file(path)
    if not side.exists():
        return []
    out = []
    lines = side.read_text().splitlines()
    for n, line in enumerate(lines, 1):
        try:
            row = json.loads(line)
        except json.JSONDecodeError:
            if n == len(lines):     # the torn last line of a killed run
                break
            raise LogError(f"{side}:{n}: not a JSON line: the side file is damaged") from None
        if not (isinstance(row, dict) and isinstance(row.get("topic"), str)
                and isinstance(row.get("t_ns"), int)):
            raise LogError(f"{side}:{n}: not a wall-clock row (an object with a topic and "
                           "t_ns): the side file is damaged")
        topic, t_ns = row.pop("topic"), row.pop("t_ns")
        out.append((topic, t_ns, row))
    return out


def series_of(path: str | Path) -> tuple[dict[str, tuple[list[int], list[list[float]]]],
                                          list[tuple[int, str]]]:
    """(series, events) of a log without sending anything: series keyed by
    entity path ``topic/kind/field`` with log times (ns) and values."""
    conv = RerunConverter()
    conv.add_records(read_log(path))
    return {k: (list(t), list(v)) for k, (t, v) in conv.series.items()}, list(conv.events)


def converter_of(path: str | Path, run: RunTag | None = None) -> RerunConverter:
    """A converter with the arena and panels that the log's setup attached
    (its entities under ``run``, for a view of several runs)."""
    attached = read_attachments(path)
    arena = attached.get(ARENA_ATTACHMENT)
    panels = attached.get(PANELS_ATTACHMENT)
    try:    # (MCAP's attachments carry a CRC that its reader does not check)
        return RerunConverter(json.loads(arena) if arena else None,
                              Layout.from_json(panels) if panels else None, run)
    except (ValueError, KeyError, TypeError) as exc:
        raise LogError(f"{path}: damaged: its attached {ARENA_ATTACHMENT} or "
                       f"{PANELS_ATTACHMENT} cannot be read ({type(exc).__name__}: "
                       f"{exc})") from None


def loaded_converter(path: str | Path, run: RunTag | None = None) -> RerunConverter:
    """:func:`converter_of` the log with every message of it added, and the
    wall-clock fields (QP solve times) of its side file: they have their own
    entities, and their panels (the same converter) plot them."""
    conv = converter_of(path, run)
    conv.add_records(read_log(path))
    conv.add_records(wall_clock_rows(path))
    return conv


def mcap_to_rrd(path: str | Path, rrd: str | Path | None = None, spawn: bool = False,
                application_id: str = "netsim") -> dict[str, int]:
    """Convert an MCAP log; write ``rrd`` and/or spawn a viewer. Returns the
    number of rows sent on each entity.

    Raises
    ------
    LogError
        ``path`` is not a netsim log (:func:`~netsim.logs.reader.check_log`);
        nothing is written. A log whose writer was killed is replayed up to
        its last whole chunk.
    """
    check_log(path)
    import rerun as rr

    conv = loaded_converter(path)
    rec = rr.RecordingStream(application_id)
    if rrd is not None:
        rec.save(str(rrd))
    if spawn:
        rec.spawn()
    conv.send(rec, final=True)
    rec.send_blueprint(conv.blueprint())
    rec.flush()
    if rrd is not None:
        rec.disconnect()
    return dict(conv.rows)
