"""The quantities a view plots, organised by question: tabs of panels, each
panel one unit, each curve a :class:`Series` read off one column of one log
entity, or a :class:`Level` (a limit, a goal, a band edge).

This is the hook through which a setup plug-in contributes its quantities
(position against goal, force against its limit, ...) without netsim knowing
them: the plug-in attaches a :class:`Layout` to its log as
:data:`PANELS_ATTACHMENT` (JSON, :meth:`Layout.to_json`), beside the arena,
and the converter derives one plotted entity per curve under ``/plots``.
netsim adds its own generic tab (:func:`network_tab`: delays, measurement
ages, packet counts per link), built from entity patterns, so that a setup
with no panels of its own still gets a view by quantity.

Bookkeeping fields (sequence numbers, send and arrival times, the instant a
plan's state describes) stay logged under their raw entity, inspectable in
the viewer's streams, and a :class:`Series` refuses to plot one
(:data:`BOOKKEEPING_FIELDS`) except to count its rows.
"""
from __future__ import annotations

import fnmatch
import json
from abc import ABC, abstractmethod
from dataclasses import asdict, dataclass, field, replace

from ..core.registry import Registry
from ..errors import ConfigurationError

#: Attachment holding a setup's :class:`Layout` (JSON).
PANELS_ATTACHMENT = "rerun_panels.json"

#: Fields that say when or in which order, not what: logged, never plotted.
BOOKKEEPING_FIELDS = frozenset({"seq", "sent_s", "newest_sent_s", "state_time_s", "arrival_s",
                                "sample_s", "release_s", "start_s", "finish_s"})

#: Colours by role, so that every panel reads the same way (RGB).
COLORS = {"first": (31, 119, 180), "second": (255, 127, 14), "third": (44, 160, 44),
          "fourth": (148, 103, 189), "goal": (110, 110, 110), "band": (170, 170, 170),
          "limit": (214, 39, 40), "mean": (0, 0, 0)}


class Reducer(ABC):
    """What a :class:`Series` draws of its source's rows.

    Contract:

    1. :meth:`row` takes one row's value (already scaled) and returns the
       value to draw at that row's time;
    2. a reducer keeps its own state: one instance per plotted entity.
    """

    @abstractmethod
    def row(self, value: float) -> float:
        """The value drawn for this row."""


reducer_registry: Registry[Reducer] = Registry("series reducer", Reducer)


@reducer_registry.register("value")
class Value(Reducer):
    """The value itself."""

    def row(self, value: float) -> float:
        return value


@reducer_registry.register("count")
class Count(Reducer):
    """How many rows so far (packets sent, delivered)."""

    def __init__(self) -> None:
        self.n = 0

    def row(self, value: float) -> float:
        self.n += 1
        return float(self.n)


@reducer_registry.register("mean")
class RunningMean(Reducer):
    """The mean of the values so far (a delay's mean beside its series)."""

    def __init__(self) -> None:
        self.n, self.total = 0, 0.0

    def row(self, value: float) -> float:
        self.n += 1
        self.total += value
        return self.total / self.n


@dataclass(frozen=True)
class Series:
    """One curve: column ``index`` of the entity ``source`` (a raw entity
    path ``topic/kind/field``, or a pattern with ``*``), times ``scale``.

    With ``minus`` (an entity) and ``minus_index``, the curve is
    ``scale * (source - minus)`` at the source's times, ``minus`` linearly
    interpolated between its rows (a true state sampled on its own grid
    against a nominal state at the control instants). ``label`` may hold
    ``{}``, replaced by the part of the path that ``*`` matched.
    """

    label: str
    source: str
    index: int = 0
    scale: float = 1.0
    minus: str | None = None
    minus_index: int = 0
    reduce: str = "value"
    color: str = "first"

    def __post_init__(self) -> None:
        reducer_registry.get(self.reduce)
        if self.color not in COLORS:
            raise ConfigurationError(f"series {self.label!r}: unknown colour {self.color!r}")
        if self.reduce != "count" and self.field in BOOKKEEPING_FIELDS:
            raise ConfigurationError(f"series {self.label!r}: {self.source} is bookkeeping; "
                                     "it can be counted, not plotted")

    @property
    def field(self) -> str:
        """The log field the curve reads."""
        return self.source.rsplit("/", 1)[-1]

    def match(self, entity: str) -> str | None:
        """The label for a raw entity this series reads, or None."""
        if "*" not in self.source:
            return self.label if entity == self.source else None
        if not fnmatch.fnmatchcase(entity, self.source):
            return None
        head, _, tail = self.source.partition("*")
        return self.label.replace("{}", entity[len(head):len(entity) - len(tail)])


@dataclass(frozen=True)
class Level:
    """A piecewise-constant line: ``values[k]`` from ``times_s[k]`` on (a
    limit has one time, 0; a goal path one per waypoint)."""

    label: str
    times_s: tuple[float, ...]
    values: tuple[float, ...]
    color: str = "limit"

    def __post_init__(self) -> None:
        if len(self.times_s) != len(self.values) or not self.times_s:
            raise ConfigurationError(f"level {self.label!r}: as many times as values, one or more")


@dataclass(frozen=True)
class Panel:
    """One plot: a title that names its curves and its ``unit``."""

    key: str
    title: str
    unit: str
    series: tuple[Series, ...] = ()
    levels: tuple[Level, ...] = ()

    def __post_init__(self) -> None:
        if f"({self.unit})" not in self.title:
            raise ConfigurationError(f"panel {self.key!r}: its title {self.title!r} must say "
                                     f"its unit ({self.unit})")


@dataclass(frozen=True)
class Tab:
    """Panels answering one question, ``columns`` of them a row."""

    key: str
    name: str
    panels: tuple[Panel, ...]
    columns: int = 1


@dataclass(frozen=True)
class Layout:
    """A view's tabs; :meth:`to_json` / :meth:`from_json` for the attachment."""

    tabs: tuple[Tab, ...] = field(default_factory=tuple)

    def to_json(self) -> str:
        return json.dumps(asdict(self))

    @classmethod
    def from_json(cls, text: str | bytes) -> "Layout":
        data = json.loads(text)
        return cls(tuple(Tab(t["key"], t["name"], tuple(
            Panel(p["key"], p["title"], p["unit"], tuple(Series(**s) for s in p["series"]),
                  tuple(Level(lv["label"], tuple(lv["times_s"]), tuple(lv["values"]), lv["color"])
                        for lv in p["levels"]))
            for p in t["panels"]), t["columns"]) for t in data["tabs"]))

    def with_tabs(self, *tabs: Tab) -> "Layout":
        """This layout with ``tabs`` after its own."""
        return Layout(self.tabs + tabs)

    def union(self, other: "Layout") -> "Layout":
        """This layout and the tabs and panels of ``other`` it lacks, matched
        by key: the layout of several runs in one view (the sweep view),
        whose setups may differ (only a tube controller has the tube tab).
        A panel both have keeps its place; where the titles differ word for
        word (two tubes, ``tube ±40 (mm)`` and ``tube ±122 (mm)``) the title
        gives both words (``tube ±40|±122 (mm)``), else this layout's.

        Raises
        ------
        ConfigurationError
            A panel has another unit in ``other``: its curves would share an axis.
        """
        tabs = {t.key: t for t in self.tabs}
        for tab in other.tabs:
            mine = tabs.get(tab.key)
            if mine is None:
                tabs[tab.key] = tab
                continue
            panels = {p.key: p for p in mine.panels}
            for panel in tab.panels:
                have = panels.get(panel.key)
                if have is None:
                    panels[panel.key] = panel
                elif have.unit != panel.unit:
                    raise ConfigurationError(
                        f"panel {tab.key}/{panel.key} is in {have.unit} in one run and in "
                        f"{panel.unit} in another: they cannot share a panel")
                elif have.title != panel.title:
                    panels[panel.key] = replace(have, title=_both(have.title, panel.title))
            tabs[tab.key] = replace(mine, panels=tuple(panels.values()))
        return Layout(tuple(tabs.values()))

    def paths(self) -> dict[str, Panel]:
        """Each panel by the entity path its curves are drawn under."""
        return {panel_path(t, p): p for t in self.tabs for p in t.panels}


def _both(title: str, other: str) -> str:
    """``title`` with the words in which ``other`` differs added (``a|b``);
    ``title`` itself if they do not have as many words."""
    words, others = title.split(" "), other.split(" ")
    if len(words) != len(others):
        return title
    return " ".join(w if o in w.split("|") else f"{w}|{o}" for w, o in zip(words, others))


def panel_path(tab: Tab, panel: Panel) -> str:
    """The entity under which ``panel``'s curves go."""
    return f"/plots/{tab.key}/{panel.key}"


def network_tab() -> Tab:
    """netsim's own quantities, whatever the setup: network delay per link
    with its running mean, measurement age per receiver, packets per link."""
    delay = Panel("delay", "network delay per link, with its running mean (ms)", "ms", (
        Series("{} delay", "/net/*/packets/delivered/delay_s", scale=1e3),
        Series("{} mean", "/net/*/packets/delivered/delay_s", scale=1e3, reduce="mean",
               color="mean")))
    age = Panel("age", "age of the newest measurement at each receiver (ms)", "ms", (
        Series("{} age", "/*/meas/age_s", scale=1e3, color="second"),))
    packets = Panel("packets", "packets per link: sent, delivered, dropped (count)", "count", (
        Series("{} sent", "/net/*/packets/sent/seq", reduce="count"),
        Series("{} delivered", "/net/*/packets/delivered/seq", reduce="count", color="third"),
        Series("{} dropped", "/net/*/packets/dropped/seq", reduce="count", color="limit")))
    return Tab("network", "network (ms, count)", (delay, age, packets))
