"""Importing the plug-in modules a sweep names under ``imports``, once per
process: the sweep's own process validates with them, every worker runs with
them."""
from __future__ import annotations

import importlib
import importlib.util
import sys
from hashlib import sha256
from pathlib import Path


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
