"""The progress bar of a running sweep, on stderr."""
from __future__ import annotations

import sys
import time
from typing import Any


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
        """One more run finished, with ``status`` (``ok`` or ``failed``)."""
        self.done += 1
        self.failed += status != "ok"
        self.draw(force=self.done == self.total)

    def draw(self, force: bool = False) -> None:
        """Redraw the bar (at most every 0.2 s unless ``force``)."""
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
        """End the bar's line."""
        if self.enabled:
            if self.done != self.total:
                self.draw(force=True)
            print(file=self.stream, flush=True)
