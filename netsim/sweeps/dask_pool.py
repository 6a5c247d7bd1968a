"""The executor of a Dask distributed cluster (``--scheduler tcp://HOST:PORT``);
Dask itself replaces lost workers (see :class:`DaskPool`)."""
from __future__ import annotations

import os
from typing import Any, Iterable

from .executor import OnResult, PoolError, failed
from .worker import execute


class DaskPool:
    """The same tasks on a Dask distributed cluster (``--scheduler
    tcp://HOST:PORT``). Results are journalled by this process as they
    complete. A run whose worker dies is rescheduled by the Dask scheduler
    itself (``distributed.scheduler.allowed-failures`` times, 3 by default),
    then arrives here as ``KilledWorker`` and is recorded failed. With
    ``timeout_s`` a worker ends its process when a run overruns (a watchdog
    thread), which the scheduler treats like a crash. Workers should run
    with one thread each and ``OMP_NUM_THREADS=1``; with ``imports`` files or
    ``--keep-logs`` they need the same file system as this process."""

    def __init__(self, address: Any, timeout_s: float | None = None) -> None:
        try:
            from distributed import Client
        except ImportError:    # pragma: no cover - the extra is installed for tests
            raise PoolError("--scheduler needs Dask: pip install 'netsim[dask]'") from None
        self._own = not isinstance(address, Client)
        try:
            self.client = Client(address, timeout=30) if self._own else address
        except (OSError, TimeoutError, ValueError) as exc:
            raise PoolError(f"cannot connect to the Dask scheduler {address}: "
                            f"{type(exc).__name__}: {exc}") from None
        self.timeout_s = timeout_s
        self.name = f"dask:{getattr(self.client.scheduler, 'address', address)}"

    def run(self, tasks: Iterable[dict], on_result: OnResult) -> None:
        """Submit every task, then hand each result over as it completes."""
        import dask
        from distributed import as_completed

        allowed = int(dask.config.get("distributed.scheduler.allowed-failures", 3))
        token = os.urandom(4).hex()
        futures = {}
        for task in tasks:
            if self.timeout_s is not None:
                task = {**task, "watchdog_s": self.timeout_s}
            fut = self.client.submit(execute, task, pure=False,
                                     key=f"netsim-run-{task['run_id']}-{token}")
            futures[fut] = task
        try:
            for fut in as_completed(futures):
                task = futures[fut]
                try:
                    result = fut.result()
                except Exception as exc:   # noqa: BLE001 - KilledWorker, a lost connection
                    name = type(exc).__name__
                    reason = (f"worker died ({name}: the scheduler gave up after "
                              f"{allowed + 1} attempts)") if name == "KilledWorker" else \
                        f"dask: {name}: {exc}"
                    on_result(failed(task, reason, allowed + 1 if name == "KilledWorker" else 1))
                    continue
                fut.release()     # let the scheduler forget it (no recompute if a worker dies)
                result["attempts"] = 1
                on_result(result)
        finally:
            self.client.cancel(list(futures))
            if self._own:
                self.client.close()
