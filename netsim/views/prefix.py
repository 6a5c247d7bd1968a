"""Several runs in one recording (the sweep view, ``netsim report --rrd``):
where each run's entities go, and its colour.

A :class:`RunTag` names a run (``dpc/seed17``) and moves every entity the
converter sends (:class:`PrefixedRecording`) so that runs overlay instead of
overwriting each other, while the default blueprint
(:func:`netsim.views.blueprint.blueprint`) is used unchanged:

- a plotted curve ``/plots/<tab>/<panel>/<curve>`` goes to
  ``/plots/<tab>/<panel>/<run>/<curve>``: still under its panel's origin, so
  the same quantity of every run sits in the same panel;
- the arena ``/arena/...``, the events ``/events`` and the limits
  ``/limits/...`` go to ``/arena/<run>/...``, ``/events/<run>`` and
  ``/limits/<run>/...``: the arena view shows every run's bodies and paths;
- every raw series ``/robot1/state/x`` goes to ``/runs/<run>/robot1/state/x``.
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from typing import Any

from ..errors import ConfigurationError

#: Run colours, in order (matplotlib's tab10 without its red and grey, which
#: mean limits and goals in every panel).
RUN_COLORS: tuple[tuple[int, int, int], ...] = (
    (31, 119, 180), (255, 127, 14), (44, 160, 44), (148, 103, 189), (140, 86, 75),
    (227, 119, 194), (188, 189, 34), (23, 190, 207))
#: Top-level entities that keep their place, the run inserted below them.
SHARED_ROOTS = ("arena", "events", "limits")
#: How far a run's other curves are lightened toward white (its first one in
#: full colour): runs are told apart by hue, a run's curves by shade.
LIGHTER = 0.5
_PART = re.compile(r"[A-Za-z0-9_.\-]+")


def path_part(text: str) -> str:
    """``text`` as one entity path part (anything but letters, digits, ``_``,
    ``.`` and ``-`` becomes ``_``)."""
    return re.sub(r"[^A-Za-z0-9_.\-]+", "_", text).strip("_") or "_"


@dataclass(frozen=True)
class RunTag:
    """One run of an overlay: ``name``, the entity path parts its entities go
    under (``dpc/seed17``), and its ``color`` (RGB)."""

    name: str
    color: tuple[int, int, int] = RUN_COLORS[0]

    def __post_init__(self) -> None:
        parts = self.name.split("/")
        if not all(_PART.fullmatch(p) for p in parts):
            raise ConfigurationError(f"run name {self.name!r}: parts of letters, digits, "
                                     "'_', '.' and '-', separated by '/'")

    @classmethod
    def nth(cls, name: str, k: int) -> "RunTag":
        """The ``k``-th run of an overlay, with the ``k``-th colour of :data:`RUN_COLORS`."""
        return cls(name, RUN_COLORS[k % len(RUN_COLORS)])

    @property
    def label(self) -> str:
        """How a curve's name starts (``dpc seed17``)."""
        return self.name.replace("/", " ")

    def path(self, entity: str) -> str:
        """Where ``entity`` (as a single run's view sends it) goes for this run."""
        parts = entity.strip("/").split("/")
        if parts[0] == "plots" and len(parts) > 3:    # /plots/<tab>/<panel>/<curve>
            return "/" + "/".join(parts[:3] + [self.name] + parts[3:])
        if parts[0] in SHARED_ROOTS:
            return "/" + "/".join(parts[:1] + [self.name] + parts[1:])
        return f"/runs/{self.name}/" + "/".join(parts)

    def curve_color(self, role: str) -> tuple[int, int, int]:
        """A curve's colour: the run's for a panel's first curve (role
        ``first``), lighter for the others."""
        if role == "first":
            return self.color
        r, g, b = (round(c + LIGHTER * (255 - c)) for c in self.color)
        return (r, g, b)


class PrefixedRecording:
    """A recording stream seen through a :class:`RunTag`: every entity a
    converter logs or sends goes to :meth:`RunTag.path` of it."""

    def __init__(self, rec: Any, tag: RunTag) -> None:
        self.rec, self.tag = rec, tag

    def send_columns(self, entity: str, **kwargs: Any) -> None:
        self.rec.send_columns(self.tag.path(entity), **kwargs)

    def log(self, entity: str, *args: Any, **kwargs: Any) -> None:
        self.rec.log(self.tag.path(entity), *args, **kwargs)
