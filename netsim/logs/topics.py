"""Log topics: which MCAP topic a trace record goes to (named like Rerun
entity paths), and the groups of record kinds the writer and views share."""
from __future__ import annotations

from typing import Callable

from ..core.trace import TraceRecord

TASK_KINDS = {"release", "start", "finish", "preempt", "resume", "deadline_miss", "overrun",
              "block", "wake", "kill", "wcet_overrun", "migrate"}
# folded into ``job`` messages
JOB_KINDS = {"release", "start", "finish", "preempt", "resume", "migrate"}
PACKET_KINDS = {"sent", "tx_start", "tx_end", "delivered", "dropped"}


def default_topic(record: TraceRecord) -> str:
    """Topic of a trace record: ``/tasks/<node>/<task>`` for task events,
    ``/net/<name>/packets`` for packets, ``/<source>/<kind>`` otherwise
    (``/robot1/uwb/sample``, ``/ctrl1/controller/qp``, ...)."""
    if record.kind in TASK_KINDS:
        return f"/tasks/{record.source}"
    if record.kind in PACKET_KINDS:
        return f"/{record.source}/packets"
    return f"/{record.source}/{record.kind}"


#: The topic depends on the record's source and kind only (the logger caches it).
default_topic.by_source_and_kind = True  # type: ignore[attr-defined]


def aliased_topics(aliases: dict[str, str]) -> Callable[[TraceRecord], str]:
    """:func:`default_topic` with some sources renamed: a setup can name its
    topics after what they mean (``{"agent1/controller": "ctrl1"}`` puts the
    plans on ``/ctrl1/plan``) without renaming components, whose names key the
    random streams."""
    def topic(record: TraceRecord) -> str:
        alias = aliases.get(record.source)
        if alias is None or record.kind in TASK_KINDS:   # /tasks/<node>/<task> stays
            return default_topic(record)
        return default_topic(record._replace(source=alias))

    topic.by_source_and_kind = True  # type: ignore[attr-defined]
    return topic
