"""The default blueprint: the arena (if the setup has one) and the event log
on the left, a tab per question on the right, each tab a grid of panels that
plot only the curves a :class:`~netsim.views.panels.Layout` names (never a
raw entity, so no bookkeeping series and no mix of units), legends hidden so
that none covers a curve (each title names its curves).

Built from the layout alone, not from the data seen, so that ``replay``,
``--live`` and ``--live-rrd`` send the same blueprint.
"""
from __future__ import annotations

from typing import Any

from .panels import Layout, panel_path


def blueprint(layout: Layout, arena: bool) -> Any:
    """The blueprint of ``layout``, with the 2-D arena when ``arena``."""
    import rerun.blueprint as rrb

    tabs = []
    for tab in layout.tabs:
        views = [rrb.TimeSeriesView(origin=panel_path(tab, p), name=p.title,
                                    plot_legend=rrb.PlotLegend(visible=False))
                 for p in tab.panels]
        grid = rrb.Grid(*views, grid_columns=tab.columns, name=tab.name)
        tabs.append(grid)
    events = rrb.TextLogView(origin="/events", name="events: misses, drops, failed QPs")
    right = rrb.Tabs(*tabs, name="quantities") if tabs else events
    if arena:
        left = rrb.Vertical(rrb.Spatial2DView(origin="/arena", name="arena (mm)"), events,
                            row_shares=[4, 1])
        root = rrb.Horizontal(left, right, column_shares=[2, 3])
    else:
        root = rrb.Horizontal(right, events, column_shares=[3, 1]) if tabs else events
    return rrb.Blueprint(root, collapse_panels=True)
