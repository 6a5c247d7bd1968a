"""MCAP log to Rerun: our own conversion, since Rerun does not plot JSON MCAP
channels. Every numeric field of every topic becomes a scalar series on the
simulated-time timeline (a duration, not wall clock), sent column-wise with
``send_columns``; events (deadline misses, overruns, dropped and stale
packets, failed QPs) become a text log."""
from __future__ import annotations

import json
from collections import defaultdict
from pathlib import Path
from typing import Any

import numpy as np

from .mcap_log import read_attachments, read_log

#: Attachment describing the 2-D arena view: which topic and field hold the
#: bodies' positions (index of x and y, offset added), which bodies are linked,
#: and the arena's half-size. Setups attach it; replay draws it.
ARENA_ATTACHMENT = "rerun_arena.json"

TIMELINE = "sim_time"
EVENT_KINDS = {"deadline_miss", "overrun", "dropped", "stale", "overflow"}


def _numeric_fields(payload: dict[str, Any]) -> dict[str, list[float]]:
    """Flatten the numeric fields of a message: scalars, and vectors by index."""
    out: dict[str, list[float]] = {}
    for key, value in payload.items():
        if key in ("t_s", "kind") or isinstance(value, bool):
            continue
        if isinstance(value, (int, float)):
            out[key] = [float(value)]
        elif isinstance(value, list) and value and all(
                isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
            out[key] = [float(v) for v in value]
    return out


def series_of(path: str | Path) -> tuple[dict[str, tuple[list[int], list[list[float]]]],
                                          list[tuple[int, str, str]]]:
    """(series, events): series keyed by entity path ``topic/kind/field`` with
    their log times (ns) and values; events as (time ns, entity, text)."""
    series: dict[str, tuple[list[int], list[list[float]]]] = defaultdict(lambda: ([], []))
    events: list[tuple[int, str, str]] = []
    for topic, t_ns, payload in read_log(path):
        kind = payload.get("kind", "")
        if kind in EVENT_KINDS or (kind == "qp" and payload.get("fallback")):
            events.append((t_ns, topic, f"{kind}: " + ", ".join(
                f"{k}={v}" for k, v in payload.items() if k not in ("t_s", "kind"))))
        for field, values in _numeric_fields(payload).items():
            entity = f"{topic}/{kind}/{field}" if kind and not topic.endswith(kind) \
                else f"{topic}/{field}"
            times, rows = series[entity]
            if rows and len(rows[0]) != len(values):
                continue
            times.append(t_ns)
            rows.append(values)
    return dict(series), events


def mcap_to_rrd(path: str | Path, rrd: str | Path | None = None, spawn: bool = False,
                application_id: str = "netsim") -> dict[str, int]:
    """Convert an MCAP log; write ``rrd`` and/or spawn a viewer. Returns the
    number of rows of each series."""
    import rerun as rr

    series, events = series_of(path)
    rec = rr.RecordingStream(application_id)
    if rrd is not None:
        rec.save(str(rrd))
    if spawn:
        rec.spawn()
    rows = {}
    for entity, (times, values) in sorted(series.items()):
        t = np.asarray(times, dtype="timedelta64[ns]")
        v = np.asarray(values, dtype=float)
        rec.send_columns(entity, indexes=[rr.TimeColumn(TIMELINE, duration=t)],
                         columns=rr.Scalars.columns(scalars=v))
        rows[entity] = len(times)
    if events:
        t = np.asarray([e[0] for e in events], dtype="timedelta64[ns]")
        rec.send_columns("/events", indexes=[rr.TimeColumn(TIMELINE, duration=t)],
                         columns=rr.TextLog.columns(text=[f"{e[1]}: {e[2]}" for e in events]))
        rows["/events"] = len(events)
    arena = read_attachments(path).get(ARENA_ATTACHMENT)
    if arena is not None:
        rows.update(_send_arena(rec, path, json.loads(arena)))
    _send_blueprint(rec, series, arena is not None)
    rec.flush()
    if rrd is not None:
        rec.disconnect()
    return rows


def _send_arena(rec: Any, path: str | Path, spec: dict[str, Any]) -> dict[str, int]:
    """Bodies as points, links (springs) as segments, trajectories, the arena box."""
    import rerun as rr

    times, states = [], []
    for topic, t_ns, payload in read_log(path):
        if topic == spec["topic"]:
            times.append(t_ns)
            states.append(payload[spec["field"]])
    if not times:
        return {}
    t = np.asarray(times, dtype="timedelta64[ns]")
    x = np.asarray(states, dtype=float)
    pos = {}
    rows = {}
    for body in spec["bodies"]:
        p = np.column_stack([x[:, body["x"]], x[:, body["y"]]]) + np.asarray(body["offset"])
        pos[body["name"]] = p
        entity = f"/arena/{body['name']}"
        rec.send_columns(entity, indexes=[rr.TimeColumn(TIMELINE, duration=t)],
                         columns=rr.Points2D.columns(positions=p, radii=np.full(len(p), 20.0)))
        rec.log(f"/arena/{body['name']}_path", rr.LineStrips2D([p]), static=True)
        rows[entity] = len(p)
    for a, b in spec.get("links", []):
        na, nb = spec["bodies"][a]["name"], spec["bodies"][b]["name"]
        strips = [np.stack([pa, pb]) for pa, pb in zip(pos[na], pos[nb])]
        entity = f"/arena/link_{na}_{nb}"
        rec.send_columns(entity, indexes=[rr.TimeColumn(TIMELINE, duration=t)],
                         columns=rr.LineStrips2D.columns(strips=strips))
        rows[entity] = len(strips)
    h = float(spec.get("half_size", 1000.0))
    rec.log("/arena/limits", rr.LineStrips2D([[[-h, -h], [h, -h], [h, h], [-h, h], [-h, -h]]]),
            static=True)
    return rows


def _send_blueprint(rec: Any, series: dict[str, Any], arena: bool) -> None:
    """The default layout: the arena (if any), the state series, network and QP
    series, the event log."""
    import rerun.blueprint as rrb

    roots = sorted({"/" + e.split("/")[1] for e in series})
    plots = [rrb.TimeSeriesView(origin=r, name=r) for r in roots]
    right = rrb.Vertical(*plots[:4], rrb.TextLogView(origin="/events", name="events"))
    layout = rrb.Horizontal(rrb.Spatial2DView(origin="/arena", name="arena"), right) \
        if arena else right
    rec.send_blueprint(rrb.Blueprint(layout))
