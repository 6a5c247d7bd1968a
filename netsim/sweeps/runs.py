"""A sweep expanded into its runs: :class:`Run` (one experiment run of a
sweep, with its seed and overrides) and :class:`Sweep` (the validated file,
its variants, parameter values, points and runs; its fingerprint and its
resolved form). Building one is :func:`netsim.sweeps.loading.load_sweep`."""
from __future__ import annotations

import hashlib
import json
import shlex
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .patterns import dotted
from .spec import SweepFile

#: Metrics measured on the wall clock (they differ between two runs of the same
#: seed): their summary columns are ``wall.<path>`` instead of ``metric.<path>``.
WALL_CLOCK_METRICS = ("run.*wall_s", "*.qp_time.*_ms", "qp.time.*_ms", "*.qp.time.*_ms")
#: The group the resolved sweep file gives the sampled parameters (their values
#: written out, varied together).
SAMPLED_GROUP = "sampled"


@dataclass
class Run:
    """One run of a sweep."""

    run_id: str
    point: int
    variant: str
    replicate: int
    seed: int
    experiment: str                    # absolute path
    overrides: list[tuple[str, Any]]   # dotted path, value; applied in order
    params: dict[str, Any]

    def reproduce(self) -> str:
        """The ``netsim run`` command that repeats this run alone."""
        sets = " ".join(f"--set {shlex.quote(f'{k}={json.dumps(v)}')}"
                        for k, v in self.overrides)
        return f"netsim run {shlex.quote(self.experiment)} --seed {self.seed} {sets}".strip()


@dataclass
class Sweep:
    """A validated sweep file, expanded into its runs."""

    file: Path
    spec: SweepFile
    experiments: dict[str, Path]        # variant -> experiment file
    variant_sets: dict[str, dict[str, Any]]
    imports: list[str]                  # module names and absolute .py paths
    grid: dict[str, tuple[list[Any], str | None]]   # path -> (values, group)
    sampled: dict[str, list[Any]]
    points: list[dict[str, Any]]
    runs: list[Run] = field(default_factory=list)

    @property
    def variants(self) -> list[str]:
        """The variant names, in the file's order."""
        return list(self.experiments)

    @property
    def parameters(self) -> list[str]:
        """The parameter paths: grid ones, then sampled ones."""
        return list(self.grid) + list(self.sampled)

    @property
    def wall_clock_patterns(self) -> list[str]:
        """Patterns of the metrics measured on the wall clock (built in and the file's)."""
        return list(WALL_CLOCK_METRICS) + list(self.spec.wall_clock_metrics)

    def execution_order(self) -> list[Run]:
        """Replicate by replicate: a partial sweep already holds balanced, paired
        results at every point (the order never changes a run's seed)."""
        rank = {v: i for i, v in enumerate(self.variants)}
        return sorted(self.runs, key=lambda r: (r.replicate, r.point, rank[r.variant]))

    def tasks(self, runs: list[Run], log_root: Path | None = None) -> list[dict[str, Any]]:
        """The tasks of :func:`netsim.sweeps.worker.execute` for ``runs`` (with a log
        folder per run under ``log_root``, or none)."""
        return [{"run_id": r.run_id, "experiment": r.experiment, "seed": r.seed,
                 "overrides": [[list(dotted(k)), v] for k, v in r.overrides],
                 "imports": self.imports,
                 "log_dir": str(log_root / r.run_id) if log_root else None} for r in runs]

    def file_hashes(self) -> dict[str, str]:
        """SHA-256 of every experiment file and imported plug-in file, by path."""
        files = {str(p) for p in self.experiments.values()}
        files |= {i for i in self.imports if i.endswith(".py")}
        return {f: hashlib.sha256(Path(f).read_bytes()).hexdigest() for f in sorted(files)}

    @property
    def fingerprint(self) -> str:
        """A digest of every run (id, experiment contents, overrides, seed) and
        of imported plug-in files: equal for two sweeps that run the same."""
        hashes = self.file_hashes()
        rows = [[r.run_id, hashes[r.experiment], r.overrides, r.seed] for r in self.runs]
        rows.append(sorted(v for k, v in hashes.items() if k.endswith(".py")))
        blob = json.dumps(rows, sort_keys=True, default=str).encode()
        return hashlib.sha256(blob).hexdigest()

    def resolved(self) -> dict[str, Any]:
        """The sweep as a sweep file with absolute paths and every value
        written out (sampled values as a group): loading it gives the same runs."""
        s = self.spec
        params: dict[str, Any] = {}
        for path, (values, group) in self.grid.items():
            params[path] = {"values": values, **({"group": group} if group else {})}
        for path, values in self.sampled.items():
            params[path] = {"values": values, "group": SAMPLED_GROUP}
        out: dict[str, Any] = {"name": s.name}
        if s.description:
            out["description"] = s.description
        out.update(base=str(self.experiments[self.variants[0]]), seed=s.seed,
                   replicates=s.replicates, retries=s.retries)
        if s.timeout_s is not None:
            out["timeout_s"] = s.timeout_s
        out.update(imports=self.imports, set=dict(s.set),
                   variants={v: {"experiment": str(p), "set": self.variant_sets[v]}
                             for v, p in self.experiments.items()},
                   parameters=params, metrics=list(s.metrics),
                   wall_clock_metrics=list(s.wall_clock_metrics))
        return out
