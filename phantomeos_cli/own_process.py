"""Whether this process is the phantom-eos program's own (the console script, ``python -m phantomeos_cli``).

Some settings are process-wide and cannot be taken back, so the library never makes them on its caller's
behalf: glibc's allocator thresholds (:mod:`phantomeos_cli.memory`), numba's scan for extension packages,
the lazy loading of two modules numba imports and the garbage collector's freeze after numba's import
(:mod:`phantomeos_cli.eos.backend`).  The program's entry
point (:func:`phantomeos_cli.cli.main.main` with no argv) calls :func:`claim` before it imports numba; the
code that makes such a setting asks :func:`is_own`.  Nothing here imports anything."""
from __future__ import annotations

_own = False


def claim() -> None:
    """Mark this process as the program's own (call before numba is imported)."""
    global _own
    _own = True


def is_own() -> bool:
    return _own
