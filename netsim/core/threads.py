"""The BLAS threads of a run: one by default.

The matrices of a run are small (a 3x3 matrix exponential, 74x214 products
in a QP), far below where a second BLAS thread helps, and on a shared
machine OpenBLAS's threads spin for cores that other processes hold:
measured on a loaded 2-core machine, a 3x3 ``scipy.linalg.expm`` took
600 us of CPU with OpenBLAS's default 2 threads and 34 us pinned to one
(docs/performance.md). ``threadpoolctl`` changes the loaded libraries' pools
for the duration of a ``with`` block, after numpy is imported (environment
variables such as ``OPENBLAS_NUM_THREADS`` act only before).
"""
from __future__ import annotations

from contextlib import contextmanager
from typing import Iterator

from threadpoolctl import threadpool_limits

#: A run's BLAS threads unless the caller asks otherwise.
DEFAULT_BLAS_THREADS = 1


@contextmanager
def blas_threads(n: int | None = DEFAULT_BLAS_THREADS) -> Iterator[None]:
    """Limit every loaded BLAS library to ``n`` threads inside the block
    (None or 0: leave them as they are)."""
    if not n:
        yield
        return
    with threadpool_limits(limits=n, user_api="blas"):
        yield
