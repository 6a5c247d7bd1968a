"""Logs of a run (the layer above the building blocks): MCAP files.

Owns: the topics records go to, the MCAP writer (streaming, chunked by
simulated time) and the reader (also of a log whose writer was killed).
May import: ``netsim.core`` and ``netsim.errors``.
"""
from .reader import read_attachments, read_log, read_metadata
from .topics import aliased_topics, default_topic
from .writer import McapLogger

__all__ = [name for name in dir() if not name.startswith("_")]
