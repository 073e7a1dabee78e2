"""numba's runtime (NRT) started from compiled code kept beside the kernel cache, instead of compiled anew.

Every numba process that runs a compiled function first starts NRT (``rtsys.initialize``): it registers the C
helpers of numba's runtime and compiles a small LLVM module (reference counting, the memory-info helpers) with
the JIT.  That compilation is 30-70 ms of every fresh ``phantom-eos`` process, about a tenth of a small
recompute (``benchmarks/bench_startup.py``), and its result is the same every time on one machine.

:func:`start_runtime` does what ``rtsys.initialize`` does, except that the module's object code is kept in a
file in numba's cache folder of our kernels (``nrt-<key>.nbo``) by the first process and loaded by the later
ones, exactly as numba loads a cached kernel (``CodeLibrary.serialize_using_object_code`` and
``unserialize_library``).  The key names everything the code depends on: numba's and llvmlite's versions, the
target (triple, CPU name and features: numba's own cache key for kernels), the optimisation level and NRT's
debug switch.  The file is written atomically and never required: a folder that cannot be written, a file
that cannot be read, or any numba whose internals differ from these gets numba's own ``rtsys.initialize``.
"""
from __future__ import annotations

import hashlib
import os
import pickle
import tempfile
from typing import Any

_PREFIX = "nrt-"
_SUFFIX = ".nbo"


def _key(ctx: Any) -> str:
    import llvmlite
    import numba
    from numba.core import config

    parts = (numba.__version__, llvmlite.__version__, ctx.codegen().magic_tuple(), str(config.OPT),
             int(config.DEBUG_NRT), int(config.NRT_STATS))
    return hashlib.sha1(repr(parts).encode()).hexdigest()[:20]


def cache_file(ctx: Any, folder: str) -> str:
    """The file that holds the runtime's object code for this numba, llvmlite and target in ``folder``."""
    return os.path.join(folder, f"{_PREFIX}{_key(ctx)}{_SUFFIX}")


def start_runtime(ctx: Any, folder: str | None) -> str:
    """Start numba's runtime for target context ``ctx`` (numba's CPU context; nothing if it is started);
    returns how: 'started' (already), 'loaded' (from ``folder``), 'compiled' (and saved there when it can be)
    or 'numba' (numba's own ``rtsys.initialize``, when anything here does not apply)."""
    from numba.core.compiler_lock import global_compiler_lock
    from numba.core.runtime import rtsys

    if rtsys._init:
        return "started"
    with global_compiler_lock:  # rtsys.initialize holds it: kernels load on worker threads
        if rtsys._init:
            return "started"
        try:
            how = _start(ctx, folder, rtsys)
        except Exception:  # noqa: BLE001 - another numba's internals: its own start, below
            how = None
        if how is None or not rtsys._init:
            rtsys.initialize(ctx)
            return "numba"
        return how


def _start(ctx, folder, rtsys) -> str | None:
    from llvmlite import binding as ll
    from numba.core import config
    from numba.core.runtime import _nrt_python as _nrt
    from numba.core.runtime import nrtdynmod

    needed = (hasattr(rtsys, "_init"), hasattr(type(rtsys), "library"), hasattr(nrtdynmod, "create_nrt_module"),
              hasattr(_nrt, "c_helpers"))
    if not all(needed):
        return None
    path = cache_file(ctx, folder) if folder else None
    data = None
    if path is not None:
        try:
            with open(path, "rb") as f:
                data = pickle.load(f)
        except (OSError, pickle.UnpicklingError, EOFError, ValueError, TypeError):
            data = None
    if config.NRT_STATS:
        _nrt.memsys_enable_stats()
    for name, address in _nrt.c_helpers.items():  # numba's C helpers, under the names the IR calls
        ll.add_symbol(name if name.startswith("_") else "NRT_" + name, address)
    library = None
    if data is not None:
        try:
            library = ctx.codegen().unserialize_library(data)
            how = "loaded"
        except Exception:  # noqa: BLE001 - a damaged file: compile instead
            library = None
    if library is None:
        ir_mod, library = nrtdynmod.create_nrt_module(ctx)
        library.enable_object_caching()
        library.add_ir_module(ir_mod)
        library.finalize()
        how = "compiled"
        if path is not None:
            _save(path, library.serialize_using_object_code())
    rtsys._library = library
    rtsys._init = True
    return how


def _save(path: str, payload) -> None:
    """Write ``payload`` to ``path`` atomically (a temporary file in the same folder, then a rename); nothing
    if the folder cannot be written."""
    folder = os.path.dirname(path)
    tmp = None
    try:
        os.makedirs(folder, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=".nrt-", suffix=".tmp", dir=folder)
        with os.fdopen(fd, "wb") as f:
            pickle.dump(payload, f, protocol=pickle.HIGHEST_PROTOCOL)
        os.replace(tmp, path)
        tmp = None
    except OSError:
        pass
    finally:
        if tmp is not None:
            try:
                os.unlink(tmp)
            except OSError:
                pass
