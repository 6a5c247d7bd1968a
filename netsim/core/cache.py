"""A disk cache of deterministic, costly set-up results (moment-matched noise,
DPC designs, Algorithm 4.1's initial references), shared by every process and
session that runs the same code: the workers of a sweep, repeated runs.

Entries are pickles named by the sha256 of what they were computed from: the
kind, the arguments' reprs (frozen dataclasses, bytes), and a fingerprint of
the code that computes them (the bytes of the source files the caller names
and the versions of numpy, scipy, clarabel and daqp), so editing that code or
upgrading a solver never serves a stale result. The folder is ``$NETSIM_CACHE_DIR``, else
``$XDG_CACHE_HOME/netsim`` (``~/.cache/netsim``); ``NETSIM_CACHE_DIR=off``
turns the cache off. A missing, unreadable or foreign entry is recomputed.
Writes are atomic (a temporary file renamed), so concurrent workers are safe.

A value to cache is computed inside :func:`computing`: on one BLAS thread,
whatever the caller's (a multi-threaded product sums in another order, so an
entry computed by an unpinned caller, such as a script or ``netsim design``,
would give every later run that finds it other bits than a fresh computation:
the same experiment and seed would log differently by the cache's history).
"""
from __future__ import annotations

import functools
import hashlib
import os
import pickle
import tempfile
from contextlib import contextmanager
from importlib import metadata
from pathlib import Path
from typing import Any, Iterator

from .threads import blas_threads


def folder() -> Path | None:
    """The cache folder, or None when the cache is off."""
    env = os.environ.get("NETSIM_CACHE_DIR")
    if env is not None:
        return None if env.strip().lower() in ("", "off", "0", "none") else Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "netsim"


@functools.lru_cache(maxsize=None)
def fingerprint(code: tuple[str, ...]) -> str:
    """sha256 of the named source files (a folder: its ``*.py`` files) and the
    numerical packages' versions."""
    h = hashlib.sha256()
    for item in code:
        path = Path(item)
        for file in sorted(path.glob("*.py")) if path.is_dir() else [path]:
            h.update(file.name.encode())
            h.update(file.read_bytes())
    for name in ("numpy", "scipy", "clarabel", "daqp"):
        try:
            h.update(f"{name}={metadata.version(name)}".encode())
        except metadata.PackageNotFoundError:
            h.update(name.encode())
    return h.hexdigest()


def key(kind: str, *parts: Any, code: tuple[str, ...]) -> str:
    """The entry name of ``kind`` computed from ``parts`` by the source files
    ``code``."""
    h = hashlib.sha256(fingerprint(tuple(str(c) for c in code)).encode())
    h.update(kind.encode())
    for part in parts:
        h.update(part if isinstance(part, bytes) else repr(part).encode())
    return f"{kind}-{h.hexdigest()[:32]}"


@contextmanager
def computing() -> Iterator[None]:
    """The block that computes a value this cache keeps (on disk or in a
    process's memory): on one BLAS thread, so that the value is the same
    bits whatever threads the caller runs with (module docstring)."""
    with blas_threads(1):
        yield


def load(name: str) -> Any:
    """The cached object, or None."""
    base = folder()
    if base is None:
        return None
    try:
        with (base / f"{name}.pkl").open("rb") as fh:
            return pickle.load(fh)
    except Exception:   # absent, torn or from an incompatible version: recompute
        return None


def store(name: str, value: Any) -> None:
    """Save ``value`` (best effort: a read-only or full disk only costs speed)."""
    base = folder()
    if base is None:
        return
    try:
        base.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=base, prefix=f".{name}.", suffix=".tmp")
        with os.fdopen(fd, "wb") as fh:
            pickle.dump(value, fh, protocol=pickle.HIGHEST_PROTOCOL)
        os.replace(tmp, base / f"{name}.pkl")
    except OSError:
        pass
