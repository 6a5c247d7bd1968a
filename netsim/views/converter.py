"""Log messages to Rerun columns: our own conversion of log messages to Rerun columns
(Rerun does not plot JSON MCAP channels), used for replaying an MCAP log and
for streaming a running simulation live.

Every numeric field of every topic becomes a scalar series on the
simulated-time timeline (a duration, not wall clock), sent column-wise with
``send_columns``; events (deadline misses, overruns, dropped and stale
packets, failed QPs) become a text log; a setup's arena description (an
attachment of the log) adds the 2-D view: bodies, links (springs),
trajectories, the tube around each nominal state, planned paths, goals (and
the path through them) and limits. A :class:`~netsim.views.panels.Layout`
adds the curves that the default blueprint plots (:mod:`.derived`,
:mod:`.blueprint`); the raw series stay as data to inspect.
"""
from __future__ import annotations

from collections import Counter, defaultdict
from typing import Any, Callable, Iterable

import numpy as np

from ..core.trace import to_ns
from .blueprint import blueprint
from .derived import PlotDeriver
from .panels import Layout, network_tab
from .prefix import PrefixedRecording, RunTag

#: Attachment describing the 2-D arena view (see :class:`RerunConverter`).
ARENA_ATTACHMENT = "rerun_arena.json"

TIMELINE = "sim_time"
EVENT_KINDS = {"deadline_miss", "overrun", "dropped", "stale", "overflow"}
ROUTINE_TASK_KINDS = {"release", "start", "finish", "preempt", "resume"}
TRAIL_PERIOD_NS = 1_000_000_000   # a body's path is redrawn every simulated second


#: Fields that are counters or constant frame attributes, not signals: no series.
NOT_SIGNALS = frozenset({"t_s", "kind", "job", "index", "step", "k", "size_bits", "priority"})
_NUMBER = (int, float)


def _numeric_fields(payload: dict[str, Any]) -> dict[str, list[float]]:
    """Flatten the numeric fields of a message (scalars, and vectors by index),
    leaving out :data:`NOT_SIGNALS`."""
    out: dict[str, list[float]] = {}
    for key, value in payload.items():
        if key in NOT_SIGNALS:
            continue
        kind = type(value)
        if kind is bool:          # a flag (a QP's fallback) plots as 0 / 1
            out[key] = [float(value)]
        elif kind is float or kind is int:
            out[key] = [value]
        elif kind is list:
            if value and all(type(v) is float or type(v) is int for v in value):
                out[key] = value
        elif kind is np.ndarray:
            if value.ndim == 1 and value.size and value.dtype.kind in "fiu":
                out[key] = value.astype(float).tolist()
        elif isinstance(value, _NUMBER) and not isinstance(value, bool):   # numpy scalars
            out[key] = [float(value)]
    return out


def _entity(topic: str, kind: str, field: str) -> str:
    return f"{topic}/{kind}/{field}" if kind and not topic.endswith(kind) else f"{topic}/{field}"


class RerunConverter:
    """Log messages in, Rerun columns out.

    :meth:`add` takes messages (topic, log time in ns, payload) in time order;
    :meth:`send` sends what was added since the last call, so the same
    converter serves a replay (one send at the end) and a live view (a send
    every so often).

    Parameters
    ----------
    arena : dict, optional
        The 2-D view, as a setup attaches it: ``half_size`` (mm);
        ``bodies`` [{name, topic, field, x, y, offset}]: a body's position is
        ``payload[field][x], payload[field][y]`` plus ``offset``; ``links``
        [[i, j]] between bodies; ``tubes`` [{name, topic, field, x, y, offset,
        polygon}]: the polygon (the tube's cross-section) drawn around the
        nominal state; ``plans`` [{name, topic, field, offset}]: a list of
        planned positions; ``goals`` [{name, times_s, positions}]: absolute
        goal positions from each time on; ``limits`` {name: value}: constant
        ±limit series under ``/limits``.
    layout : Layout, optional
        The setup's panels (see :mod:`netsim.views.panels`); netsim's own
        network tab is added after them.
    run : RunTag, optional
        One run of several in a recording (the sweep view): every entity is
        sent under the run's name (:meth:`RunTag.path`), its curves in its
        colour. :attr:`rows` and :attr:`series` keep the paths of a single
        run's view.
    """

    def __init__(self, arena: dict[str, Any] | None = None,
                 layout: Layout | None = None, run: RunTag | None = None) -> None:
        self.arena = arena
        self.layout = (layout or Layout()).with_tabs(network_tab())
        self.run = run
        self.plots = PlotDeriver(self.layout, run)
        self.rows: Counter[str] = Counter()
        self._series: dict[str, tuple[list[int], list[list[float]]]] = defaultdict(
            lambda: ([], []))
        self._width: dict[str, int] = {}
        # (topic, kind) -> field -> (its entity, the entity's width, its series'
        # times and rows, where PlotDeriver wants its rows or None)
        self._names: dict[tuple[str, str], dict[str, tuple]] = {}
        self._rows_first: int | None = None     # the instants of the rows (PlotDeriver.saw)
        self._rows_last = 0
        self._events: list[tuple[int, str]] = []
        self._by_topic: dict[str, list[tuple[str, dict[str, Any]]]] = defaultdict(list)
        self._items: dict[str, tuple[list[int], list[Any]]] = defaultdict(lambda: ([], []))
        self._bodies_at: dict[int, dict[str, np.ndarray]] = {}
        self._first_ns: int | None = None
        self._last_ns = 0
        self._static_sent = False
        self._paths: dict[str, list[np.ndarray]] = {}
        self._trail_at: dict[str, int] = {}
        self._trail_end: dict[str, int] = {}
        if arena:
            for role in ("bodies", "tubes", "plans"):
                for spec in arena.get(role, []):
                    self._by_topic[spec["topic"]].append((role, spec))

    @property
    def series(self) -> dict[str, tuple[list[int], list[list[float]]]]:
        """Scalar series not yet sent, by entity path: (log times ns, rows)."""
        return self._series

    @property
    def events(self) -> list[tuple[int, str]]:
        """Text events not yet sent: (log time ns, text)."""
        return self._events

    # -- input -------------------------------------------------------------------
    def add(self, topic: str, t_ns: int, payload: dict[str, Any]) -> None:
        """One message."""
        if self._first_ns is None:
            self._first_ns = t_ns
        self._last_ns = max(self._last_ns, t_ns)
        kind = payload.get("kind", "")
        if kind in EVENT_KINDS or (kind == "qp" and payload.get("fallback")):
            self._events.append((t_ns, f"{topic}: {kind}: " + ", ".join(
                f"{k}={v}" for k, v in payload.items() if k not in ("t_s", "kind"))))
        names = self._names.get((topic, kind))
        if names is None:
            names = self._names[(topic, kind)] = {}
        for field, values in _numeric_fields(payload).items():
            route = names.get(field)
            if route is None:
                entity = _entity(topic, kind, field)
                route = names[field] = (entity, self._width.setdefault(entity, len(values)),
                                        *self._series[entity], self.plots.sink(entity))
            entity, width, times, rows, plot = route
            if width != len(values):
                continue
            times.append(t_ns)
            rows.append(values)
            if self._rows_first is None:
                self._rows_first = t_ns
            if t_ns > self._rows_last:
                self._rows_last = t_ns
            if plot is not None:
                plot(entity, t_ns, values)
        for role, spec in self._by_topic.get(topic, ()):
            value = payload.get(spec["field"])
            if value is None:
                continue
            if role == "bodies":
                p = np.array([value[spec["x"]], value[spec["y"]]], float) + spec["offset"]
                self._bodies_at.setdefault(t_ns, {})[spec["name"]] = p
                self._item(f"/arena/{spec['name']}", t_ns, p)
            elif role == "tubes":
                # the cross-section is drawn once (``<tube>/shape``); each row only
                # moves it to the nominal state
                c = [value[spec["x"]] + spec["offset"][0], value[spec["y"]] + spec["offset"][1],
                     0.0]
                self._item(f"/arena/{spec['name']}", t_ns, c)
            else:
                self._item(f"/arena/{spec['name']}", t_ns,
                           np.asarray(value, float).reshape(-1, 2) + spec["offset"])

    def add_records(self, records: Iterable[tuple[str, int, dict[str, Any]]]) -> None:
        for topic, t_ns, payload in records:
            self.add(topic, t_ns, payload)

    def _item(self, entity: str, t_ns: int, value: Any) -> None:
        times, values = self._items[entity]
        times.append(t_ns)
        values.append(value)

    # -- output ------------------------------------------------------------------
    def send(self, rec: Any, final: bool = False) -> None:
        """Send everything added since the last call to the recording ``rec``."""
        import rerun as rr

        if self.run is not None:
            rec = PrefixedRecording(rec, self.run)

        def index(times: list[int]) -> list[Any]:
            return [rr.TimeColumn(TIMELINE, duration=np.asarray(times, "timedelta64[ns]"))]

        for entity, (times, rows) in self._series.items():
            if times:
                rec.send_columns(entity, indexes=index(times),
                                 columns=rr.Scalars.columns(scalars=np.asarray(rows, float)))
                self.rows[entity] += len(times)
                times.clear()
                rows.clear()
        if self._events:
            rec.send_columns("/events", indexes=index([e[0] for e in self._events]),
                             columns=rr.TextLog.columns(text=[e[1] for e in self._events]))
            self.rows["/events"] += len(self._events)
            self._events.clear()
        if self.arena:
            self._send_arena(rec, index, final)
        if self._rows_first is not None:
            self.plots.saw(self._rows_first, self._rows_last)
        self.plots.send(rec, index)
        self.rows.update(self.plots.rows)
        self.plots.rows.clear()

    def _send_arena(self, rec: Any, index: Callable, final: bool) -> None:
        import rerun as rr

        spec = self.arena
        bodies = {b["name"]: b for b in spec.get("bodies", [])}
        tubes = {t["name"]: t for t in spec.get("tubes", [])}
        links: dict[str, tuple[list[int], list[Any]]] = defaultdict(lambda: ([], []))
        complete = sorted(t for t, at in self._bodies_at.items() if len(at) == len(bodies)
                          or final)
        names = list(bodies)
        for t in complete:
            at = self._bodies_at.pop(t)
            for a, b in spec.get("links", []):
                na, nb = names[a], names[b]
                if na in at and nb in at:
                    links[f"/arena/link_{na}_{nb}"][0].append(t)
                    links[f"/arena/link_{na}_{nb}"][1].append(np.stack([at[na], at[nb]]))
        for entity, (times, values) in list(self._items.items()) + list(links.items()):
            name = entity.rsplit("/", 1)[1]
            if not times and not (final and name in bodies):
                continue
            if name in bodies:
                p = np.asarray(values)
                if times:
                    rec.send_columns(entity, indexes=index(times), columns=rr.Points2D.columns(
                        positions=p, radii=np.full(len(p), 20.0)))
                # the trajectory so far: a row every simulated second (and at the
                # end), not every sample, which would send O(n^2) points
                trail_t, trail = self._trail_rows(entity, times, p, final)
                if trail_t:
                    rec.send_columns(entity + "_path", indexes=index(trail_t),
                                     columns=rr.LineStrips2D.columns(strips=trail))
                    self.rows[entity + "_path"] += len(trail_t)
            elif name in tubes:
                rec.send_columns(entity, indexes=index(times), columns=rr.Transform3D.columns(
                    translation=np.asarray(values, float)))
            else:
                rec.send_columns(entity, indexes=index(times),
                                 columns=rr.LineStrips2D.columns(strips=list(values)))
            self.rows[entity] += len(times)
            times.clear()
            values.clear()
        if not self._static_sent:
            h = float(spec.get("half_size", 1000.0))
            rec.log("/arena/limits", rr.LineStrips2D(
                [[[-h, -h], [h, -h], [h, h], [-h, h], [-h, -h]]]), static=True)
            for name, tube in tubes.items():
                poly = np.asarray(tube["polygon"], float)
                rec.log(f"/arena/{name}/shape", rr.LineStrips2D([np.vstack([poly, poly[:1]])]),
                        static=True)
            for goal in spec.get("goals", []):
                t = [to_ns(s) for s in goal["times_s"]]
                rec.send_columns(f"/arena/{goal['name']}", indexes=index(t),
                                 columns=rr.Points2D.columns(
                                     positions=np.asarray(goal["positions"], float),
                                     radii=np.full(len(t), 12.0)))
                self.rows[f"/arena/{goal['name']}"] += len(t)
                if len(t) > 1:      # the path the goal moves along (thesis 6.5)
                    rec.log(f"/arena/{goal['name']}_path", rr.LineStrips2D(
                        [np.asarray(goal["positions"], float)]), static=True)
            self._static_sent = True
        for name, value in spec.get("limits", {}).items():
            t = [self._first_ns or 0, self._last_ns]
            rec.send_columns(f"/limits/{name}", indexes=index(t), columns=rr.Scalars.columns(
                scalars=np.array([[value, -value], [value, -value]], float)))

    def _trail_rows(self, entity: str, times: list[int], points: np.ndarray,
                    final: bool) -> tuple[list[int], list[np.ndarray]]:
        """Rows of a body's path: the path up to each whole simulated second
        (thinned to at most 2000 points), and up to the last point at the end."""
        path = self._paths.setdefault(entity, [])
        last = self._trail_at.get(entity, -TRAIL_PERIOD_NS)
        out_t, out = [], []
        for t, point in zip(times, points):
            path.append(point)
            if len(path) > 2000:
                del path[1::2]
            if t - last >= TRAIL_PERIOD_NS:
                out_t.append(t)
                out.append(np.asarray(path))
                last = t
        if times:
            self._trail_end[entity] = times[-1]
        end = self._trail_end.get(entity)
        if final and path and end is not None and last != end:
            out_t.append(end)
            out.append(np.asarray(path))
            last = end
        self._trail_at[entity] = last
        return out_t, out

    def blueprint(self) -> Any:
        """The default layout (:func:`netsim.views.blueprint.blueprint`): the
        same for a replay and a live stream, whatever the data seen."""
        return blueprint(self.layout, bool(self.arena))
