"""Writing an output file atomically, and never over a file of the run.

Every writer (HDF5 columns, native dump copies, PNG plots) goes through :func:`atomic_output`: a
temporary file in the target's folder, renamed onto the target on success and removed on any
error; targets that are inputs, the run's ``.in`` file or another Phantom dump are refused.
"""
from __future__ import annotations

import contextlib
import os
import tempfile
from pathlib import Path

from ..errors import OutputError

#: file name suffix of our native-dump copies (``--format phantom``), which may be replaced
NATIVE_COPY_SUFFIX = ".eos"


def _same_file(a: Path, b: Path) -> bool:
    try:
        return a.exists() and b.exists() and os.path.samefile(a, b)
    except OSError:
        return False


def _run_file_kind(path: Path) -> str | None:
    """What an existing file at ``path`` is, if it is a run's file that no output may replace: a
    Phantom .in file, a native Phantom dump (other than our own ``.eos`` copies) or a phantom2hdf5 dump.
    ``-o`` aimed at the run's .in file or at another dump of the run used to overwrite it."""
    if not path.is_file():
        return None
    if path.name.endswith(".in"):
        return "a Phantom parameter (.in) file"
    try:
        with open(path, "rb") as fh:
            head = fh.read(12)
    except OSError:
        return None
    if head.startswith(b"\x89HDF\r\n\x1a\n"):
        try:
            import h5py

            with h5py.File(path, "r") as f:
                if "particles" in f and "header" in f:
                    return "an HDF5 Phantom dump"
        except Exception:  # unreadable HDF5: not a dump we can recognise
            return None
        return None
    if len(head) == 12 and not path.name.endswith(NATIVE_COPY_SUFFIX):
        # the capture pattern: record length 20/24/36/40, then i1 = 60769 (int*4 or int*8, either byte order)
        le, be = (60769).to_bytes(4, "little"), (60769).to_bytes(4, "big")
        for order, i1 in (("little", le), ("big", be)):
            if int.from_bytes(head[:4], order) in (20, 24, 36, 40) and (
                    head[4:8] == i1 or (order == "big" and head[4:12] == b"\0" * 4 + be)):
                return "a Phantom dump"
    return None



@contextlib.contextmanager
def atomic_output(out_path, inputs=(), *, option: str = "-o"):
    """Context manager for writing ``out_path`` atomically; yields the temporary path to write.

    Same rules as :func:`write_h5`: never over one of ``inputs`` (paths), the folder must exist
    and have write bits; the temporary file sits in the same folder and is renamed onto
    ``out_path`` on success, removed on any error.
    """
    out_path = Path(out_path)
    for src in inputs:
        if src is not None and (_same_file(out_path, Path(src)) or out_path.resolve() == Path(src).resolve()):
            raise OutputError(f"{out_path}: refusing to overwrite an input ({Path(src).name}); choose another {option}")
    kind = _run_file_kind(out_path)
    if kind:
        raise OutputError(f"{out_path}: refusing to overwrite {kind}; choose another {option}")
    parent = out_path.parent if str(out_path.parent) else Path(".")
    if not parent.is_dir():
        raise OutputError(f"{out_path}: output folder {parent} does not exist; create it or choose another {option}")
    if parent.stat().st_mode & 0o222 == 0:
        raise OutputError(f"{out_path}: folder {parent} is read-only; write elsewhere with {option}")
    try:
        fd, tmp = tempfile.mkstemp(prefix="." + out_path.name + ".", suffix=".tmp", dir=parent)
    except OSError as exc:
        raise OutputError(f"{out_path}: cannot write in {parent} ({exc.strerror}); choose another {option}") from None
    os.close(fd)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; give the file the mode open() would
    try:
        yield Path(tmp)
        os.replace(tmp, out_path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
