"""One entry point for every dump format: :func:`read_dump` detects the format from the file's
content and hands it to the native, HDF5 or sarracen reader."""
from __future__ import annotations

import os
import stat
from pathlib import Path

from ..errors import DumpReadError
from .dump import HDF5_MAGIC, Dump


def _kind(mode: int) -> str:
    return ("a FIFO (named pipe)" if stat.S_ISFIFO(mode) else "a socket" if stat.S_ISSOCK(mode)
            else "a device" if (stat.S_ISCHR(mode) or stat.S_ISBLK(mode)) else "not a regular file")


def check_regular_file(path: Path, what: str = "dump", error=DumpReadError) -> None:
    """A one-line error unless ``path`` is an existing regular file: a FIFO would block forever in
    open(), a device or socket is never a dump.  Checked with stat, before anything opens it."""
    try:
        st = os.stat(path)
    except FileNotFoundError:
        example = "disc_00100" if what == "dump" else "disc.in"
        raise error(f"{path}: no such file; check the path (a {what} such as {example})") from None
    except OSError as exc:
        raise error(f"{path}: cannot open ({exc.strerror or exc})") from None
    if stat.S_ISDIR(st.st_mode):
        raise error(f"{path}: is a directory, not a {what} file")
    if not stat.S_ISREG(st.st_mode):
        raise error(f"{path}: is {_kind(st.st_mode)}, not a {what} file; give the {what} itself")


def open_regular(path, what: str = "dump", error=DumpReadError):
    """``open(path, 'rb')`` that cannot hang: refused up front unless a regular file, then opened
    without blocking (O_NONBLOCK: a FIFO put there after the check does not wait for a writer) and
    checked again on the open descriptor."""
    path = Path(path)
    check_regular_file(path, what, error)
    try:
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise error(f"{path}: no such file (removed while being read?)") from None
    except OSError as exc:
        raise error(f"{path}: cannot open ({exc.strerror or exc})") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise error(f"{path}: is {_kind(st.st_mode)}, not a {what} file; give the {what} itself")
        if hasattr(os, "set_blocking"):
            os.set_blocking(fd, True)
        return os.fdopen(fd, "rb")
    except BaseException:
        os.close(fd)
        raise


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


