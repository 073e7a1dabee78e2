"""Writing an output file atomically, and never over a file of the run.

Every writer (HDF5 columns, native dump copies, PNG plots) goes through :func:`atomic_output`: a
temporary file in the target's folder, renamed onto the target on success and removed on any
error; targets that are inputs, the run's ``.in`` file or another Phantom dump are refused.
"""
from __future__ import annotations

import contextlib
import os
import re
import shutil
import stat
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



#: temporary files of ours being written in this process (removed on any exit path we see)
_LIVE: set = set()
#: our temporary files are named .<target>.<random>.tmp; left behind only by SIGKILL or a crash
TMP_PATTERN = re.compile(r"^\..+\.[A-Za-z0-9_]{8}\.tmp$")
STALE_SECONDS = 24 * 3600


def live_temporaries() -> list:
    """Temporary files being written right now (a signal handler removes them before exiting)."""
    return sorted(_LIVE)


def remove_live_temporaries() -> None:
    for t in list(_LIVE):
        try:
            os.unlink(t)
        except OSError:
            pass
        _LIVE.discard(t)


def remove_stale_temporaries(folder, now: float | None = None) -> list:
    """Remove temporary files of our naming older than a day in ``folder`` (what a SIGKILL leaves);
    returns their names, so the caller can say so."""
    import time

    now = time.time() if now is None else now
    removed = []
    try:
        entries = list(os.scandir(folder))
    except OSError:
        return removed
    for e in entries:
        if TMP_PATTERN.match(e.name) and e.is_file(follow_symlinks=False):
            try:
                if now - e.stat(follow_symlinks=False).st_mtime > STALE_SECONDS:
                    os.unlink(e.path)
                    removed.append(e.name)
            except OSError:
                pass
    return removed


def check_target(out_path: Path, option: str = "-o") -> None:
    """Refuse targets that are not a regular file or a new path: a directory, FIFO, socket or device
    (``-o /dev/null`` as root would otherwise be replaced by a regular file)."""
    try:
        st = os.stat(out_path)
    except FileNotFoundError:
        return
    except OSError as exc:
        raise OutputError(f"{out_path}: cannot use as output ({exc.strerror or exc}); choose another {option}") from None
    if stat.S_ISDIR(st.st_mode):
        raise OutputError(f"{out_path}: is a folder; give a file name, or end the path with / to write into it")
    if not stat.S_ISREG(st.st_mode):
        kind = ("a FIFO" if stat.S_ISFIFO(st.st_mode) else "a socket" if stat.S_ISSOCK(st.st_mode)
                else "a device" if (stat.S_ISCHR(st.st_mode) or stat.S_ISBLK(st.st_mode)) else "not a regular file")
        raise OutputError(f"{out_path}: is {kind}; outputs replace only regular files; choose another {option}")


def check_free_space(out_path, nbytes: int, option: str = "-o") -> None:
    """A one-line error when the output's folder cannot hold ``nbytes`` (where the free space is known)."""
    parent = Path(out_path).parent if str(Path(out_path).parent) else Path(".")
    try:
        free = shutil.disk_usage(parent).free
    except OSError:
        return
    need = int(nbytes * 1.05) + (1 << 16)  # HDF5 metadata and a margin
    if free < need:
        raise OutputError(f"{out_path}: needs about {need / 1e6:.3g} MB but {parent} has {free / 1e6:.3g} MB free; "
                          f"free some space or choose another {option}")


@contextlib.contextmanager
def atomic_output(out_path, inputs=(), *, option: str = "-o"):
    """Context manager for writing ``out_path`` atomically; yields the temporary path to write.

    Never over one of ``inputs`` (paths), a run's .in file or another dump, nor over anything that
    is not a regular file; the folder must exist and have write bits; the temporary file sits in
    the same folder and is renamed onto ``out_path`` on success, removed on any error (Ctrl-C and,
    through the CLI's handler, SIGTERM included).
    """
    out_path = Path(out_path)
    for src in inputs:
        if src is not None and (_same_file(out_path, Path(src)) or out_path.resolve() == Path(src).resolve()):
            raise OutputError(f"{out_path}: refusing to overwrite an input ({Path(src).name}); choose another {option}")
    check_target(out_path, option)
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
    _LIVE.add(tmp)
    try:
        os.close(fd)
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; give the file the mode open() would
        yield Path(tmp)
        os.replace(tmp, out_path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    finally:
        _LIVE.discard(tmp)
