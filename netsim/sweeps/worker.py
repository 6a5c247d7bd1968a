"""The function every executor runs, once per run: :func:`execute` (see
:mod:`netsim.sweeps.executor` for its contract). Pickled by reference
(``netsim.sweeps.worker.execute``) by the Dask executor, preloaded by the
local pool's fork server."""
from __future__ import annotations

import os
import shutil
import tempfile
import threading
import time
import traceback
from pathlib import Path
from typing import Any

from ..errors import SetupError
from ..experiments import ExperimentError
from .executor import Result, now_iso, worker_id
from .plugins import import_plugin


def execute(task: dict[str, Any]) -> Result:
    """Run one task and return its result; never raises (except on a
    ``KeyboardInterrupt`` in an in-process sweep).

    ``task``: ``run_id``, ``experiment`` (absolute path), ``overrides`` (a list
    of [path parts, value]), ``seed``, ``imports``, ``log_dir`` (keep the run's
    MCAP and metrics there) or None (run without a log, in a scratch folder),
    ``watchdog_s`` (on Dask: end the worker process if the run takes longer).
    """
    from ..experiments.runner import run_experiment    # the heavy part: when a run starts

    t0 = time.perf_counter()
    result: Result = {"run_id": task["run_id"], "status": "failed", "error": None,
                      "metrics": None, "worker": worker_id(), "started_unix_s": time.time()}
    watchdog = None
    if task.get("watchdog_s"):
        # a hung run must not hold a Dask worker forever: the process ends, the
        # scheduler sees a lost worker, as it would after a crash
        watchdog = threading.Timer(task["watchdog_s"], os._exit, args=(124,))
        watchdog.daemon = True
        watchdog.start()
    scratch = None
    try:
        for entry in task.get("imports", ()):
            import_plugin(entry)
        overrides = {tuple(loc): value for loc, value in task["overrides"]}
        keep = task.get("log_dir") is not None
        overrides[("outputs", "mcap")] = keep
        overrides[("outputs", "figures")] = False
        if keep:
            out = Path(task["log_dir"])
        else:
            out = Path(scratch := tempfile.mkdtemp(prefix="netsim-run-"))
        # the run's own folder: a retried run (its worker died) replaces what it left
        metrics = run_experiment(task["experiment"], out, seed=task["seed"],
                                 overrides=overrides, progress=False, force=True)
        if metrics.get("run", {}).get("interrupted"):
            raise KeyboardInterrupt
        result.update(status="ok", metrics=metrics)
    except (ExperimentError, SetupError) as exc:
        result["error"] = f"{type(exc).__name__}: {exc}"
    except KeyboardInterrupt:
        raise
    except Exception as exc:   # noqa: BLE001 - a run's bug is a failed run, not a dead sweep
        result["error"] = f"{type(exc).__name__}: {exc}"
        result["traceback"] = traceback.format_exc(limit=-8)
    finally:
        if watchdog is not None:
            watchdog.cancel()
        if scratch is not None:
            shutil.rmtree(scratch, ignore_errors=True)
    result["wall_s"] = time.perf_counter() - t0
    result["finished_at"] = now_iso()
    return result
