"""Opening input files so that nothing blocks: anything but a regular file (a FIFO would block
forever in open(), a device or socket is never a dump or a .in file) is refused before it is
opened, and again on the open descriptor."""
from __future__ import annotations

import io
import os
import stat
from pathlib import Path

from ..errors import DumpReadError


def _kind(mode: int) -> str:
    return ("a FIFO (named pipe)" if stat.S_ISFIFO(mode) else "a socket" if stat.S_ISSOCK(mode)
            else "a device" if (stat.S_ISCHR(mode) or stat.S_ISBLK(mode)) else "not a regular file")


def _missing_hint(path: Path, what: str) -> str:
    """What to check for a path that does not exist: a missing folder, the nearest name in the folder,
    or an example name (never the rejected name itself)."""
    import difflib

    parent = path.parent
    if not parent.is_dir():
        return f"the folder {parent} does not exist either; check the path"
    try:
        names = sorted(e.name for e in os.scandir(parent) if not e.name.startswith("."))[:10000]
    except OSError:
        names = []
    close = difflib.get_close_matches(path.name, names, n=1, cutoff=0.75)
    if close and close[0] != path.name:
        return f"did you mean {parent / close[0]}?"
    example = {"dump": "disc_00100"}.get(what, "disc.in" if ".in" in what else "")
    return f"check the path (a {what}" + (f" such as {example})" if example and example != path.name else ")")


def check_regular_file(path: Path, what: str = "dump", error: type[Exception] = DumpReadError) -> None:
    """A one-line error unless ``path`` is an existing regular file: a FIFO would block forever in
    open(), a device or socket is never a dump.  Checked with stat, before anything opens it."""
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise error(f"{path}: no such file; {_missing_hint(Path(path), what)}") from None
    except OSError as exc:
        raise error(f"{path}: cannot open ({exc.strerror or exc})") from None
    if stat.S_ISDIR(st.st_mode):
        raise error(f"{path}: is a directory, not a {what} file")
    if not stat.S_ISREG(st.st_mode):
        raise error(f"{path}: is {_kind(st.st_mode)}, not a {what} file; give the {what} itself")


def open_regular(path: str | os.PathLike, what: str = "dump",
                 error: type[Exception] = DumpReadError) -> io.BufferedReader:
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
