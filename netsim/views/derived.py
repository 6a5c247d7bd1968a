"""The curves of a :class:`~netsim.views.panels.Layout`, derived from the
raw series as they are converted: one entity per curve under its panel's
path, with its name, colour, unit and source as static data (the blueprint
test reads them back), and the levels (limits, goals, bands) drawn from the
first to the last instant seen.
"""
from __future__ import annotations

import re
from collections import defaultdict
from typing import Any, Callable

import numpy as np

from ..core.trace import to_ns
from .panels import COLORS, Layout, Level, Panel, Reducer, Series, reducer_registry
from .prefix import RunTag


def _slug(text: str) -> str:
    """An entity name for a label (``+limit`` and ``-limit`` stay apart)."""
    text = text.replace("+", " plus ").replace("-", " minus ")
    return re.sub(r"[^A-Za-z0-9_]+", "_", text).strip("_") or "curve"


class _Curve:
    """One plotted entity: a series bound to one raw entity."""

    def __init__(self, path: str, label: str, series: Series, panel: Panel, source: str) -> None:
        self.path, self.label, self.series, self.panel, self.source = (path, label, series,
                                                                       panel, source)
        self.reducer: Reducer = reducer_registry.get(series.reduce)()
        self.times: list[int] = []
        self.values: list[float] = []
        self.pending: list[tuple[int, float]] = []   # waiting for ``minus`` to reach their time
        self.static_sent = False


class PlotDeriver:
    """Raw rows in (:meth:`row`), plotted curves out (:meth:`send`).

    ``rows`` counts the rows sent on each curve since it was last cleared
    (levels are redrawn at every send and not counted). With ``run`` (one
    run of a sweep view) a curve's name starts with the run's, it has the
    run's colour, and its ``source`` names the run's raw entity."""

    def __init__(self, layout: Layout, run: RunTag | None = None) -> None:
        self.layout = layout
        self.run = run
        self.rows: dict[str, int] = defaultdict(int)
        self._panels = layout.paths()
        self._bound: dict[str, list[_Curve]] = {}        # raw entity -> its curves
        self._minus_of: dict[str, list[_Curve]] = defaultdict(list)
        self._held: dict[str, list[tuple[int, list[float]]]] = {}   # last two rows of a minus
        self._curves: list[_Curve] = []
        self._first_ns: int | None = None
        self._last_ns = 0
        self._levels_sent: set[str] = set()     # levels whose static data is sent
        minus = {s.minus for p in self._panels.values() for s in p.series if s.minus}
        for m in minus:
            self._held[m] = []

    @property
    def curves(self) -> list[_Curve]:
        """Every curve bound so far: its ``path``, ``label``, ``series``,
        ``panel`` and the raw entity it reads (``source``)."""
        return list(self._curves)

    def _bind(self, entity: str) -> list[_Curve]:
        out = []
        for path, panel in self._panels.items():
            for series in panel.series:
                label = series.match(entity)
                if label is None:
                    continue
                curve = _Curve(f"{path}/{_slug(label)}", label, series, panel, entity)
                out.append(curve)
                self._curves.append(curve)
                if series.minus:
                    self._minus_of[series.minus].append(curve)
        return out

    def sink(self, entity: str) -> Callable[[str, int, list[float]], None] | None:
        """Where a raw entity's rows go: :meth:`row`, or None when no curve
        reads the entity and no difference waits on it (its rows change
        nothing here; the instants seen come from :meth:`saw`)."""
        curves = self._bound.get(entity)
        if curves is None:
            curves = self._bound[entity] = self._bind(entity)
        return self.row if curves or entity in self._held else None

    def saw(self, first_ns: int, last_ns: int) -> None:
        """Raw rows were seen from ``first_ns`` to ``last_ns``: the span the
        levels are drawn over (from the first instant seen to the last)."""
        if self._first_ns is None:
            self._first_ns = first_ns
        if last_ns > self._last_ns:
            self._last_ns = last_ns

    def row(self, entity: str, t_ns: int, values: list[float]) -> None:
        """One row of a raw entity (the span of the rows is told by :meth:`saw`)."""
        held = self._held.get(entity)
        if held is not None:
            held.append((t_ns, values))
            del held[:-2]
            for curve in self._minus_of.get(entity, ()):
                self._resolve(curve)
        curves = self._bound.get(entity)
        if curves is None:
            curves = self._bound[entity] = self._bind(entity)
        for curve in curves:
            s = curve.series
            if s.index >= len(values):
                continue
            if s.minus:
                curve.pending.append((t_ns, values[s.index]))
                self._resolve(curve)
            else:
                curve.times.append(t_ns)
                curve.values.append(curve.reducer.row(s.scale * values[s.index]))

    def _resolve(self, curve: _Curve) -> None:
        """Draw the pending rows of a difference that ``minus`` has reached."""
        held = self._held[curve.series.minus]
        if not held or not curve.pending:
            return
        s = curve.series
        t_new = held[-1][0]
        keep = []
        for t, v in curve.pending:
            if t > t_new:
                keep.append((t, v))
                continue
            if len(held) == 2 and held[0][0] < t_new:
                (t0, a), (t1, b) = held
                w = (t - t0) / (t1 - t0)
                ref = (1 - w) * a[s.minus_index] + w * b[s.minus_index]
            else:
                ref = held[-1][1][s.minus_index]
            curve.times.append(t)
            curve.values.append(curve.reducer.row(s.scale * (v - ref)))
        curve.pending = keep

    def send(self, rec: Any, index: Callable[[list[int]], list[Any]]) -> None:
        """Send the curves' new rows, their static description, and the levels
        over the instants seen so far."""
        import rerun as rr

        for curve in self._curves:
            if not curve.static_sent:
                run, role = self.run, curve.series.color
                name = curve.label if run is None else f"{run.label}: {curve.label}"
                color = COLORS[role] if run is None else run.curve_color(role)
                source = curve.source if run is None else run.path(curve.source)
                rec.log(curve.path, rr.SeriesLines(names=[name], colors=[color], widths=[1.5]),
                        static=True)
                rec.log(curve.path, rr.AnyValues(unit=curve.panel.unit, source=source,
                                                 field=curve.series.field), static=True)
                curve.static_sent = True
            if curve.times:
                rec.send_columns(curve.path, indexes=index(curve.times),
                                 columns=rr.Scalars.columns(scalars=np.asarray(curve.values)))
                self.rows[curve.path] += len(curve.times)
                curve.times.clear()
                curve.values.clear()
        if self._first_ns is None:
            return
        for path, panel in self._panels.items():
            for level in panel.levels:
                self._send_level(rec, index, f"{path}/{_slug(level.label)}", level, panel)

    def _send_level(self, rec: Any, index: Callable, path: str, level: Level,
                    panel: Panel) -> None:
        import rerun as rr

        first, last = self._first_ns or 0, self._last_ns
        steps = [(max(to_ns(t), first), v) for t, v in zip(level.times_s, level.values)]
        times, values = [], []
        for k, (t, v) in enumerate(steps):
            end = steps[k + 1][0] if k + 1 < len(steps) else last
            if t > last:
                break
            # both ends of each step, so that the line is a staircase
            times += [t, max(t, min(end, last))]
            values += [v, v]
        if not times:
            return
        if path not in self._levels_sent:       # static: once (it is redrawn, they are not)
            rec.log(path, rr.SeriesLines(names=[level.label], colors=[COLORS[level.color]],
                                         widths=[1.0]), static=True)
            rec.log(path, rr.AnyValues(unit=panel.unit, source="level", field=""), static=True)
            self._levels_sent.add(path)
        rec.send_columns(path, indexes=index(times),
                         columns=rr.Scalars.columns(scalars=np.asarray(values, float)))
