"""A wall-clock guard for tests of inputs that used to hang: the code under
test gets a SIGALRM-raised :class:`Hang` instead of the test waiting for ever."""
from __future__ import annotations

import signal
from contextlib import contextmanager
from typing import Any, Iterator


class Hang(Exception):
    """The guard fired: no result in time."""


@contextmanager
def time_limit(seconds: int) -> Iterator[None]:
    """Raise :class:`Hang` in the block if it runs longer than ``seconds``."""
    def fire(signum: int, frame: Any) -> None:
        raise Hang(f"no result in {seconds} s")

    old = signal.signal(signal.SIGALRM, fire)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)
