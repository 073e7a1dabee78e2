"""Threads: how many, and running independent pieces of work on them in order.

The compiled kernels release the GIL (``nogil=True``), file reads do too, so particle ranges and
dump chunks run on a thread pool.  Every particle's value depends on that particle alone, so the
results are identical for any thread count (tested).

How many threads: ``threads=`` / ``--threads N`` if given, else ``$PHANTOM_EOS_THREADS``, else every
core this process may run on (``os.sched_getaffinity``, which honours taskset and batch-system CPU
sets; ``os.cpu_count()`` where that does not exist).
"""
from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Iterator, Sequence
from concurrent.futures import ThreadPoolExecutor

from .errors import ParameterError

ENV_VAR = "PHANTOM_EOS_THREADS"
#: below this many particles per thread, splitting a compute() call costs more than it gains
MIN_SPLIT = 50_000


def available_cores() -> int:
    try:
        return max(len(os.sched_getaffinity(0)), 1)
    except (AttributeError, OSError):
        return max(os.cpu_count() or 1, 1)


def thread_count(threads: int | None = None) -> int:
    """The number of threads to use (see the module docstring); a one-line error for bad values."""
    if threads is None:
        raw = os.environ.get(ENV_VAR, "").strip()
        if not raw:
            return available_cores()
        where = f"${ENV_VAR}={raw!r}"
        try:
            threads = int(raw)
        except ValueError:
            raise ParameterError(f"{where} is not a whole number of threads; e.g. {ENV_VAR}=2") from None
    else:
        where = f"threads={threads!r}"
    if isinstance(threads, bool) or not isinstance(threads, int) or threads < 1:
        raise ParameterError(f"{where}: give a whole number of threads >= 1")
    return threads


def compute_threads(threads: int | None, split_pays: bool) -> int:
    """Threads for one ``compute()`` call: ``threads`` or ``$PHANTOM_EOS_THREADS`` when given, else every
    core, except 1 where splitting does not pay (the registry's ``thread_split``: kernels of a few ns
    per particle, memory-bound, whose split, thread hand-off and concatenation of every output cost
    more than the kernel; benchmarks/bench_vs_phantom.py, column 'ours 2 thr': ieos 2 three times
    slower on two threads, ieos 20 nearly twice as fast).  A dump's streamed recompute runs whole
    chunks on the threads instead."""
    if threads is None and not os.environ.get(ENV_VAR, "").strip() and not split_pays:
        return 1
    return thread_count(threads)


def split_range(n: int, parts: int) -> list[tuple[int, int]]:
    """[0, n) cut into ``parts`` contiguous ranges of near-equal size (no empty ones)."""
    parts = max(1, min(parts, n))
    step, extra = divmod(n, parts)
    out, a = [], 0
    for i in range(parts):
        b = a + step + (1 if i < extra else 0)
        out.append((a, b))
        a = b
    return out


_POOL: ThreadPoolExecutor | None = None
_POOL_SIZE = 0


def _pool(threads: int) -> ThreadPoolExecutor:
    global _POOL, _POOL_SIZE
    if _POOL is None or _POOL_SIZE < threads:
        if _POOL is not None:
            _POOL.shutdown(wait=False)
        _POOL = ThreadPoolExecutor(max_workers=threads, thread_name_prefix="phantom-eos")
        _POOL_SIZE = threads
    return _POOL


def map_ordered(func: Callable, items: Sequence, threads: int) -> list:
    """[func(item) for item in items], the items on up to ``threads`` threads; results in order.
    An exception in any item is raised here (the first in order)."""
    if threads <= 1 or len(items) <= 1:
        return [func(x) for x in items]
    futures = [_pool(threads).submit(func, x) for x in items]
    return [f.result() for f in futures]


def imap_ordered(func: Callable, items: Iterable, threads: int, ahead: int | None = None) -> Iterator:
    """func(item) for each item, in order, computed on up to ``threads`` threads with at most
    ``ahead`` (default ``threads + 1``) items in flight: memory stays bounded by that many items."""
    if threads <= 1:
        for x in items:
            yield func(x)
        return
    ahead = max(ahead or threads + 1, 1)
    pool = _pool(threads)
    pending: list = []
    it = iter(items)
    try:
        for x in it:
            pending.append(pool.submit(func, x))
            if len(pending) >= ahead:
                yield pending.pop(0).result()
        while pending:
            yield pending.pop(0).result()
    finally:
        for f in pending:
            f.cancel()
