"""``netsim run``: one experiment file to an MCAP log, a metrics file and
figures. The setup plug-in builds the loop and knows its metrics and figures;
the runner owns seeds, logging, progress and a clean stop on Ctrl-C."""
from __future__ import annotations

import functools
import json
import subprocess
import sys
import time
from importlib import metadata as importlib_metadata
from pathlib import Path
from typing import Any

import yaml

from ..core import threads
from ..core.kernel import Phase, Simulation
from ..errors import NetworkError
from ..logs.topics import aliased_topics, default_topic
from ..logs.writer import McapLogger
from ..networks.base import make_network
from .issues import ExperimentError, Issue, field_name, locate
from .out_dir import check_out_dir, check_out_file, make_out_dir
from .validation import check_network_nodes, input_files, set_path, validate
from .yaml_loader import load_yaml

PACKAGES = ("netsim", "numpy", "scipy", "simpy", "clarabel", "daqp", "mcap", "pydantic")


def versions() -> dict[str, str]:
    """Installed versions of the packages a run depends on, read once per
    process (the modules it has imported cannot change under it; each read
    of package metadata costs about 2 ms, and a sweep's worker logs them at
    every run); a copy for each caller."""
    return dict(_versions())


@functools.cache
def _versions() -> dict[str, str]:
    out = {}
    for name in PACKAGES:
        try:
            out[name] = importlib_metadata.version(name)
        except importlib_metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


@functools.cache
def git_revision() -> str:
    """The source tree's git revision (with ``-dirty`` if modified), or
    ``unknown``: asked once per process (two ``git`` commands, about 9 ms),
    as the code the process runs was imported once; a later commit or edit
    does not change that code."""
    here = Path(__file__).resolve().parent
    try:
        rev = subprocess.run(["git", "rev-parse", "HEAD"], cwd=here, capture_output=True,
                             text=True, timeout=5).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"],
                               cwd=here, capture_output=True, text=True, timeout=5).stdout.strip()
        return (rev + ("-dirty" if dirty else "")) if rev else "unknown"
    except (OSError, subprocess.SubprocessError):
        return "unknown"


def run_experiment(path: str | Path, out_dir: str | Path, seed: int | None = None,
                   overrides: dict[tuple, Any] | None = None,
                   progress: bool = True, live: bool = False, live_url: str | None = None,
                   live_rrd: str | Path | None = None, force: bool = False,
                   blas_threads: int | None = None, command_line: bool = False
                   ) -> dict[str, Any]:
    """Run an experiment file; writes ``run.mcap``, ``metrics.json`` and
    ``figures/*.png`` into ``out_dir`` and returns the metrics.

    The run (set-up, simulation, metrics, figures) uses ``blas_threads``
    BLAS threads (None: ``$NETSIM_BLAS_THREADS``, else 1,
    :mod:`netsim.core.threads`; 0: the libraries' own setting).

    With ``live`` the run is also streamed to a Rerun viewer: spawned, or the
    one at ``live_url``; ``live_rrd`` also saves the stream (or alone is a
    live stream to a file, for tests and headless machines).

    ``out_dir`` must be empty or new (:func:`check_out_dir`, checked before
    anything runs); with ``force`` a folder that is not empty is cleared,
    once the run has been built (a setup that cannot be built leaves the
    folder as it was).

    ``overrides`` with ``command_line`` are the command line's ``--set``: a
    problem in their values is located there (:func:`validate`).

    Raises
    ------
    ExperimentError
        The file is invalid (every problem, located).
    OutputError
        ``out_dir`` cannot take the run's files.
    SetupError
        The setup cannot be built (an infeasible design); nothing is written.
    """
    with threads.blas_threads(threads.run_blas_threads() if blas_threads is None
                              else blas_threads):
        return _run(path, out_dir, seed, overrides, progress, live, live_url, live_rrd, force,
                    command_line)


def _run(path: str | Path, out_dir: str | Path, seed: int | None,
         overrides: dict[tuple, Any] | None, progress: bool, live: bool, live_url: str | None,
         live_rrd: str | Path | None, force: bool, command_line: bool) -> dict[str, Any]:
    """:func:`run_experiment`'s body, inside its BLAS limit."""
    overrides = dict(overrides or {})
    if seed is not None:
        overrides[("seed",)] = seed
    t_setup = time.perf_counter()
    # raises with every error first
    exp, plugin, params = validate(path, overrides, command_line=command_line)
    # what the run reads, which neither --force nor --live-rrd may write over
    inputs = [Path(path), *input_files(exp.networks)]
    check_out_dir(out_dir, force, inputs)
    if live_rrd is not None:
        check_out_file(live_rrd, ".rrd", "--live-rrd", inputs, made=Path(out_dir))
    data, marks = load_yaml(path)
    for loc, value in overrides.items():
        set_path(data, loc, value)
    sim = Simulation(seed=exp.seed)
    networks = {name: make_network(sim, name, **spec) for name, spec in exp.networks.items()}
    built = plugin.build(sim, params, networks)     # SetupError: nothing written yet
    sim.trace.retain(built.trace_needs())   # the rest streams to the log, not to memory
    check_network_nodes(path, marks, sim, networks)
    out = make_out_dir(out_dir, clear=force)
    aliases = built.topic_aliases()
    topic_for = aliased_topics(aliases) if aliases else default_topic
    attached = built.attachments()
    log = None
    if exp.outputs.mcap:
        meta = {"experiment": exp.name, "seed": str(exp.seed), "git_revision": git_revision(),
                **{f"version.{k}": v for k, v in versions().items()}}
        attachments = {"experiment.yaml": yaml.safe_dump(data, sort_keys=False).encode()}
        attachments.update(attached)
        log = McapLogger(sim, out / "run.mcap", metadata=meta, attachments=attachments,
                         flush_period_s=exp.outputs.flush_period_s, topic_for=topic_for,
                         **({"wall_clock_fields": frozenset()} if exp.outputs.wall_clock_in_log
                            else {}))
    view = None
    if live or live_url or live_rrd:
        from ..views.converter import ARENA_ATTACHMENT
        from ..views.live import LiveView
        from ..views.panels import PANELS_ATTACHMENT, Layout

        arena = attached.get(ARENA_ATTACHMENT)
        panels = attached.get(PANELS_ATTACHMENT)
        view = LiveView(sim, topic_for, json.loads(arena) if arena else None, url=live_url,
                        rrd=live_rrd, layout=Layout.from_json(panels) if panels else None)
    setup_wall = time.perf_counter() - t_setup
    wall0 = time.perf_counter()
    if progress:
        _progress(sim, exp.duration_s, wall0)
    interrupted = False
    try:
        sim.run(exp.duration_s)
    except KeyboardInterrupt:
        interrupted = True
    except NetworkError as exc:
        # a network's parameter that a packet showed wrong: at that parameter's line
        if exc.network not in networks:
            raise
        loc = ("networks", exc.network) + exc.field
        raise ExperimentError([Issue(str(path), *locate(marks, loc), field_name(loc),
                                     str(exc))]) from None
    finally:
        run_wall = time.perf_counter() - wall0
        if log is not None:
            log.close()
        if view is not None:
            view.close()
    if progress:
        print(file=sys.stderr)
    metrics = built.metrics()
    metrics["run"] = {"experiment": exp.name, "seed": exp.seed, "simulated_s": sim.now,
                      "wall_s": run_wall, "setup_wall_s": setup_wall,
                      "logging_wall_s": log.wall_s if log is not None else 0.0,
                      "live_wall_s": view.wall_s if view is not None else 0.0,
                      "live_rows": sum(view.converter.rows.values()) if view is not None else 0,
                      "interrupted": interrupted,
                      "log_messages": log.messages if log is not None else 0}
    figures_wall = 0.0
    if exp.outputs.figures:
        t_fig = time.perf_counter()
        (out / "figures").mkdir(exist_ok=True)
        built.figures(out / "figures")
        figures_wall = time.perf_counter() - t_fig
    # figures take a third of a default run: their time is the run's, apart
    metrics["run"]["figures_wall_s"] = figures_wall
    (out / "metrics.json").write_text(json.dumps(metrics, indent=2, default=float))
    return metrics


def _progress(sim: Simulation, duration_s: float, wall0: float) -> None:
    """A one-line progress bar with ETA on stderr, redrawn every simulated second."""
    def draw(k: int) -> None:
        frac = min(1.0, sim.now / duration_s)
        elapsed = time.perf_counter() - wall0
        eta = elapsed * (1 - frac) / frac if frac > 0 else float("nan")
        bar = "#" * int(30 * frac)
        print(f"\r[{bar:<30s}] {sim.now:7.1f}/{duration_s:g} s  eta {eta:5.1f} s",
              end="", file=sys.stderr, flush=True)

    sim.every(1.0, Phase.MONITOR, draw, offset_s=1.0)
