"""Several runs' logs in one Rerun recording (the sweep view): each run
converted by the replay's converter under its own :class:`RunTag`, and one
default blueprint for all of them, built from the union of their layouts,
so that each panel holds the same quantity of every run."""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

from ..errors import ConfigurationError
from ..logs.reader import check_log
from .blueprint import blueprint
from .panels import Layout
from .prefix import RunTag
from .replay import loaded_converter


def overlay_to_rrd(runs: Sequence[tuple[RunTag, str | Path]], rrd: str | Path,
                   application_id: str = "netsim") -> dict[str, int]:
    """Write the logs of ``runs`` (a tag and an MCAP log each) to one ``rrd``.
    Returns the number of rows sent on each entity, by its path in the file.

    Runs are converted and sent one after the other, so that only one run's
    rows are held at a time.

    Raises
    ------
    ConfigurationError
        No run, or two runs with the same name (one would hide the other).
    LogError
        A log is not a netsim log (:func:`~netsim.logs.reader.check_log`),
        checked for every run before anything is written.
    """
    names = [tag.name for tag, _ in runs]
    if not runs or len(set(names)) != len(names):
        raise ConfigurationError(f"an overlay needs one or more runs of distinct names: {names}")
    for _, path in runs:
        check_log(path)
    import rerun as rr

    rec = rr.RecordingStream(application_id)
    rec.save(str(rrd))
    layout, arena, rows = Layout(), False, {}
    for tag, path in runs:
        conv = loaded_converter(path, tag)
        conv.send(rec, final=True)
        layout = layout.union(conv.layout)
        arena = arena or bool(conv.arena)
        rows.update({tag.path(entity): n for entity, n in conv.rows.items()})
    rec.send_blueprint(blueprint(layout, arena))
    rec.flush()
    rec.disconnect()
    return rows
