"""The one compiled path: every per-particle loop is a numba kernel made with :func:`kernel`.

numba is a declared dependency, so there is no numpy fallback at run time and no switch of our
own.  Kernels are module-level functions compiled with ``cache=True``: the first process compiles
them and writes numba's cache (beside the module, or under ``$NUMBA_CACHE_DIR``); every later
process loads them from it.  Closures or functions built at run time never hit that cache, so
none are used.

Options every kernel gets: ``nogil=True`` (chunks run on threads), ``error_model="numpy"`` (x/0
gives inf or NaN, as Fortran does, instead of raising), no ``fastmath`` (it would change results
against Phantom's gfortran build).

Loading from the cache skips numba's context refresh (:class:`_CacheLoad`): numba's ``load_overload``
installs every typing and lowering registry it has (numba.np.*, and with numba.np.arraymath scipy's
BLAS, which numba imports to check that ``np.dot`` could work) before it reads a cached kernel, although
rebuilding one needs none of them: about half of a fresh small recompute's CPU time
(``benchmarks/bench_startup.py``).  A process that compiles anything still gets them, from numba's
compiler, which refreshes the contexts itself before it types a function.

For debugging, numba's own switch ``NUMBA_DISABLE_JIT=1`` runs the same kernels as plain Python
(slowly): the only switch there is.

Independent numpy re-statements of the kernels live in ``tests/oracles/``, where the tests use
them as oracles; they are not on the run-time path.
"""
from __future__ import annotations

import gc
import os
import sys
import threading
from collections.abc import Callable
from typing import Any

#: modules numba imports at its own import only to look at them, blocked while it imports (see _import_numba)
_SKIPPED_AT_NUMBA_IMPORT = ("scipy", "yaml")
#: modules numba imports at its own import for work a cached kernel's load never does, made lazy while it
#: imports: importlib.metadata (and the email package under it), for the entry points of numba extensions
#: read before a compilation, and numba.experimental (jitclass, a C extension among it), for numba's own
#: API and the registries a compilation installs
_LAZY_AT_NUMBA_IMPORT = ("importlib.metadata", "numba.experimental")


class _LazyFinder:
    """A meta path finder, in place only while numba imports, for :data:`_LAZY_AT_NUMBA_IMPORT`: each is found
    as usual, and its loader wrapped in the standard library's ``importlib.util.LazyLoader``, so the module
    object exists at once and its code runs at the first use of one of its attributes (by anyone, later,
    the same module and the same result).  A name is handled once; one not found this way is left to the
    usual finders."""

    def __init__(self, names):
        self.names = set(names)

    def find_spec(self, name, path, target=None):
        if name not in self.names:
            return None
        self.names.discard(name)
        import importlib.machinery
        import importlib.util

        spec = importlib.machinery.PathFinder.find_spec(name, path)
        if spec is None or spec.loader is None or not hasattr(spec.loader, "exec_module"):
            return None
        spec.loader = importlib.util.LazyLoader(spec.loader)
        return spec


def _import_numba():
    """``import numba``, less two imports it makes only to look, and two it makes for later work deferred:

    - blocked: scipy (its version is checked; numba imports scipy.linalg itself when a kernel needs BLAS) and
      PyYAML (to read a ``.numba_config.yaml`` in the current folder, so it is not blocked when one is
      there): 35 ms of every fresh process by ``python -X importtime`` here. Each is unblocked at once, so a
      later ``import scipy`` works as usual;
    - lazy (:class:`_LazyFinder`): importlib.metadata and numba.experimental, 50-60 ms by
      ``python -X importtime``: the modules are in ``sys.modules`` and load when first used (a compilation
      uses both).

    In the program's own process the garbage collector is also off during the import, and what the import
    built is then frozen (:func:`gc.freeze`): numba's import creates the most objects of a start-up, and
    its cyclic collections (one of them a full one) were 20-25 ms of a 0.5 s recompute of a small dump by
    ``gc.callbacks`` here.  Numba's modules, types and registries live as long as the process, so nothing
    collectable is kept; collection is on again right after.  Not in a library user's process:
    :func:`gc.freeze` would keep the caller's own garbage cycles of the moment too.

    Only while this process has one thread (another thread's import of scipy must not fail), and the lazy
    modules only in the program's own process (:mod:`phantomeos_cli.own_process`): before Python 3.12 the
    first use of a lazy module is not safe from two threads at once, and there the only first use is a
    compilation's, under numba's compiler lock (numba's scan of extension packages, the other user of
    importlib.metadata, is skipped there: :func:`skip_numba_extensions`).  A library user's process imports
    both as numba does.  ``benchmarks/bench_startup.py`` times the whole start-up."""
    if "numba" in sys.modules or threading.active_count() > 1:
        import numba

        return numba
    blocked = [m for m in _SKIPPED_AT_NUMBA_IMPORT if m not in sys.modules]
    if os.path.exists(".numba_config.yaml"):
        blocked = [m for m in blocked if m != "yaml"]
    for m in blocked:
        sys.modules[m] = None  # 'import m' raises ImportError, which numba's import expects and passes
    from ..own_process import is_own

    own = is_own()
    lazy = _LazyFinder(m for m in _LAZY_AT_NUMBA_IMPORT if m not in sys.modules and own)
    collecting = own and gc.isenabled()
    if collecting:
        gc.disable()  # no cyclic collection in the middle of numba's import (below)
    sys.meta_path.insert(0, lazy)
    try:
        import numba
    finally:
        if collecting:
            gc.freeze()  # what exists now lives as long as the process: later collections skip it
            gc.enable()
        try:
            sys.meta_path.remove(lazy)
        except ValueError:
            pass
        for m in blocked:
            if m in sys.modules and sys.modules[m] is None:
                del sys.modules[m]
    return numba


numba = _import_numba()

try:
    from numba.core.caching import FunctionCache as _FunctionCache

    from .nrt_cache import start_runtime
except ImportError:  # another numba layout: its own cache class, refresh included
    _FunctionCache = None

#: every dispatcher made by :func:`kernel`, in definition order (for cache statistics)
_KERNELS: list = []

_BASE_OPTIONS = {"cache": True, "nogil": True, "error_model": "numpy"}


def kernel(func: Callable | None = None, *, inline: bool = False, **options: Any) -> Callable:
    """``numba.njit`` with the project's options; ``inline=True`` for small helpers that numba
    inlines into their callers (``inline='always'``).  Usable as ``@kernel`` or ``@kernel(...)``."""

    def deco(f: Callable):
        opts = dict(_BASE_OPTIONS, **options)
        if inline:
            opts["inline"] = "always"
        dispatcher = numba.njit(**opts)(f)
        _load_without_refresh(dispatcher)
        _KERNELS.append(dispatcher)
        return dispatcher

    return deco(func) if func is not None else deco


if _FunctionCache is not None and hasattr(_FunctionCache, "_load_overload"):
    class _CacheLoad(_FunctionCache):
        """numba's function cache, loading a cached kernel without refreshing the target context first
        (see the module docstring): ``Cache.load_overload`` less its ``target_context.refresh()``, keeping the
        one part of it a loaded kernel needs, the start of numba's runtime (NRT, which allocates arrays; started from
        its object code kept beside the kernels, :mod:`.nrt_cache`).  A
        miss returns None, and numba then compiles, refreshing the contexts in its compiler."""

        def load_overload(self, sig, target_context):
            # numba's runtime (array allocation), which the refresh starts: from its object code kept in the
            # kernels' cache folder (nrt_cache.py), or numba's own start
            start_runtime(target_context, getattr(self, "_cache_path", None))
            with self._guard_against_spurious_io_errors():
                return self._load_overload(sig, target_context)
else:  # pragma: no cover - a numba without these internals keeps its own loading
    _CacheLoad = None


def _load_without_refresh(dispatcher) -> None:
    """Give ``dispatcher`` the :class:`_CacheLoad` cache (same state, one method changed); nothing for
    NUMBA_DISABLE_JIT (a plain function) or a numba whose cache class differs."""
    cache = getattr(dispatcher, "_cache", None)
    if _CacheLoad is not None and type(cache) is _FunctionCache:
        cache.__class__ = _CacheLoad


def skip_numba_extensions() -> None:
    """Do not look for numba extension packages (entry points of group ``numba_extensions``) in this process.

    numba scans every installed distribution's entry points before its first compilation or cache load (28 to
    38 ms with 159 packages installed, measured here).  The kernels here use numpy and math only, so no
    extension changes them; the command line (a process of its own) calls this, a library user's process
    keeps numba's behaviour."""
    try:
        from numba.core import entrypoints
    except ImportError:  # pragma: no cover - another numba layout
        return
    if hasattr(entrypoints, "_already_initialized"):
        entrypoints._already_initialized = True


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
