"""Streaming a running simulation to Rerun (``netsim run --live``)."""
from __future__ import annotations

import time
from pathlib import Path
from typing import Any, Callable

from ..core.kernel import Phase, Simulation
from ..core.trace import TraceRecord
from .converter import ROUTINE_TASK_KINDS, RerunConverter
from .panels import Layout


class LiveView:
    """Stream a running simulation to a Rerun viewer.

    Trace records are buffered (the view is the trace's batched listener:
    it gets them in the trace's drains, and drains before each send) and
    converted and sent at most every ``period_wall_s`` of wall time (checked
    every ``check_period_s`` of simulated time), so the viewer's cost stays a
    small share of the run.

    Parameters
    ----------
    sim : Simulation
    topic_for : callable(record) -> str
        The log's topic naming, so live and replayed views have the same entities.
    arena : dict, optional
        The arena description (see :class:`RerunConverter`).
    layout : Layout, optional
        The setup's panels (see :mod:`netsim.views.panels`).
    url : str, optional
        A running viewer or proxy (``rerun+http://127.0.0.1:9876/proxy``);
        None spawns a viewer.
    rrd : path, optional
        Also save the stream to this file.
    """

    def __init__(self, sim: Simulation, topic_for: Callable[[TraceRecord], str],
                 arena: dict[str, Any] | None = None, url: str | None = None,
                 rrd: str | Path | None = None, period_wall_s: float = 0.5,
                 check_period_s: float = 0.1, application_id: str = "netsim",
                 layout: Layout | None = None) -> None:
        import rerun as rr

        self.rec = rr.RecordingStream(application_id)
        sinks = []
        if url is not None:
            sinks.append(rr.GrpcSink(url))
        if rrd is not None:
            sinks.append(rr.FileSink(str(rrd)))
        if sinks:
            self.rec.set_sinks(*sinks)
        else:
            self.rec.spawn()
        self.converter = RerunConverter(arena, layout)
        self.period_wall_s = period_wall_s
        self.wall_s = 0.0        # wall time spent converting and sending
        self._pending: list[TraceRecord] = []
        self._topic_for = topic_for
        self._last = time.perf_counter()
        self._blueprint_sent = False
        self._trace = sim.trace
        sim.trace.subscribe(self._pending.extend, batched=True)
        sim.every(check_period_s, Phase.MONITOR, self._check, offset_s=check_period_s)

    def _check(self, k: int) -> None:
        if time.perf_counter() - self._last >= self.period_wall_s:
            self.send()

    def send(self, final: bool = False) -> None:
        """Convert and send what is buffered."""
        t0 = time.perf_counter()
        self._trace.drain()         # the records made since the last drain
        records, self._pending[:] = list(self._pending), []
        topic_for, conv = self._topic_for, self.converter
        for r in records:
            # task releases and completions are many and plot as job counters;
            # live, only their events (misses, overruns) are worth the time
            if r.kind in ROUTINE_TASK_KINDS:
                continue
            conv.add(topic_for(r), r.time_ns, {"kind": r.kind, **r.data})
        conv.send(self.rec, final=final)
        if not self._blueprint_sent:
            self.rec.send_blueprint(conv.blueprint())
            self._blueprint_sent = True
        self._last = time.perf_counter()
        self.wall_s += self._last - t0

    def close(self) -> None:
        """Send the rest and flush the stream."""
        self.send(final=True)
        self.rec.flush()
        self.rec.disconnect()
