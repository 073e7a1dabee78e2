"""The one compiled path: every per-particle loop is a numba kernel made with :func:`kernel`.

numba is a declared dependency, so there is no numpy fallback at run time and no switch of our
own.  Kernels are module-level functions compiled with ``cache=True``: the first process compiles
them and writes numba's cache (beside the module, or under ``$NUMBA_CACHE_DIR``); every later
process loads them from it.  Closures or functions built at run time never hit that cache, so
none are used.

Options every kernel gets: ``nogil=True`` (chunks run on threads), ``error_model="numpy"`` (x/0
gives inf or NaN, as Fortran does, instead of raising), no ``fastmath`` (it would change results
against Phantom's gfortran build).

For debugging, numba's own switch ``NUMBA_DISABLE_JIT=1`` runs the same kernels as plain Python
(slowly): the only switch there is.

Independent numpy re-statements of the kernels live in ``tests/oracles/``, where the tests use
them as oracles; they are not on the run-time path.
"""
from __future__ import annotations

from typing import Any, Callable

import numba

#: every dispatcher made by :func:`kernel`, in definition order (for cache statistics)
_KERNELS: list = []

_BASE_OPTIONS = {"cache": True, "nogil": True, "error_model": "numpy"}


def kernel(func: Callable | None = None, *, inline: bool = False, **options: Any):
    """``numba.njit`` with the project's options; ``inline=True`` for small helpers that numba
    inlines into their callers (``inline='always'``).  Usable as ``@kernel`` or ``@kernel(...)``."""

    def deco(f: Callable):
        opts = dict(_BASE_OPTIONS, **options)
        if inline:
            opts["inline"] = "always"
        dispatcher = numba.njit(**opts)(f)
        _KERNELS.append(dispatcher)
        return dispatcher

    return deco(func) if func is not None else deco


def compiled_kernels() -> list:
    """The kernels defined so far (import the EOS modules first: ``registry.load_all()``)."""
    return list(_KERNELS)


def cache_statistics() -> dict:
    """{'hits': n, 'misses': n} summed over every kernel's signatures loaded or compiled in this
    process (numba's dispatcher statistics): a process that loaded everything from the cache has
    misses == 0.  Empty counts when the JIT is disabled."""
    hits = misses = 0
    for d in _KERNELS:
        stats = getattr(d, "stats", None)
        if stats is None:
            continue
        hits += sum(stats.cache_hits.values())
        misses += sum(stats.cache_misses.values())
    return {"hits": hits, "misses": misses}
