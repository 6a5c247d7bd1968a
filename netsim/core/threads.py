"""The BLAS threads of a run: one by default.

The matrices of a run are small (a 3x3 matrix exponential, 74x214 products
in a QP), far below where a second BLAS thread helps, and on a shared
machine OpenBLAS's threads spin for cores that other processes hold:
measured on a loaded 2-core machine, a 3x3 ``scipy.linalg.expm`` took
600 us of CPU with OpenBLAS's default 2 threads and 34 us pinned to one
(docs/cli.md, netsim run). ``threadpoolctl`` changes the loaded libraries' pools
for the duration of a ``with`` block, after numpy is imported (environment
variables such as ``OPENBLAS_NUM_THREADS`` act only before).
"""
from __future__ import annotations

import os
from contextlib import contextmanager
from typing import Iterator

from threadpoolctl import threadpool_limits

from ..errors import ConfigurationError

#: A run's BLAS threads unless the caller (or ``$NETSIM_BLAS_THREADS``) asks otherwise.
DEFAULT_BLAS_THREADS = 1
#: The environment variable that sets a run's BLAS threads (0: the libraries' own).
BLAS_THREADS_ENV = "NETSIM_BLAS_THREADS"


def run_blas_threads() -> int:
    """A run's BLAS threads: ``$NETSIM_BLAS_THREADS`` if set, else 1."""
    text = os.environ.get(BLAS_THREADS_ENV, "").strip()
    if not text:
        return DEFAULT_BLAS_THREADS
    try:
        n = int(text)
    except ValueError:
        n = -1
    if n < 0:
        raise ConfigurationError(f"{BLAS_THREADS_ENV} must be a count of threads (0: the "
                                 f"libraries' own setting), got {text!r}")
    return n


@contextmanager
def blas_threads(n: int | None = DEFAULT_BLAS_THREADS) -> Iterator[None]:
    """Limit every loaded BLAS library to ``n`` threads inside the block
    (None or 0: leave them as they are)."""
    if not n:
        yield
        return
    with threadpool_limits(limits=n, user_api="blas"):
        yield
