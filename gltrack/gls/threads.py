"""Two threads for the numerical work of one compile.

The halves of a two-sided banded elimination run as two calls at once (:func:`both`): one in
the calling thread, one in a single worker thread.  Their LAPACK calls
(:mod:`~gltrack.gls.lapack_nogil`) release the GIL, so two cores work at once; the calls share
no data, so the results are the same bits whether they run at once or one after the other.
(The residual product and the residual checks gain nothing from it: split in two they took
0.17 s against 0.15 s and 0.63-0.78 s against 0.73-0.82 s at n = 1e6, bound by memory
bandwidth, not by a core.)  The compiler
allows two (:data:`gltrack.constants.SOLVE_THREADS`), library callers get one unless they
ask, and ``--jobs`` workers use one.
"""

from __future__ import annotations

import threading

__all__ = ["both", "set_threads", "threads"]

_THREADS = [1]
_POOL: list = [None]
_local = threading.local()


def set_threads(n: int) -> int:
    """Allow ``n`` threads (1 or 2) from now on; returns the previous setting."""
    old = _THREADS[0]
    _THREADS[0] = 2 if n >= 2 else 1
    return old


def threads() -> int:
    """The threads allowed (:func:`set_threads`)."""
    return _THREADS[0]


def _pool():
    pool = _POOL[0]
    if pool is None:
        from concurrent.futures import ThreadPoolExecutor  # noqa: PLC0415 - only for long solves

        pool = _POOL[0] = ThreadPoolExecutor(max_workers=1, thread_name_prefix="gltrack-solve",
                                             initializer=_mark_worker)
    return pool


def _mark_worker() -> None:
    _local.worker = True


def both(first, second):
    """``(first(), second())``: ``second`` in the worker thread where two threads are
    allowed, else (or when called from the worker itself) one after the other."""
    if _THREADS[0] < 2 or getattr(_local, "worker", False):
        return first(), second()
    job = _pool().submit(second)
    try:
        a = first()
    finally:
        b = job.result()
    return a, b
