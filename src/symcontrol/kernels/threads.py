"""Running a compiled kernel over a range on several threads.

The heavy kernels are plain ``@njit(nogil=True)`` functions over ``[begin, end)``;
this module splits the range over ``NUMBA_NUM_THREADS`` Python threads. While a
kernel runs it holds no GIL, so the threads run truly in parallel. Compared with
``prange`` this costs the same at run time and far less compilation (numba's
parallel lowering adds seconds per kernel to the first run).
"""

from __future__ import annotations

from symcontrol.kernels import startup  # noqa: F401  (numba's registries, loaded lean, before any kernel)

import os
import threading
from concurrent.futures import ThreadPoolExecutor
from typing import Callable

import numba

__all__ = ["n_threads", "run_split"]

_pool: ThreadPoolExecutor | None = None


def _forget_pool() -> None:
    # A forked child inherits the pool object but not its worker threads.
    global _pool
    _pool = None


os.register_at_fork(after_in_child=_forget_pool)


def n_threads() -> int:
    return max(1, int(numba.config.NUMBA_NUM_THREADS))


def _executor() -> ThreadPoolExecutor:
    global _pool
    if _pool is None:
        _pool = ThreadPoolExecutor(max_workers=n_threads(), thread_name_prefix="symcontrol")
    return _pool


def run_split(kernel: Callable, n_items: int, *args, min_items: int = 2048, balance: int = 1) -> None:
    """Call ``kernel(begin, end, *args)`` on consecutive slices covering ``range(n_items)``.

    ``balance`` slices per thread (more when the work per item varies, e.g. avoided
    cells that cost nothing), taken by the threads as they become free; the calling
    thread works too. Below ``min_items`` the whole range runs on the calling thread.
    """
    threads = n_threads()
    if threads == 1 or n_items < min_items:
        kernel(0, n_items, *args)
        return
    pieces = max(threads, min(threads * max(1, balance), n_items // max(1, min_items // 4) or 1))
    bounds = [n_items * k // pieces for k in range(pieces + 1)]
    if pieces == threads:
        futures = [_executor().submit(kernel, bounds[k], bounds[k + 1], *args) for k in range(threads - 1)]
        kernel(bounds[-2], bounds[-1], *args)
        for f in futures:
            f.result()
        return
    queue = iter(range(pieces))
    lock = threading.Lock()

    def worker() -> None:
        while True:
            with lock:
                k = next(queue, None)
            if k is None:
                return
            kernel(bounds[k], bounds[k + 1], *args)

    futures = [_executor().submit(worker) for _ in range(threads - 1)]
    worker()
    for f in futures:
        f.result()
