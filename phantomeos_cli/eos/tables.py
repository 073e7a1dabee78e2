"""Finding and caching Phantom's EOS table files (the EOS whose registry entry names tables).

Search order: the directory given explicitly (``--tables DIR`` or ``compute(..., tables=DIR)``),
then ``$PHANTOM_EOS_TABLES``, then folders a model names from the run's parameters, then the run's
own folder (the dump's; Phantom looks in the folder it runs in first), then ``$PHANTOM_DIR``
(the Phantom checkout Phantom itself searches, ``$PHANTOM_DIR/data/eos/<sub>``).  Each base may
be a Phantom checkout's root (``data/eos/<sub>`` below it), its ``data/eos`` folder
(``<sub>`` below it), or the folder holding the files itself.
"""
from __future__ import annotations

import contextlib
import contextvars
import os
import threading
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import TypeVar

from ..errors import TableNotFoundError

ENV_VAR = "PHANTOM_EOS_TABLES"

_cache: dict = {}
_lock = threading.Lock()
_run_dirs: contextvars.ContextVar = contextvars.ContextVar("phantom_eos_run_dirs", default=())

_T = TypeVar("_T")


@contextlib.contextmanager
def run_directories(dirs: Iterable[str | os.PathLike | None]) -> Iterator[None]:
    """Within this block, also search ``dirs`` (e.g. the dump's folder) after the explicit places."""
    token = _run_dirs.set(tuple(Path(d) for d in dirs if d))
    try:
        yield
    finally:
        _run_dirs.reset(token)


def search_bases(tables_dir: str | os.PathLike | None = None, extra_dirs: Iterable = ()) -> list[Path]:
    """The base folders, in search order: explicit, $PHANTOM_EOS_TABLES, extra, run folder, $PHANTOM_DIR."""
    bases = []
    if tables_dir:
        bases.append(Path(tables_dir).expanduser())
    if os.environ.get(ENV_VAR):
        bases.append(Path(os.environ[ENV_VAR]).expanduser())
    bases.extend(Path(d).expanduser() for d in extra_dirs if d)
    bases.extend(_run_dirs.get())
    if os.environ.get("PHANTOM_DIR"):
        bases.append(Path(os.environ["PHANTOM_DIR"]).expanduser())
    return list(dict.fromkeys(bases))


def candidate_dirs(subdir: str, tables_dir: str | os.PathLike | None = None, extra_dirs: Iterable = ()) -> list[Path]:
    """Every folder to look in, in order, without duplicates: each base, and its <sub>, data/eos/<sub>
    and eos/<sub> below it."""
    out = []
    for b in search_bases(tables_dir, extra_dirs):
        for d in (b, b / subdir, b / "data" / "eos" / subdir, b / "eos" / subdir):
            if d not in out:
                out.append(d)
    return out


def find_tables(ieos: int, filenames: Iterable[str], subdir: str, tables_dir: str | os.PathLike | None = None,
                extra_dirs: Iterable = ()) -> Path:
    """The first folder holding every one of ``filenames``; a one-line error otherwise."""
    names = list(filenames)
    dirs = candidate_dirs(subdir, tables_dir, extra_dirs)
    for d in dirs:
        if all((d / f).is_file() for f in names):
            return d
    searched = ", ".join(str(d) for d in dirs) or "nowhere (no folder given)"
    raise TableNotFoundError(
        f"ieos={ieos} needs table file(s) {', '.join(names)} (Phantom's data/eos/{subdir}); searched: {searched}; "
        f"point at them with --tables DIR or {ENV_VAR}=DIR (a Phantom checkout, its data/eos, or the folder itself)")


def cached(path: str | os.PathLike, loader: Callable[[Path], _T]) -> _T:
    """Load a table once per process (keyed by path, size and mtime)."""
    from ..io.atomic import note_input

    path = Path(path)
    st = path.stat()
    note_input(path)  # an input: no output of this process may replace it
    key = (str(path.resolve()), st.st_size, st.st_mtime_ns, loader.__module__, loader.__qualname__)
    with _lock:
        if key not in _cache:
            _cache[key] = loader(path)
        return _cache[key]


def clear_cache() -> None:
    with _lock:
        _cache.clear()
