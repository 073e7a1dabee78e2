"""The allocator settings that let compute()'s blocks reuse memory instead of faulting in fresh pages.

compute() evaluates large N in blocks (:data:`phantomeos_cli.api.BLOCK`): each block's kernels allocate
the same few ~1 MB arrays and free them.  glibc's malloc serves those from fresh ``mmap`` pages (its
threshold starts at 128 kB and only rises after a freed mapped array of up to 32 MB, never after the
80 MB arrays of N = 1e7) or trims them from the heap top on free (above 2x that threshold), so that
without a setting every block of every call pays first-touch page faults again (counted:
``benchmarks/bench_compute_scale.py``, minor faults per particle).  :func:`keep_block_memory` sets, once
per process, the values glibc's own dynamic rule reaches after freeing one 32 MB array: allocations below
32 MB from the heap, up to 64 MB of freed heap kept for reuse.  Nothing is done on other C libraries, when
the user set ``MALLOC_MMAP_THRESHOLD_`` or ``MALLOC_TRIM_THRESHOLD_`` themselves, or with
``PHANTOM_EOS_MALLOC=0``.

Who calls it: the processes that are phantom-eos's own, never the library on its caller's behalf.  The
``phantom-eos`` entry point (:func:`phantomeos_cli.cli.main.main`) and the run's worker processes
(:func:`phantomeos_cli.executors.worker_init`) call it first thing.  ``compute()``, ``recompute()`` and the
other library functions do not: the setting is process-wide and cannot be taken back (``mallopt`` of
either threshold also switches off glibc's dynamic adjustment of both for the rest of the process), so it
would change how every other package in a notebook or an application allocates, and how much freed
memory each malloc arena keeps (up to 64 MB each, one arena per thread that allocates), for the rest of
that process.  A library user who wants the same reuse (large N called repeatedly, with ``out=``) calls
``phantomeos_cli.memory.keep_block_memory()`` once; without it the values are the same and only the
first-touch page faults of the block temporaries come back (see docs/performance.md).
"""
from __future__ import annotations

import os
import sys

ENV_VAR = "PHANTOM_EOS_MALLOC"
#: glibc's mallopt parameters (malloc.h) and the values set
M_TRIM_THRESHOLD, M_MMAP_THRESHOLD = -1, -3
MMAP_THRESHOLD = 32 << 20
TRIM_THRESHOLD = 64 << 20

_done: bool | None = None


def keep_block_memory() -> bool:
    """Set glibc's mmap and trim thresholds once (see the module docstring); True if they are set."""
    global _done
    if _done is not None:
        return _done
    _done = False
    if (not sys.platform.startswith("linux") or os.environ.get(ENV_VAR, "").strip() == "0"
            or "MALLOC_MMAP_THRESHOLD_" in os.environ or "MALLOC_TRIM_THRESHOLD_" in os.environ):
        return False
    try:
        import ctypes

        libc = ctypes.CDLL(None)
        mallopt = libc.mallopt
    except (OSError, AttributeError):
        return False
    mallopt.argtypes, mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
    _done = bool(mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD)) and bool(mallopt(M_TRIM_THRESHOLD, TRIM_THRESHOLD))
    return _done
