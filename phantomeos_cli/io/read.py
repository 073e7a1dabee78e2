"""One entry point for every dump format: :func:`read_dump` detects the format from the file's
content and hands it to the native, HDF5 or sarracen reader."""
from __future__ import annotations

import os
import stat
from pathlib import Path

from ..errors import DumpReadError
from .dump import HDF5_MAGIC, Dump


def check_regular_file(path: Path, what: str = "dump") -> None:
    """A one-line error unless ``path`` is an existing regular file: a FIFO would block forever in
    open(), a device or socket is never a dump.  Checked with stat, before anything opens it."""
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise DumpReadError(f"{path}: no such file; check the path (a {what} such as disc_00100)") from None
    except OSError as exc:
        raise DumpReadError(f"{path}: cannot open ({exc.strerror or exc})") from None
    if stat.S_ISDIR(st.st_mode):
        raise DumpReadError(f"{path}: is a directory, not a {what} file")
    if not stat.S_ISREG(st.st_mode):
        kind = ("a FIFO (named pipe)" if stat.S_ISFIFO(st.st_mode) else "a socket" if stat.S_ISSOCK(st.st_mode)
                else "a device" if (stat.S_ISCHR(st.st_mode) or stat.S_ISBLK(st.st_mode)) else "not a regular file")
        raise DumpReadError(f"{path}: is {kind}, not a {what} file; give the {what} itself")


def detect_format(path: Path) -> str:
    """'hdf5' or 'phantom' from the file's first bytes; a one-line error otherwise."""
    check_regular_file(path)
    try:
        with open(path, "rb") as fh:
            head = fh.read(8)
    except FileNotFoundError:
        raise DumpReadError(f"{path}: no such file; check the path (a dump such as disc_00100)") from None
    except IsADirectoryError:
        raise DumpReadError(f"{path}: is a directory, not a dump file") from None
    except OSError as exc:
        raise DumpReadError(f"{path}: cannot open ({exc.strerror})") from None
    if head.startswith(HDF5_MAGIC):
        return "hdf5"
    if len(head) < 8:
        raise DumpReadError(f"{path}: file is empty or truncated ({len(head)} bytes); not a Phantom dump")
    marker = int.from_bytes(head[:4], "little")
    if not 8 <= marker <= 64:
        raise DumpReadError(f"{path}: not a Phantom dump (no Fortran record marker at the start); "
                            f"give a native Phantom dump or its phantom2hdf5 .h5 twin")
    return "phantom"


def read_dump(path, *, columns=None, engine: str = "auto") -> Dump:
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


