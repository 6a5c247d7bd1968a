"""MCAP logs of a run: every trace record (and any extra series) as a JSON
message with a JSON-schema schema, zstd-compressed chunks, log time =
simulated time in ns, topics named like Rerun entity paths.

A chunk is finished every ``flush_period_s`` of simulated time, so a run
that is killed keeps everything up to its last flush;
:func:`netsim.logs.reader.read_log` reads such a file with a non-seeking
reader.
"""
from __future__ import annotations

import json
from time import perf_counter
from pathlib import Path
from typing import Any, Callable

import numpy as np
import orjson

from ..core.kernel import Phase, Simulation
from ..core.trace import TraceRecord
from ..errors import ConfigurationError
from .mcapfile import ChunkWriter
from .reader import NETSIM_LIBRARY
from .topics import JOB_KINDS, PACKET_KINDS, TASK_KINDS, default_topic

#: The task-log fields of a ``finish`` record that the job message carries.
_JOB_LOGS = ("release_latency_s", "start_latency_s", "exec_s")


def wall_clock_file(log: str | Path) -> Path:
    """The side file of a log's wall-clock fields: ``run.mcap`` ->
    ``run.wallclock.jsonl``."""
    return Path(log).with_suffix(".wallclock.jsonl")


def _json_default(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        return value.item()
    raise TypeError(f"cannot log a {type(value).__name__}")


def _schema(name: str) -> bytes:
    return json.dumps({"title": name, "type": "object",
                       "properties": {"t_s": {"type": "number"}, "kind": {"type": "string"}},
                       "required": ["t_s"], "additionalProperties": True},
                      sort_keys=True).encode()


class McapLogger:
    """Write ``sim``'s trace to an MCAP file as the run goes: the logger is
    the trace's batched listener (:meth:`~netsim.core.trace.Trace.subscribe`),
    so it gets the records in drains, at its flushes and whenever the trace
    drains, in the order they were made; every flush drains first, so a
    chunk holds every record made before it.

    Parameters
    ----------
    sim : Simulation
    path : str or Path
    metadata : dict of str -> str
        Stored as the MCAP metadata record ``run`` (seed, versions, revision, ...).
    attachments : dict of str -> bytes
        Files to attach (the resolved experiment file, say).
    flush_period_s : float
        Finish a chunk every this many simulated seconds.
    topic_for : callable(record) -> str
        Topic naming.
    wall_clock_fields : set of str
        Fields measured on the wall clock (a QP's ``solve_time_s``): they differ
        from run to run, so they go to the side file ``<log>.wallclock.jsonl``
        and the MCAP itself stays byte-identical for the same seed.
    task_events : "jobs" or "records"
        ``"jobs"`` (default) logs one ``job`` message per finished job on
        ``/tasks/<node>/<task>`` with its release, start and finish times,
        response time and preemptions (a third of the messages of one per
        event, the same timing); deadline misses and overruns stay events of
        their own. ``"records"`` logs every task record as it is.
    """

    def __init__(self, sim: Simulation, path: str | Path, metadata: dict[str, str] | None = None,
                 attachments: dict[str, bytes] | None = None, flush_period_s: float = 1.0,
                 topic_for: Callable[[TraceRecord], str] = default_topic,
                 wall_clock_fields: frozenset[str] = frozenset({"solve_time_s"}),
                 task_events: str = "jobs") -> None:
        if task_events not in ("jobs", "records"):
            raise ConfigurationError("task_events must be 'jobs' or 'records', "
                                     f"got {task_events!r}")
        self._jobs: dict[tuple[str, int], dict[str, Any]] | None = \
            {} if task_events == "jobs" else None
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._stream = self.path.open("wb")
        # the bytes of mcap's Writer(compression=ZSTD), faster (netsim/logs/mcapfile.py);
        # chunks end at flushes, not by size
        self._writer = ChunkWriter(self._stream)
        self._writer.start(profile="", library=NETSIM_LIBRARY)   # check_log looks for it
        self._channels: dict[str, int] = {}
        self._schemas: dict[str, int] = {}
        self._seq = 0
        self._topic_for = topic_for
        # (source, kind) -> (channel, topic), if the topic depends on nothing else
        self._routes: dict[tuple[str, str], tuple[int, str]] | None = \
            {} if getattr(topic_for, "by_source_and_kind", False) else None
        self._job_topics: dict[str, str] = {}   # source -> topic of its jobs (likewise)
        self._wall_fields = frozenset(wall_clock_fields)
        self._side = None
        self.messages = 0
        # wall time spent logging (the cost of the log): encoding the records,
        # finishing chunks (compression) and the summary
        self.wall_s = 0.0
        self.closed = False
        self._writer.add_metadata("run", {k: str(v) for k, v in (metadata or {}).items()})
        for name, data in (attachments or {}).items():
            self._writer.add_attachment(0, 0, name, "application/octet-stream", data)
        self._trace = sim.trace
        sim.trace.subscribe(self._on_records, batched=True)
        sim.every(flush_period_s, Phase.MONITOR, lambda k: self.flush(), offset_s=flush_period_s)

    def _channel(self, topic: str, schema_name: str) -> int:
        ch = self._channels.get(topic)
        if ch is None:
            sid = self._schemas.get(schema_name)
            if sid is None:
                sid = self._writer.register_schema(schema_name, "jsonschema", _schema(schema_name))
                self._schemas[schema_name] = sid
            ch = self._writer.register_channel(topic, "json", sid)
            self._channels[topic] = ch
        return ch

    def _on_records(self, records: list[TraceRecord]) -> None:
        """Log a drain's records, in order (the trace's batched listener: one
        call per drain, not per record)."""
        t0 = perf_counter()
        if self.closed:
            return
        jobs, routes, wall_fields = self._jobs, self._routes, self._wall_fields
        add_message, dumps, seq = self._writer.add_message, orjson.dumps, self._seq
        n = 0           # messages of records that are not a job's
        for record in records:
            time_s, kind, source, data = record
            if jobs is not None and kind in JOB_KINDS:
                self._seq = seq
                self._job_event(record)
                seq = self._seq
                continue
            if kind == "kill" and jobs is not None:
                # a killed job never finishes: forget it, and log the kill itself
                jobs.pop((source, data["job"]), None)
            route = routes.get((source, kind)) if routes is not None else None
            if route is None:
                topic = self._topic_for(record)
                schema = ("netsim.TaskEvent" if kind in TASK_KINDS else
                          "netsim.PacketEvent" if kind in PACKET_KINDS else f"netsim.{kind}")
                route = (self._channel(topic, schema), topic)
                if routes is not None:
                    routes[(source, kind)] = route
            if not wall_fields.isdisjoint(data):
                data = self._wall_clock(route[1], record)
            t = int(round(time_s * 1e9))   # to_ns
            add_message(route[0], t, dumps({"t_s": time_s, "kind": kind, **data},
                                           default=_json_default,
                                           option=orjson.OPT_SERIALIZE_NUMPY), t, seq)
            seq += 1
            n += 1
        self.messages += n
        self._seq = seq
        self.wall_s += perf_counter() - t0

    def _wall_clock(self, topic: str, record: TraceRecord) -> dict[str, Any]:
        """Write the record's wall-clock fields to the side file; the rest of its data."""
        data = record.data
        wall = {k: data[k] for k in self._wall_fields if k in data}
        if self._side is None:
            self._side = wall_clock_file(self.path).open("wb")
        # (orjson, as the log's messages: 0.3 us a row against json.dumps' 4.0 us)
        self._side.write(orjson.dumps(
            {"topic": topic, "t_ns": record.time_ns, **wall}, default=_json_default,
            option=orjson.OPT_SERIALIZE_NUMPY | orjson.OPT_APPEND_NEWLINE))
        return {k: v for k, v in data.items() if k not in wall}

    def _job_event(self, record: TraceRecord) -> None:
        """Collect a job's release, start, preemptions and resumptions; log the
        job when it finishes."""
        time_s, kind, source, data = record
        key = (source, data["job"])
        if kind == "release":
            topic = self._job_topics.get(source) if self._routes is not None else None
            if topic is None:
                topic = self._topic_for(record)
                if self._routes is not None:
                    self._job_topics[source] = topic
            self._jobs[key] = {"release_s": time_s, "start_s": None,
                               "preemptions": 0, "topic": topic}
            return
        job = self._jobs.get(key)
        if job is None:
            return
        if kind == "start":
            job["start_s"] = time_s
            if "cpu" in data:            # a node with several CPUs
                job["cpu"] = data["cpu"]
                job["migrations"] = 0
        elif kind == "preempt":
            job["preemptions"] += 1
        elif kind == "migrate":
            job["migrations"] += 1
        elif kind == "finish":
            del self._jobs[key]
            self._write(job.pop("topic"), time_s, {
                "t_s": time_s, "kind": "job", "job": key[1], **job,
                "finish_s": time_s, "response_s": data["response_s"],
                # TrueTime's task logs (release and start latency, execution time)
                **{k: data[k] for k in _JOB_LOGS if k in data}},
                "netsim.Job")

    def write(self, topic: str, time_s: float, payload: dict[str, Any],
              schema: str = "netsim.Series") -> None:
        """Log one message on ``topic`` at simulated time ``time_s``, after
        the trace's records made before it (a drain first: they reach the
        logger in drains)."""
        self._trace.drain()
        self._write(topic, time_s, payload, schema)

    def _write(self, topic: str, time_s: float, payload: dict[str, Any], schema: str) -> None:
        if self.closed:
            return
        t = int(round(time_s * 1e9))   # to_ns
        self._writer.add_message(self._channel(topic, schema), t, orjson.dumps(
            payload, default=_json_default, option=orjson.OPT_SERIALIZE_NUMPY), t, self._seq)
        self._seq += 1
        self.messages += 1

    def flush(self) -> None:
        """Log the trace's records made so far (a drain), then finish the
        current chunk and write it out."""
        if not self.closed:
            self._trace.drain()
            t0 = perf_counter()
            self._writer.flush()
            if self._side is not None:
                self._side.flush()
            self.wall_s += perf_counter() - t0

    def close(self) -> None:
        """Log the trace's records made so far, then write the summary and
        close the file (safe to call twice)."""
        if not self.closed:
            self._trace.drain()
            t0 = perf_counter()
            self._writer.finish()
            self._stream.close()
            if self._side is not None:
                self._side.close()
            self.closed = True
            self.wall_s += perf_counter() - t0
