"""Where the runs of a sweep execute: in this process, in a pool of local
worker processes, or on a Dask distributed cluster.

Every executor runs the same function, :func:`execute`, on a *task* (a plain
dict: the run's id, experiment file, overrides and seed) and hands each
result (a plain dict: status, error, metrics, timings) to a callback in the
parent, which alone writes the journal. A run never raises out of
:func:`execute`: an invalid experiment, a setup that cannot be built or an
exception in the simulation becomes a ``failed`` result. Those are
deterministic (the same seed fails the same way), so they are not retried.
What is retried is the loss of a worker (a crash, ``os._exit``, the OOM
killer, a timeout): that run alone is charged an attempt and started again,
up to ``retries`` times, then recorded as failed with the reason.
"""
from __future__ import annotations

import importlib
import importlib.util
import os
import shutil
import signal
import socket
import sys
import tempfile
import threading
import time
import traceback
from collections import deque
from datetime import datetime, timezone
from hashlib import sha256
from pathlib import Path
from typing import Any, Callable, Iterable

#: Environment pinning every BLAS / OpenMP pool to one thread, set before the
#: workers start: one run per core, no oversubscription.
SINGLE_THREAD_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
                     "MKL_NUM_THREADS": "1", "BLIS_NUM_THREADS": "1",
                     "VECLIB_MAXIMUM_THREADS": "1", "NUMEXPR_NUM_THREADS": "1"}

Result = dict[str, Any]
OnResult = Callable[[Result], None]


class PoolError(RuntimeError):
    """The worker processes cannot run anything (they die as they start)."""


# -- plug-in modules a sweep names ----------------------------------------------------------
def import_plugin(entry: str) -> None:
    """Import a module named by a sweep's ``imports``: a dotted module name, or
    the absolute path of a ``.py`` file (imported once per process under a
    name derived from its path, so that its registrations happen once)."""
    if not entry.endswith(".py"):
        importlib.import_module(entry)
        return
    path = Path(entry)
    name = f"_netsim_plugin_{path.stem}_{sha256(str(path).encode()).hexdigest()[:10]}"
    if name in sys.modules:
        return
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise ImportError(f"cannot import {path}")
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except BaseException:
        del sys.modules[name]
        raise


def worker_id() -> str:
    return f"{socket.gethostname()}:{os.getpid()}"


def now_iso() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="milliseconds")


# -- the worker function --------------------------------------------------------------------
def execute(task: dict[str, Any]) -> Result:
    """Run one task and return its result; never raises (except on a
    ``KeyboardInterrupt`` in an in-process sweep).

    ``task``: ``run_id``, ``experiment`` (absolute path), ``overrides`` (a list
    of [path parts, value]), ``seed``, ``imports``, ``log_dir`` (keep the run's
    MCAP and metrics there) or None (run without a log, in a scratch folder),
    ``watchdog_s`` (on Dask: end the worker process if the run takes longer).
    """
    from ..experiments.issues import ExperimentError
    from ..experiments.runner import run_experiment
    from ..errors import SetupError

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
        metrics = run_experiment(task["experiment"], out, seed=task["seed"],
                                 overrides=overrides, progress=False)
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


def failed(task: dict[str, Any], reason: str, attempts: int) -> Result:
    """The result of a run whose worker was lost ``attempts`` times."""
    return {"run_id": task["run_id"], "status": "failed", "error": reason, "metrics": None,
            "worker": None, "wall_s": None, "finished_at": now_iso(), "attempts": attempts}


# -- executors ------------------------------------------------------------------------------
class InlinePool:
    """Runs the tasks one after the other in this process (``--workers 0``):
    for debugging; a crash of a run ends the sweep."""

    name = "inline"

    def run(self, tasks: Iterable[dict], on_result: OnResult) -> None:
        for task in tasks:
            result = execute(task)
            result["attempts"] = 1
            on_result(result)


class LocalPool:
    """Long-lived worker processes (``forkserver`` start), one run at a time
    each over a pipe. The parent knows which run each worker holds: when a
    worker dies (its pipe ends, its process exits) or overruns ``timeout_s``,
    that run alone is charged an attempt and the worker is replaced.

    ``preload``: modules the fork server imports once (netsim, the setup
    plug-ins), so that workers start warm.
    """

    def __init__(self, workers: int, retries: int = 1, timeout_s: float | None = None,
                 imports: Iterable[str] = (), preload: Iterable[str] = ()) -> None:
        import multiprocessing as mp

        if workers < 1:
            raise ValueError(f"workers must be >= 1, got {workers}")
        self.workers, self.retries, self.timeout_s = workers, retries, timeout_s
        self.imports = list(imports)
        self.name = f"local:{workers}"
        self.ctx = mp.get_context("forkserver")
        self.ctx.set_forkserver_preload(["netsim.sweeps.pool", "netsim.experiments.runner", *preload])

    def _spawn(self) -> "_Worker":
        parent, child = self.ctx.Pipe()
        proc = self.ctx.Process(target=_worker_main, args=(child, self.imports), daemon=True,
                                name="netsim-sweep-worker")
        proc.start()
        child.close()
        return _Worker(proc, parent)

    def run(self, tasks: Iterable[dict], on_result: OnResult) -> None:
        from multiprocessing.connection import wait

        pending = deque(tasks)
        attempts: dict[str, int] = {}
        workers: list[_Worker] = []
        startup_failures = 0

        def charge(task: dict, reason: str) -> None:
            if attempts[task["run_id"]] <= self.retries:
                pending.appendleft(task)
            else:
                on_result(failed(task, reason, attempts[task["run_id"]]))

        try:
            # the fork server (started with the first worker) and so every worker
            # inherit the pinned environment; this process keeps its own
            saved = {k: os.environ.get(k) for k in SINGLE_THREAD_ENV}
            os.environ.update(SINGLE_THREAD_ENV)
            try:
                workers = [self._spawn() for _ in range(min(self.workers, len(pending)))]
            finally:
                for k, v in saved.items():
                    if v is None:
                        os.environ.pop(k, None)
                    else:
                        os.environ[k] = v
            while pending or any(w.task is not None for w in workers):
                for w in workers:
                    if w.ready and w.task is None and pending:
                        task = pending.popleft()
                        attempts[task["run_id"]] = attempts.get(task["run_id"], 0) + 1
                        w.give(task)
                timeout = 1.0
                if self.timeout_s is not None:
                    busy = [w.started for w in workers if w.task is not None]
                    if busy:
                        timeout = max(0.0, min(busy) + self.timeout_s - time.monotonic())
                        timeout = min(timeout, 1.0)
                waitables = [w.conn for w in workers] + [w.proc.sentinel for w in workers]
                ready = set(wait(waitables, timeout=timeout))
                for i, w in enumerate(workers):
                    lost = None
                    if w.conn in ready:
                        try:
                            message = w.conn.recv()
                        except Exception:   # noqa: BLE001 - EOF, a torn message
                            lost = "exit"
                        else:
                            if message == "ready":
                                w.ready, startup_failures = True, 0
                                continue
                            task, w.task = w.task, None
                            message["attempts"] = attempts[task["run_id"]]
                            on_result(message)
                            continue
                    if lost is None and w.proc.sentinel in ready:
                        lost = "exit"
                    if lost is None and self.timeout_s is not None and w.task is not None \
                            and time.monotonic() - w.started > self.timeout_s:
                        w.proc.kill()
                        lost = f"timed out after {self.timeout_s:g} s"
                    if lost is None:
                        continue
                    w.proc.join(5)
                    if lost == "exit":
                        lost = _exit_reason(w.proc.exitcode)
                    if not w.ready:
                        # it died before it could take a run: the pool's problem, not a run's
                        startup_failures += 1
                        if startup_failures >= 3:
                            raise PoolError(f"sweep workers fail to start ({lost}); their "
                                            "error is printed above")
                    task = w.task
                    w.close()
                    workers[i] = self._spawn() if (pending or task is not None) else _Worker.idle()
                    if task is not None:
                        charge(task, lost)
                workers = [w for w in workers if w.proc is not None]
        finally:
            for w in workers:
                w.stop()


def _exit_reason(code: int | None) -> str:
    if code is None:
        return "worker stopped answering"
    if code < 0:
        try:
            return f"worker killed by signal {signal.Signals(-code).name}"
        except ValueError:
            return f"worker killed by signal {-code}"
    return f"worker died with exit code {code}"


class _Worker:
    """A worker process, its pipe, and the task it holds."""

    def __init__(self, proc: Any, conn: Any) -> None:
        self.proc, self.conn = proc, conn
        self.task: dict | None = None
        self.started = 0.0
        self.ready = False     # it said so after its imports

    @classmethod
    def idle(cls) -> "_Worker":
        return cls(None, None)

    def give(self, task: dict) -> None:
        self.task, self.started = task, time.monotonic()
        try:
            self.conn.send(task)
        except OSError:
            pass            # it died: its sentinel says so next

    def close(self) -> None:
        try:
            self.conn.close()
        except OSError:
            pass
        if self.proc.is_alive():
            self.proc.kill()
            self.proc.join(5)

    def stop(self) -> None:
        """End the worker: politely if idle, at once if it holds a run."""
        if self.proc is None:
            return
        if self.task is None and self.proc.is_alive():
            try:
                self.conn.send(None)
            except OSError:
                pass
            self.proc.join(2)
        self.close()


def _worker_main(conn: Any, imports: list[str]) -> None:
    """A worker's loop: receive a task, run it, send the result; stop on None
    or when the parent's end of the pipe closes."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)    # the parent decides what Ctrl-C means
    for entry in imports:
        import_plugin(entry)
    conn.send("ready")
    while True:
        try:
            task = conn.recv()
        except (EOFError, OSError):
            return
        if task is None:
            return
        result = execute(task)
        try:
            conn.send(result)
        except OSError:
            return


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


# -- progress -------------------------------------------------------------------------------
class RunProgress:
    """``[#####     ] 37/200 runs  2 failed  12 s  eta 53 s`` on stderr,
    redrawn at most five times a second; the ETA counts only the runs of
    this session (a resumed sweep does not look faster than it is)."""

    def __init__(self, total: int, done: int = 0, enabled: bool = True,
                 stream: Any = None) -> None:
        self.total, self.done, self.failed = total, done, 0
        self.start_done = done
        self.enabled = enabled
        self.stream = stream if stream is not None else sys.stderr
        self.t0 = time.perf_counter()
        self._last = 0.0
        self.draw(force=True)

    def update(self, status: str) -> None:
        self.done += 1
        self.failed += status != "ok"
        self.draw(force=self.done == self.total)

    def draw(self, force: bool = False) -> None:
        if not self.enabled:
            return
        now = time.perf_counter()
        if not force and now - self._last < 0.2:
            return
        self._last = now
        elapsed = now - self.t0
        ran = self.done - self.start_done
        left = self.total - self.done
        eta = f"{elapsed * left / ran:5.0f} s" if ran else "    ?"
        frac = self.done / self.total if self.total else 1.0
        bar = "#" * int(30 * frac)
        print(f"\r[{bar:<30s}] {self.done}/{self.total} runs  {self.failed} failed  "
              f"{elapsed:5.0f} s  eta {eta}", end="", file=self.stream, flush=True)

    def close(self) -> None:
        if self.enabled:
            if self.done != self.total:
                self.draw(force=True)
            print(file=self.stream, flush=True)
