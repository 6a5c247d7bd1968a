"""Running a sweep into its output folder (:func:`run_sweep`), or going on
with one (``resume``).

The output folder holds ``sweep.yaml`` (the resolved sweep: absolute paths,
every value written out; itself a sweep file giving the same runs),
``manifest.json`` (versions, git revision, seed, sessions), ``journal.jsonl``
(one fsynced JSON line per finished run, append-only: ``--resume`` skips
what it holds), ``summary.parquet`` (one row per run) and, with
``--keep-logs``, ``runs/<run_id>/{run.mcap,metrics.json}``.
"""
from __future__ import annotations

import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..errors import SweepError, UsageError
from ..experiments.out_dir import check_out_dir, make_out_dir
from .dask_pool import DaskPool
from .executor import Executor, now_iso
from .inline import InlinePool
from .journal import Journal, journal_entry
from .jsonio import write_json
from .loading import load_sweep
from .local_pool import LocalPool
from .lock import LOCK_FILE, hold_lock
from .manifest import check_same_sweep, new_manifest, read_manifest, write_resolved
from .progress import RunProgress
from .runs import Sweep
from .summary import summary_rows, write_summary


@dataclass
class SweepOutcome:
    """What one invocation of :func:`run_sweep` did."""

    out: Path
    total: int
    ok: int
    failed: int
    ran: int
    skipped: int
    wall_s: float
    complete: bool


def default_workers() -> int:
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:      # pragma: no cover - not Linux
        return os.cpu_count() or 1


def _preload() -> list[str]:
    """The setup plug-ins' modules (the fork server imports them once)."""
    from importlib.metadata import entry_points

    return [ep.module for ep in entry_points(group="netsim.setups")]


def make_executor(sweep: Sweep, workers: int | None, scheduler: Any) -> Executor:
    """The executor :func:`run_sweep` asks for (connected, for Dask)."""
    if scheduler is not None:
        return DaskPool(scheduler, sweep.spec.timeout_s)
    if workers == 0:
        return InlinePool()
    n = workers or default_workers()
    return LocalPool(n, sweep.spec.retries, sweep.spec.timeout_s, sweep.imports,
                     _preload() + [i for i in sweep.imports if not i.endswith(".py")])


def run_sweep(file: str | Path, out: str | Path, *, workers: int | None = None,
              scheduler: Any = None, resume: bool = False, retry_failed: bool = False,
              keep_logs: bool = False, overrides: list[str] | None = None,
              replicates: int | None = None, progress: bool = True,
              force: bool = False) -> SweepOutcome:
    """Run (or with ``resume``, continue) a sweep into ``out``.

    Parameters
    ----------
    file
        The sweep file (see :func:`netsim.sweeps.loading.load_sweep`).
    out
        The output folder (see the module docstring).
    workers
        Local worker processes (default: one per core; 0: in this process).
    scheduler
        A Dask scheduler address (or ``Client``), instead of local workers.
    resume, retry_failed
        Go on with the sweep ``out`` holds (the same file, ``overrides`` and
        ``replicates``), skipping its finished runs (but the failed ones).
    keep_logs
        Keep each run's MCAP log and metrics under ``out/runs/``.
    overrides, replicates
        As for :func:`~netsim.sweeps.loading.load_sweep`.
    progress
        Draw a progress bar on stderr.
    force
        Start afresh in ``out`` even if it is not empty (a sweep or anything
        else there is deleted first; see
        :func:`~netsim.experiments.out_dir.check_out_dir`); not with ``resume``.

    Raises
    ------
    ExperimentError
        The sweep file is invalid (before anything runs).
    SweepError
        ``out`` holds another sweep, or one without ``resume``, or none with
        ``resume``, or another process is writing there;
        :class:`~netsim.sweeps.executor.PoolError` when the workers cannot
        run anything.
    OutputError
        ``out`` is a file, or a folder that is not empty (without ``force``).
    """
    if resume and force:
        raise UsageError("--resume continues the sweep in --out, --force deletes it: "
                         "not both")
    sweep = load_sweep(file, overrides, replicates)      # every error before anything runs
    out = Path(out)
    journal = Journal(out / "journal.jsonl")
    manifest_path = out / "manifest.json"
    holds_sweep = journal.path.exists() or manifest_path.exists()
    manifest = None
    if resume:
        if not holds_sweep:
            raise SweepError(f"{out}: no sweep to resume here ("
                             + ("no such folder" if not out.exists() else
                                "no journal.jsonl or manifest.json")
                             + "): start it without --resume")
        manifest = read_manifest(manifest_path) if manifest_path.exists() else None
        if manifest is not None:
            check_same_sweep(manifest, sweep, out)
    elif holds_sweep and not force:
        raise SweepError(f"{out}: already holds a sweep: --resume continues it, --force "
                         "starts it afresh, or choose another --out")
    else:
        check_out_dir(out, force, [sweep.file, *sweep.experiments.values(),
                                      *(i for i in sweep.imports if i.endswith(".py"))])
    pool = make_executor(sweep, workers, scheduler)     # connect before anything is written
    make_out_dir(out)
    lock = hold_lock(out)
    if force:       # only now: the lock says no other sweep is writing here
        make_out_dir(out, clear=True, keep=[LOCK_FILE])
    if manifest is None:
        manifest = new_manifest(sweep)
        write_resolved(out, sweep)
    done = {k: e for k, e in journal.read().items() if k in {r.run_id for r in sweep.runs}}
    todo = [r for r in sweep.execution_order()
            if r.run_id not in done or (retry_failed and done[r.run_id]["status"] != "ok")]
    session = {"started": now_iso(), "executor": pool.name, "to_run": len(todo),
               "resume": resume}
    manifest["sessions"].append(session)
    write_json(manifest_path, manifest)
    runs = {r.run_id: r for r in sweep.runs}
    tasks = sweep.tasks(todo, (out / "runs").resolve() if keep_logs else None)
    kept = {k: e for k, e in done.items() if k not in {t["run_id"] for t in tasks}}
    bar = RunProgress(len(sweep.runs), len(kept), enabled=progress)
    bar.failed = sum(e["status"] != "ok" for e in kept.values())
    ran = 0

    def on_result(result: dict[str, Any]) -> None:
        nonlocal ran
        entry = journal_entry(runs[result["run_id"]], result)
        journal.append(entry)
        done[entry["run_id"]] = entry
        ran += 1
        bar.update(entry["status"])

    t0 = time.perf_counter()
    complete = False
    journal.open()
    try:
        pool.run(tasks, on_result)
        complete = all(r.run_id in done for r in sweep.runs)
    finally:
        journal.close()
        bar.close()
        write_summary(out / "summary.parquet", summary_rows(sweep, done))
        wall = time.perf_counter() - t0
        failed = sum(e["status"] != "ok" for e in done.values())
        session.update(finished=now_iso(), wall_s=round(wall, 3), ran=ran, complete=complete)
        manifest.update(complete=complete, done=len(done), failed=failed)
        write_json(manifest_path, manifest)
        lock.close()
    return SweepOutcome(out, len(sweep.runs), len(done) - failed, failed, ran,
                        len(sweep.runs) - len(tasks), wall, complete)
