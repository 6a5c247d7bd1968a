"""Logs of a run (the layer above the building blocks): MCAP files.

Owns: the topics records go to, the MCAP writer (streaming, chunked by
simulated time), the reader (also of a log whose writer was killed) with the
check that a file is a netsim log, and the recovery of a killed run's log
into a complete MCAP file.
May import: ``netsim.core`` and ``netsim.errors``.
"""
from .reader import LogInfo, check_log, read_attachments, read_log, read_metadata, records
from .recovery import Recovered, recover_log, recovered_path
from .topics import aliased_topics, default_topic
from .writer import McapLogger, wall_clock_file

__all__ = [name for name in dir() if not name.startswith("_")]
