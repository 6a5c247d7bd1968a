"""The executor of a laptop's cores: long-lived worker processes started
by a fork server, one run at a time each over a pipe, a lost worker costing
its run alone (see :mod:`netsim.sweeps.executor`)."""
from __future__ import annotations

import os
import signal
import tempfile
import threading
import time
import traceback
from collections import deque
from typing import Any, Iterable

from .executor import OnResult, PoolError, failed
from .plugins import import_plugin
from .worker import execute
from ..errors import ConfigurationError

#: Environment pinning every BLAS / OpenMP pool to one thread, set before the
#: workers start: one run per core, no oversubscription.
SINGLE_THREAD_ENV = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1",
                     "MKL_NUM_THREADS": "1", "BLIS_NUM_THREADS": "1",
                     "VECLIB_MAXIMUM_THREADS": "1", "NUMEXPR_NUM_THREADS": "1"}
#: What the fork server imports before it forks a worker: the module of
#: :func:`execute`, this module (the workers' loop) and the experiment runner.
FORKSERVER_PRELOAD = ("netsim.sweeps.worker", "netsim.sweeps.local_pool",
                      "netsim.experiments.runner")
#: How long a worker may take from its start to "ready" (its imports: the
#: sweep's plug-ins); one that takes longer blocks, as every worker would.
STARTUP_S = 120.0
#: The key of a worker's message that its imports failed.
STARTUP_ERROR = "startup_error"


class LocalPool:
    """Long-lived worker processes (``forkserver`` start), one run at a time
    each over a pipe. The parent knows which run each worker holds: when a
    worker dies (its pipe ends, its process exits) or overruns ``timeout_s``,
    that run alone is charged an attempt and the worker is replaced.

    When the parent dies (``kill -9``), every worker ends at once, in the
    middle of its run (a lifeline pipe that only the parent can write to
    reaches end of file), and so does the fork server, which lives as long
    as one of its children does.

    ``preload``: modules the fork server imports once (netsim, the setup
    plug-ins), so that workers start warm.
    """

    def __init__(self, workers: int, retries: int = 1, timeout_s: float | None = None,
                 imports: Iterable[str] = (), preload: Iterable[str] = (),
                 startup_s: float = STARTUP_S) -> None:
        import multiprocessing as mp

        if workers < 1:
            raise ConfigurationError(f"workers must be >= 1, got {workers}")
        self.workers, self.retries, self.timeout_s = workers, retries, timeout_s
        self.startup_s = startup_s
        self.imports = list(imports)
        self.name = f"local:{workers}"
        self.ctx = mp.get_context("forkserver")
        self.ctx.set_forkserver_preload([*FORKSERVER_PRELOAD, *preload])
        self._lifeline: Any = None      # (read end, write end) while run() runs

    def _spawn(self) -> "_Worker":
        parent, child = self.ctx.Pipe()
        proc = self.ctx.Process(target=_worker_main, args=(child, self.imports,
                                                           self._lifeline[0]),
                                daemon=True, name="netsim-sweep-worker")
        proc.start()
        child.close()
        return _Worker(proc, parent)

    def run(self, tasks: Iterable[dict], on_result: OnResult) -> None:
        """Run the tasks on up to ``workers`` processes, handing each result over
        as it arrives; raises :class:`PoolError` if workers keep dying as they start."""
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

        # nothing is ever written to it: its read end, in every worker, reaches
        # end of file when the write end closes, i.e. when this process ends
        self._lifeline = self.ctx.Pipe(duplex=False)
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
                            if isinstance(message, dict) and STARTUP_ERROR in message:
                                # a plug-in that fails to import fails in every worker
                                raise PoolError(f"sweep workers fail to start: "
                                                f"{message[STARTUP_ERROR]}; traceback saved "
                                                f"to {_save(message['traceback'])}")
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
                    if lost is None and not w.ready \
                            and time.monotonic() - w.spawned > self.startup_s:
                        w.proc.kill()       # its imports block: the same in every worker
                        raise PoolError(f"sweep workers fail to start: not ready "
                                        f"{self.startup_s:g} s after starting (a plug-in "
                                        "of the sweep's imports that blocks when imported?)")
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
            for end in self._lifeline:
                end.close()
            self._lifeline = None


def _save(text: str) -> str:
    """Write a worker's traceback to a file in the temporary folder; its name."""
    fd, name = tempfile.mkstemp(prefix="netsim-sweep-worker-", suffix=".traceback.txt")
    with os.fdopen(fd, "w") as fh:
        fh.write(text)
    return name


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
        self.spawned = time.monotonic()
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


def _worker_main(conn: Any, imports: list[str], lifeline: Any) -> None:
    """A worker's loop: receive a task, run it, send the result; stop on None
    or when the parent's end of the pipe closes, and at once, even in a run,
    when the ``lifeline`` says the parent died."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)    # the parent decides what Ctrl-C means
    threading.Thread(target=_end_with_parent, args=(lifeline,), daemon=True,
                     name="netsim-lifeline").start()
    try:
        for entry in imports:
            import_plugin(entry)
    except BaseException as exc:   # noqa: BLE001 - a plug-in's import (even sys.exit): told
        conn.send({STARTUP_ERROR: f"importing {entry} raised {type(exc).__name__}: {exc}",
                   "traceback": traceback.format_exc()})
        return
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


def _end_with_parent(lifeline: Any) -> None:
    """Wait (a thread of the worker) until the parent's end of ``lifeline``
    closes, then end the worker: its run's result would have nowhere to go."""
    try:
        lifeline.poll(None)     # readable only at end of file: nothing is ever sent
    except OSError:
        pass
    os._exit(1)
