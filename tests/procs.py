"""Helpers of the tests that start netsim in processes of their own: the
environment that imports this checkout, killing a run once its log holds
data, and the processes a killed one leaves behind."""
from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: The environment of a child process: this checkout first, whatever netsim is installed.
ENV = {**os.environ, "PYTHONPATH": os.pathsep.join(
    filter(None, [str(ROOT), os.environ.get("PYTHONPATH")]))}


def kill_once_written(proc: subprocess.Popen, path: Path, min_bytes: int,
                      timeout_s: float = 120.0) -> None:
    """SIGKILL ``proc`` as soon as ``path`` holds ``min_bytes`` (or after
    ``timeout_s``), and reap it."""
    deadline = time.time() + timeout_s
    while time.time() < deadline and (not path.exists() or path.stat().st_size < min_bytes):
        time.sleep(0.05)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()


def descendants(pid: int) -> list[int]:
    """The processes below ``pid`` (psutil if installed, else /proc)."""
    try:
        import psutil
    except ImportError:
        children: dict[int, list[int]] = {}
        for stat in Path("/proc").glob("[0-9]*/stat"):
            try:
                ppid = int(stat.read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
            children.setdefault(ppid, []).append(int(stat.parent.name))
        out, todo = [], [pid]
        while todo:
            kids = children.get(todo.pop(), [])
            out += kids
            todo += kids
        return out
    return [p.pid for p in psutil.Process(pid).children(recursive=True)]


def alive(pid: int) -> bool:
    """Running, and not a zombie waiting for a parent that may never reap it."""
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except (OSError, IndexError):
        return False
    return state not in ("Z", "X")
