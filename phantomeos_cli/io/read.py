"""One entry point for every dump format: :func:`read_dump` detects the format from the file's
content and hands it to the native, HDF5 or sarracen reader."""
from __future__ import annotations

from pathlib import Path

from ..errors import DumpReadError
from .dump import HDF5_MAGIC, Dump

def detect_format(path: Path) -> str:
    """'hdf5' or 'phantom' from the file's first bytes; a one-line error otherwise."""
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
    names to read at once).  Native dumps: ``engine='auto'`` reads only the arrays used
    (:mod:`phantomeos_cli.phantom_native`; the same result as sarracen, tested) and falls back to
    sarracen for layouts it leaves alone (several MPI blocks); ``'sarracen'`` always uses sarracen,
    which reads every array."""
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


