"""Views of a run (the layer above logs): Rerun.

Owns: the conversion of log messages to Rerun columns (:mod:`.converter`),
the panels a setup contributes (:mod:`.panels`), their curves
(:mod:`.derived`), the default blueprint by quantity (:mod:`.blueprint`),
the replay of an MCAP log (:mod:`.replay`), the live stream of a running
simulation (:mod:`.live`), and several runs in one recording, each under its
own name (:mod:`.prefix`, :mod:`.overlay`: the sweep view). ``rerun-sdk``
(the ``[viewer]`` extra) is imported only when something is sent.
May import: ``netsim.core``, ``netsim.logs`` and ``netsim.errors``.
"""
from .converter import ARENA_ATTACHMENT, RerunConverter
from .live import LiveView
from .overlay import overlay_to_rrd
from .panels import PANELS_ATTACHMENT, Layout, Level, Panel, Series, Tab
from .prefix import RUN_COLORS, PrefixedRecording, RunTag, path_part
from .replay import mcap_to_rrd, series_of, wall_clock_rows

__all__ = [name for name in dir() if not name.startswith("_")]
