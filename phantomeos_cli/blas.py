"""The BLAS thread pool numpy's library starts when numpy is imported: one thread in phantom-eos's own processes.

numpy's wheels link OpenBLAS, which starts one thread per core as numpy is imported, whether or not anything
calls BLAS.  phantom-eos calls BLAS only on 3 x 3 matrices (``check``'s disc geometry), so those threads do
nothing useful; they cost CPU time in every process (``benchmarks/bench_startup.py`` counts the whole
process's CPU in its stages), which a loaded machine pays in wall time too.  :func:`single_threaded_blas`
sets ``OPENBLAS_NUM_THREADS=1`` before numpy is imported; the user's own value, if set, is kept.

Who calls it: the ``phantom-eos`` program only (:mod:`phantomeos_cli.__main__`, the console script's and
``python -m phantomeos_cli``'s module), before anything imports numpy.  The run's worker processes inherit the
setting through the environment.  The library never calls it for its caller: in a notebook or an application
the thread count of BLAS is that program's choice (as with :mod:`phantomeos_cli.memory`).
"""
from __future__ import annotations

import os
import sys

#: the variables read when the BLAS library is loaded
VARIABLES = ("OPENBLAS_NUM_THREADS",)


def single_threaded_blas() -> bool:
    """Set each of :data:`VARIABLES` the user did not set to 1; False (nothing done) if numpy is already
    imported, since the library has then read its setting."""
    if "numpy" in sys.modules:
        return False
    for name in VARIABLES:
        os.environ.setdefault(name, "1")
    return True
