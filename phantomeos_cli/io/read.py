"""One entry point for every dump format: :func:`read_dump` detects the format from the file's
content and hands it to the native, HDF5 or sarracen reader."""
from __future__ import annotations

import os
from collections.abc import Iterable
from pathlib import Path

from ..errors import DumpReadError
from .dump import HDF5_MAGIC, Dump
from .files import check_regular_file, open_regular  # noqa: F401 - check_regular_file re-exported


def detect_format(path: Path) -> str:
    """'hdf5' or 'phantom' from the file's first bytes; a one-line error otherwise."""
    try:
        with open_regular(path) as fh:
            head = fh.read(8)
    except OSError as exc:
        if isinstance(exc, DumpReadError):
            raise
        raise DumpReadError(f"{path}: cannot read ({exc.strerror or exc})") from None
    if head.startswith(HDF5_MAGIC):
        return "hdf5"
    if len(head) < 8:
        raise DumpReadError(f"{path}: file is empty or truncated ({len(head)} bytes); not a Phantom dump")
    marker = int.from_bytes(head[:4], "little")
    if not 8 <= marker <= 64:
        raise DumpReadError(f"{path}: not a Phantom dump (no Fortran record marker at the start); "
                            f"give a native Phantom dump or its phantom2hdf5 .h5 twin")
    return "phantom"


def read_dump(path: str | os.PathLike, *, columns: Iterable[str] | None = None, engine: str = "auto") -> Dump:
    """Read a native or HDF5 Phantom dump.  Columns are read lazily, on first use (``columns``:
    names to read at once), and :meth:`Dump.chunks` reads rows chunk by chunk.  Native dumps:
    ``engine='auto'`` is :mod:`.native` (every layout Phantom writes: MPI blocks, subrecords; the
    same arrays as sarracen, tested); ``'sarracen'`` reads everything with sarracen (a reference for
    tests; its row labels restart in each MPI block, so ``index`` is wrong for MPI dumps there)."""
    path = Path(path)
    fmt = detect_format(path)
    if fmt == "hdf5":
        from .hdf5 import read_hdf5_dump

        return read_hdf5_dump(path, columns=columns)
    if engine not in ("auto", "sarracen"):
        raise ValueError(f"engine must be 'auto' or 'sarracen', not {engine!r}")
    if engine == "auto":
        from .native import NotHandled, read_native

        try:
            return read_native(path, columns=columns)
        except NotHandled:
            pass
    from .sarracen_reader import read_with_sarracen

    return read_with_sarracen(path)


