"""What a sweep folder says about itself: ``manifest.json`` (versions, git
revision, seed, files and fingerprint, one entry per session) and
``sweep.yaml`` (the resolved sweep); and whether a folder holds this sweep
(``--resume``)."""
from __future__ import annotations

import json
import platform
import sys
from importlib import metadata as importlib_metadata
from pathlib import Path
from typing import Any

import yaml

from ..errors import SweepError
from .executor import now_iso
from .runs import Sweep
from .summary import EXECUTION_COLUMNS


def package_versions() -> dict[str, str]:
    """The versions of a run's packages (:func:`netsim.experiments.runner.versions`)
    and of those a sweep adds."""
    from ..experiments.runner import versions

    out = versions()
    for name in ("pyarrow", "dask", "distributed", "pyyaml"):
        try:
            out[name] = importlib_metadata.version(name)
        except importlib_metadata.PackageNotFoundError:
            pass
    return out


def new_manifest(sweep: Sweep) -> dict[str, Any]:
    """The manifest of a sweep that starts now, with no session yet."""
    from ..experiments.runner import git_revision

    return {"sweep": sweep.spec.name, "sweep_file": str(sweep.file.resolve()),
            "seed": sweep.spec.seed, "replicates": sweep.spec.replicates,
            "runs": len(sweep.runs), "points": len(sweep.points), "variants": sweep.variants,
            "parameters": sweep.parameters, "started": now_iso(),
            "git_revision": git_revision(), "versions": package_versions(),
            "python": sys.version.split()[0], "platform": platform.platform(),
            "files": sweep.file_hashes(), "fingerprint": sweep.fingerprint,
            "wall_clock_columns": list(EXECUTION_COLUMNS)
            + [f"wall.{p}" for p in sweep.wall_clock_patterns],
            "seeding": "seed of replicate r = SeedSequence(seed, spawn_key=(r,))"
                       ".generate_state(1)[0], shared by every variant and point",
            "sessions": [], "complete": False}


def read_manifest(path: Path) -> dict[str, Any]:
    """The manifest of a sweep folder, or :class:`SweepError` if it is
    damaged (not a JSON object)."""
    try:
        manifest = json.loads(path.read_text())
    except (ValueError, UnicodeDecodeError) as exc:
        raise SweepError(f"{path}: damaged, not JSON ({exc}): --resume cannot tell which "
                         "sweep this folder holds") from None
    if not (isinstance(manifest, dict) and isinstance(manifest.get("fingerprint"), str)
            and isinstance(manifest.get("sessions"), list)):
        raise SweepError(f"{path}: damaged, not the JSON object a sweep writes (with its "
                         "fingerprint and sessions): --resume cannot tell which sweep this "
                         "folder holds")
    return manifest


def check_same_sweep(manifest: dict[str, Any], sweep: Sweep, out: Path) -> None:
    """Raise :class:`SweepError` if the ``manifest`` of the folder ``out`` is
    of another sweep than ``sweep`` (naming the files that changed, if any did)."""
    if manifest["fingerprint"] == sweep.fingerprint:
        return
    changed = [f for f, h in sweep.file_hashes().items()
               if manifest.get("files", {}).get(f, h) != h]
    raise SweepError(
        f"{out}: holds a different sweep: " + (f"changed since it started: {', '.join(changed)}"
                                       if changed else
                                       f"{manifest['runs']} runs there, "
                                       f"{len(sweep.runs)} here, or other values")
        + " (resume with the same file, --set and --replicates)")


def write_resolved(out: Path, sweep: Sweep) -> None:
    """``DIR/sweep.yaml``: the resolved sweep, under a comment of its size."""
    head = (f"# netsim sweep: {sweep.file} resolved on {now_iso()}\n"
            f"# {len(sweep.points)} points x {len(sweep.variants)} variants x "
            f"{sweep.spec.replicates} replicates = {len(sweep.runs)} runs\n")
    (out / "sweep.yaml").write_text(head + yaml.safe_dump(sweep.resolved(), sort_keys=False))
