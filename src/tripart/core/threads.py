"""Blocks of rows on threads: numpy releases the GIL in its array loops, so
independent row blocks of one big array run in parallel on the cores."""

from __future__ import annotations

import itertools
import os
import threading
from collections.abc import Callable, Iterable
from concurrent.futures import ThreadPoolExecutor
from typing import TypeVar

import numpy as np

from .checks import check_count

T = TypeVar("T")

#: below this many rows one thread does the work (threads cost more than they save)
MIN_ROWS = 100_000
#: at most this many threads by default
MAX_WORKERS = 4


def default_workers(n_rows: int) -> int:
    """Threads for ``n_rows`` rows: one below ``MIN_ROWS``, else one per core up to 4."""
    if n_rows < MIN_ROWS:
        return 1
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        cores = os.cpu_count() or 1
    return max(1, min(MAX_WORKERS, cores))


def check_workers(workers: int | None, n_rows: int) -> int:
    """``workers``, or the default for ``n_rows``; ``ValueError`` below 1."""
    return default_workers(n_rows) if workers is None else check_count(workers, "workers", 1)


def blocks(n_rows: int, workers: int) -> list[slice]:
    """``workers`` contiguous slices covering ``range(n_rows)``, in order."""
    bounds = np.linspace(0, n_rows, workers + 1).astype(np.int64)
    return [slice(int(a), int(b)) for a, b in itertools.pairwise(bounds)]


_POOL: tuple[int, ThreadPoolExecutor] | None = None  # (process id, pool)
_LOCK = threading.Lock()
_NAME = "tripart-worker"


def _after_fork() -> None:  # a forked child has none of the pool's threads, and the
    global _POOL, _LOCK  # lock may have been held by one of them at the fork
    _POOL, _LOCK = None, threading.Lock()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_after_fork)


def _pool() -> ThreadPoolExecutor:
    """The process's pool of worker threads, made at first use (and again in a forked
    child, which has none of its parent's threads)."""
    global _POOL
    with _LOCK:
        if _POOL is None or _POOL[0] != os.getpid():
            _POOL = (os.getpid(), ThreadPoolExecutor(MAX_WORKERS, thread_name_prefix=_NAME))
        return _POOL[1]


def run(fn: Callable[[slice], T], parts: Iterable[slice], workers: int) -> list[T]:
    """``[fn(part) for part in parts]``, on ``workers`` threads when more than one: the
    calling thread does the first part, a pool kept for the process the others (no
    threads started per call). Called from a worker thread, it runs the parts in turn."""
    parts = list(parts)
    if workers <= 1 or len(parts) <= 1 or threading.current_thread().name.startswith(_NAME):
        return [fn(p) for p in parts]
    pool = _pool()
    futures = [pool.submit(fn, p) for p in parts[1:]]
    try:
        first = fn(parts[0])
    finally:
        rest = [f.result() for f in futures]  # every part ends before an error propagates
    return [first, *rest]
