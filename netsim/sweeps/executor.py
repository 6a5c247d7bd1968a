"""What every executor of a sweep's runs (in this process, a local worker
pool, a Dask cluster) has in common: the result it hands back, the callback
that receives it, the error of a pool that cannot run anything.

Every executor runs the same function, :func:`netsim.sweeps.worker.execute`,
on a *task* (a plain dict: the run's id, experiment file, overrides and seed)
and hands each result (a plain dict: status, error, metrics, timings) to a
callback in the parent, which alone writes the journal. A run never raises
out of ``execute``: an invalid experiment, a setup that cannot be built or an
exception in the simulation becomes a ``failed`` result. Those are
deterministic (the same seed fails the same way), so they are not retried.
What is retried is the loss of a worker (a crash, ``os._exit``, the OOM
killer, a timeout): that run alone is charged an attempt and started again,
up to ``retries`` times, then recorded as failed with the reason.
"""
from __future__ import annotations

import os
import socket
from datetime import datetime, timezone
from typing import Any, Callable, Iterable, Protocol

from ..errors import EXIT_CANNOT_RUN, SweepError

Result = dict[str, Any]
OnResult = Callable[[Result], None]


class PoolError(SweepError):
    """The worker processes cannot run anything (they die as they start, or
    the cluster cannot be reached): the sweep cannot be carried out."""

    exit_status = EXIT_CANNOT_RUN


class Executor(Protocol):
    """Runs tasks and hands each result to ``on_result`` as it finishes."""

    name: str     # recorded in the manifest's sessions (``local:8``, ``dask:tcp://...``)

    def run(self, tasks: Iterable[dict], on_result: OnResult) -> None:
        """Run every task; call ``on_result`` in this process for each, once."""


def worker_id() -> str:
    """``host:pid`` of this process."""
    return f"{socket.gethostname()}:{os.getpid()}"


def now_iso() -> str:
    """The current UTC time, ISO 8601 to the millisecond."""
    return datetime.now(timezone.utc).isoformat(timespec="milliseconds")


def failed(task: dict[str, Any], reason: str, attempts: int) -> Result:
    """The result of a run whose worker was lost ``attempts`` times."""
    return {"run_id": task["run_id"], "status": "failed", "error": reason, "metrics": None,
            "worker": None, "wall_s": None, "finished_at": now_iso(), "attempts": attempts}
