"""Threads: how many, and running independent pieces of work on them in order.

The compiled kernels release the GIL (``nogil=True``), file reads do too, so particle ranges and
dump chunks run on a thread pool.  Every particle's value depends on that particle alone, so the
results are identical for any thread count (tested).

How many threads: ``threads=`` / ``--threads N`` if given, else ``$PHANTOM_EOS_THREADS``, else every
core this process may run on (``os.sched_getaffinity``, which honours taskset and batch-system CPU
sets; ``os.cpu_count()`` where that does not exist).

A streamed recompute to a file also has a writer thread.  There the count is a ceiling:
:class:`WidthControl` measures what each chunk costs in the compute threads, in the caller and in the
writer, and evaluates the next chunks on as many threads as :func:`best_width` predicts to pay.  When
the write is the slower half (a cheap EOS such as ieos 2), that is one thread.  More threads cannot
shorten the write, and on two cores the second compute thread takes CPU from the writer.
"""
from __future__ import annotations

import os
import statistics
import threading
import time
from collections import deque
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


class _Gate:
    """At most ``limit`` of one call's items running at once, whatever the size of the shared pool (an
    earlier call may have made it larger); once closed, items not yet started are skipped."""

    def __init__(self, limit: int):
        self.limit, self.running, self.closed = max(int(limit), 1), 0, False
        self._cond = threading.Condition()

    def set_limit(self, limit: int) -> None:
        with self._cond:
            self.limit = max(int(limit), 1)
            self._cond.notify_all()

    def close(self) -> None:
        with self._cond:
            self.closed = True
            self._cond.notify_all()

    def wrap(self, func: Callable) -> Callable:
        def run(x):
            with self._cond:
                while not self.closed and self.running >= self.limit:
                    self._cond.wait()
                if self.closed:
                    return None  # the caller stopped: nobody will read this item
                self.running += 1
            try:
                return func(x)
            finally:
                with self._cond:
                    self.running -= 1
                    self._cond.notify_all()
        return run


def map_ordered(func: Callable, items: Sequence, threads: int) -> list:
    """[func(item) for item in items], the items on up to ``threads`` threads; results in order.
    An exception in any item is raised here (the first in order)."""
    if threads <= 1 or len(items) <= 1:
        return [func(x) for x in items]
    gate = _Gate(threads)
    run = gate.wrap(func)
    futures = [_pool(threads).submit(run, x) for x in items]
    try:
        return [f.result() for f in futures]
    finally:
        gate.close()


def imap_ordered(func: Callable, items: Iterable, threads: int, ahead: int | None = None,
                 width: Callable[[], int] | None = None) -> Iterator:
    """func(item) for each item, in order, computed on up to ``threads`` threads with at most
    ``ahead`` (default ``threads + 1``) items in flight: memory stays bounded by that many items, and
    at most ``threads`` of them run at once (the one more is queued, ready for the next free thread).

    ``width``: called before each item is submitted, the number of threads to use now (1 to ``threads``;
    :class:`WidthControl`): at most that many items run at once.  At 1 the item runs in the caller's
    thread, as with ``threads=1``, once the items in flight are done; the order of the results never
    changes.  When the caller stops early, items not yet started are skipped."""
    if threads <= 1:
        for x in items:
            yield func(x)
        return
    pool = _pool(threads)
    gate = _Gate(threads)
    run = gate.wrap(func)
    pending: deque = deque()
    it = iter(items)
    try:
        for x in it:
            k = threads if width is None else min(max(int(width()), 1), threads)
            if k == 1:
                while pending:
                    yield pending.popleft().result()
                yield func(x)
                continue
            gate.set_limit(k)
            pending.append(pool.submit(run, x))
            while len(pending) >= max(ahead or k + 1, 1):
                yield pending.popleft().result()
        while pending:
            yield pending.popleft().result()
    finally:
        gate.close()
        for f in pending:
            f.cancel()


#: the fewest threads whose predicted wall time is within this fraction of the fastest prediction
GAIN = 0.10
#: a run adds threads only where the prediction is at least this fraction faster than its current count
GAIN_UP = 0.25


def predicted_seconds(k: int, compute: float, caller: float, write: float, cores: int) -> float:
    """Wall seconds per chunk of a streamed recompute with ``k`` compute threads, given a chunk's CPU
    seconds in the compute threads (read, density, EOS) and in the caller (statistics, flags), and the
    writer's wall seconds.  With one thread the caller computes; with more, the caller and the writer
    run beside them.  The slowest stage bounds it, and so does the CPU: every thread's seconds over the
    cores they share."""
    if k <= 1:
        return max(compute + caller, write, (compute + caller + write) / max(min(cores, 2), 1))
    return max(compute / k, caller, write, (compute + caller + write) / max(min(cores, k + 2), 1))


def best_width(compute: float, caller: float, write: float, max_width: int, cores: int) -> int:
    """The fewest compute threads (1 to ``max_width``) whose :func:`predicted_seconds` is within
    :data:`GAIN` of the fastest prediction.  A recompute whose write is the slower half gets one thread:
    more cannot shorten the write, and on a machine with as many cores as threads they take CPU from the
    writer (benchmarks/bench_scale.py, ``--ieos 2``)."""
    widths = range(1, max(max_width, 1) + 1)
    t = {k: predicted_seconds(k, compute, caller, write, cores) for k in widths}
    fastest = min(t.values())
    if not fastest == fastest:  # NaN timings: no basis for more than one thread
        return 1
    return next(k for k in widths if t[k] <= (1.0 + GAIN) * fastest)


class WidthControl:
    """How many threads a streamed recompute evaluates chunks on, decided from what its chunks cost.

    Starts at ``start``.  Each chunk's CPU seconds in its compute thread are taken by the function
    :meth:`timed` wraps, the caller's own CPU seconds per chunk are reported by :meth:`handled`, and each
    write's wall seconds by :meth:`written` (from the writer's thread).  CPU time, not wall time, for the
    first two: a thread that waits for a core would otherwise look like work, and more threads would
    look needed the more they crowd the cores.  Once :data:`WINDOW_MIN` of each are known (the first of
    each left out: the first chunk loads the kernels, the first write lays out the file), :meth:`width`
    is :func:`best_width` of the medians of the last :data:`WINDOW`; a count above the current one is
    taken only where it is predicted :data:`GAIN_UP` faster (no flapping on a near tie, and fewer
    threads when in doubt).  ``chunks``: {width: chunks submitted at it}, for ``--profile``."""

    WINDOW = 8
    WINDOW_MIN = 2

    def __init__(self, max_width: int, start: int, cores: int | None = None):
        self.max_width = max(int(max_width), 1)
        self.cores = cores if cores is not None else available_cores()
        self.current = min(max(int(start), 1), self.max_width)
        self._lock = threading.Lock()
        self._counts = {"compute": 0, "caller": 0, "write": 0}
        self._window = {k: deque(maxlen=self.WINDOW) for k in self._counts}
        self.chunks: dict = {}

    def _add(self, stage: str, seconds: float) -> None:
        with self._lock:  # the compute threads and the writer report from their own threads
            self._counts[stage] += 1
            if self._counts[stage] > 1:
                self._window[stage].append(seconds)

    def timed(self, func: Callable) -> Callable:
        """``func``, reporting the CPU seconds of each call (in the thread that makes it) as a chunk's
        compute."""
        def run(x):
            t0 = time.thread_time()
            try:
                return func(x)
            finally:
                self._add("compute", time.thread_time() - t0)
        return run

    def handled(self, cpu_seconds: float) -> None:
        self._add("caller", cpu_seconds)

    def written(self, seconds: float) -> None:
        self._add("write", seconds)

    def width(self) -> int:
        with self._lock:
            window = [list(self._window[k]) for k in ("compute", "caller", "write")]
        if min(len(w) for w in window) >= max(self.WINDOW_MIN, 1):
            med = [statistics.median(w) for w in window]
            want = best_width(*med, self.max_width, self.cores)
            if want < self.current or (
                    want > self.current and predicted_seconds(want, *med, self.cores)
                    <= (1.0 - GAIN_UP) * predicted_seconds(self.current, *med, self.cores)):
                self.current = want
        self.chunks[self.current] = self.chunks.get(self.current, 0) + 1
        return self.current
