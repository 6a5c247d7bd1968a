"""One sweep at a time per output folder: ``DIR/.lock``."""
from __future__ import annotations

from pathlib import Path
from typing import IO

from ..errors import SweepError

#: The lock's file in the output folder.
LOCK_FILE = ".lock"


def hold_lock(out: Path) -> IO[str]:
    """Hold ``DIR/.lock`` while the sweep writes there (released by the kernel
    when this process ends, however it ends; or when the returned file is
    closed). Raises :class:`SweepError` if another sweep holds it."""
    import fcntl

    f = open(out / LOCK_FILE, "w")
    try:
        fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        f.close()
        raise SweepError(f"{out}: another netsim sweep is writing to this folder") from None
    return f
