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
from collections.abc import Iterable, Iterator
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
#: other files this process has read as inputs (EOS tables): no output may replace them
_READ_INPUTS: set = set()
#: every input noted, in order, repeats included (a run takes the part of one dump: the tables it read)
READ_LOG: list = []


def note_input(path: str | os.PathLike) -> None:
    """Record ``path`` (an EOS table, ...) as an input of this process: :func:`atomic_output` refuses to
    rename an output onto it (``-o`` aimed at the table the run reads replaced the table)."""
    try:
        _READ_INPUTS.add(str(Path(path).resolve()))
        READ_LOG.append(str(Path(path).resolve()))
    except OSError:
        pass


def _noted_input(out_path: Path) -> bool:
    try:
        return bool(_READ_INPUTS) and str(out_path.resolve()) in _READ_INPUTS
    except OSError:
        return False
#: our temporary files are named .<target>.phantom-eos-<8 random characters>.tmp (the marker is ours: a
#: bare .<name>.<8 characters>.tmp, e.g. .thesis.20251201.tmp, may be anyone's); left behind only by SIGKILL
#: or a crash
TMP_MARKER = "phantom-eos-"
TMP_PATTERN = re.compile(r"^\..+\." + TMP_MARKER + r"[A-Za-z0-9]{8}\.tmp$")
STALE_SECONDS = 24 * 3600


class Interrupted(BaseException):
    """SIGINT or SIGTERM, raised in the main thread by the CLI's and the batch's handlers (a
    BaseException, so that every ``finally`` and atomic write cleans up on the way out)."""

    def __init__(self, signame: str):
        super().__init__(signame)
        self.signame = signame


#: stop signals received (their names), kept until the run that asked for them has stopped.  The
#: batch's handlers only note the first signal (no exception raised at an arbitrary point: that
#: left a lock of concurrent.futures held, or a new pool thread unregistered, and the process hung
#: at exit; and Python ignores exceptions raised inside ``__del__`` and weakref callbacks, so a
#: Ctrl-C landing in h5py's WeakValueDictionary was lost); the work stops at its next check
#: (:func:`raise_if_stopped`: every chunk written, every dump done, every 0.25 s of waiting).
_STOP: list = []
#: every stop signal this process received (never cleared: the entry point exits hard after one)
_SEEN: list = []


def request_stop(signame: str) -> int:
    """Note a stop signal; returns how many have come (a second one may stop at once)."""
    _STOP.append(signame)
    _SEEN.append(signame)
    return len(_STOP)


def signals_seen() -> list:
    return list(_SEEN)


def stop_count() -> int:
    """How many stop signals have come since the last :func:`clear_stop` (a second one stops at once)."""
    return len(_STOP)


def stop_requested() -> str | None:
    return _STOP[0] if _STOP else None


def clear_stop() -> None:
    _STOP.clear()


def raise_if_stopped() -> None:
    """Raise :class:`Interrupted` at a safe point if a stop signal has come."""
    if _STOP:
        raise Interrupted(_STOP[0])


def install_unraisable_hook() -> None:
    """Exceptions Python cannot raise (in ``__del__``, weakref callbacks, finalizers) are printed
    with a traceback by default: a Ctrl-C landing there printed 'Exception ignored in: ...
    Traceback'.  A stop signal there is remembered (the batch stops at its next check) and said
    nothing of; anything else becomes one warning line on stderr."""
    import sys

    def hook(u):
        exc = u.exc_value
        if isinstance(exc, (Interrupted, KeyboardInterrupt)):
            request_stop(exc.signame if isinstance(exc, Interrupted) else "SIGINT")
            return
        from ..errors import one_line

        where = getattr(u.object, "__qualname__", None) or type(u.object).__name__
        try:
            sys.stderr.write(f"warning: an error was ignored in {where} ({type(exc).__name__}: "
                             f"{one_line(str(exc))[:200]}); please report it (--debug shows the traceback)\n")
        except Exception:  # noqa: BLE001 - stderr gone
            pass

    sys.unraisablehook = hook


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


def remove_stale_temporaries(folder: str | os.PathLike, now: float | None = None) -> list:
    """Remove temporary files that can only be ours, older than a day, in ``folder`` (what a SIGKILL
    leaves): our name with its marker (:data:`TMP_PATTERN`), a regular file, owned by this user.
    Returns their names, so the caller can say so.  Younger ones may belong to a run still going;
    anything else (another program's ``.X.12345678.tmp``, another user's file) is never touched."""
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
                st = e.stat(follow_symlinks=False)
                if hasattr(os, "getuid") and st.st_uid != os.getuid():
                    continue  # another user's: not ours to remove
                if now - st.st_mtime > STALE_SECONDS:
                    os.unlink(e.path)
                    removed.append(e.name)
            except OSError:
                pass
    return removed


def _kind(mode: int) -> str:
    return ("a FIFO (named pipe)" if stat.S_ISFIFO(mode) else "a socket" if stat.S_ISSOCK(mode)
            else "a device" if (stat.S_ISCHR(mode) or stat.S_ISBLK(mode)) else "not a regular file")


def check_target(out_path: str | os.PathLike, option: str = "-o") -> None:
    """Refuse targets that are not a regular file or a new path: a directory, FIFO, socket or device
    (``-o /dev/null`` as root would otherwise be replaced by a regular file), and paths ending in a
    separator (a folder: the caller turns those into folder/NAME)."""
    text = os.fspath(out_path)
    if text.endswith(("/", os.sep)):
        raise OutputError(f"{text}: ends with '/', so it names a folder; give a file name, or let the command "
                          f"write into the folder (recompute: -o FOLDER/)")
    try:
        st = os.stat(out_path)
    except FileNotFoundError:
        return
    except OSError as exc:
        raise OutputError(f"{out_path}: cannot use as output ({exc.strerror or exc}); "
                          f"choose another {option}") from None
    if stat.S_ISDIR(st.st_mode):
        raise OutputError(f"{out_path}: is a folder; give a file name, or end the path with / to write into it")
    if not stat.S_ISREG(st.st_mode):
        raise OutputError(f"{out_path}: is {_kind(st.st_mode)}; outputs replace only regular files; "
                          f"choose another {option}")


#: bytes added to every free-space estimate (HDF5 superblock, object headers, attributes)
SPACE_MARGIN = 1 << 16


def check_free_space(out_path: str | os.PathLike, nbytes: int, option: str = "-o") -> None:
    """A one-line error when the output's folder cannot hold ``nbytes`` (where the free space is known)."""
    parent = Path(out_path).parent if str(Path(out_path).parent) else Path(".")
    try:
        free = shutil.disk_usage(parent).free
    except OSError:
        return
    need = int(nbytes * 1.05) + SPACE_MARGIN
    if free < need:
        raise OutputError(f"{out_path}: needs about {need / 1e6:.3g} MB but {parent} has {free / 1e6:.3g} MB free; "
                          f"free some space or choose another {option}")


def reserve_space(fd: int, nbytes: int, out_path: str | os.PathLike, option: str = "-o") -> bool:
    """Allocate ``nbytes`` for the open temporary file ``fd`` now (posix_fallocate), so that a disk
    that fills up while we write fails here, in one line, and not half-way through a write; returns
    False where the file system cannot reserve space (nothing is then promised)."""
    if nbytes <= 0 or not hasattr(os, "posix_fallocate"):
        return False
    try:
        os.posix_fallocate(fd, 0, int(nbytes))
    except OSError as exc:
        import errno

        if exc.errno in (errno.ENOSPC, errno.EDQUOT, errno.EFBIG):
            raise OutputError(f"{out_path}: cannot reserve {nbytes / 1e6:.3g} MB ({exc.strerror}); free some space "
                              f"or choose another {option}") from None
        return False  # EOPNOTSUPP, EINVAL...: this file system does not preallocate
    return True


def _new_temporary(out_path: Path, parent: Path, option: str) -> str:
    """Create our temporary file for ``out_path`` (mode as open() would give), registered as live
    *before* it exists, so that a signal arriving at any moment finds it."""
    import secrets
    import string

    alphabet = string.ascii_letters + string.digits
    umask = os.umask(0)
    os.umask(umask)
    for _ in range(100):
        tmp = str(parent / f".{out_path.name}.{TMP_MARKER}{''.join(secrets.choice(alphabet) for _ in range(8))}.tmp")
        _LIVE.add(tmp)
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0), 0o666 & ~umask)
        except FileExistsError:
            _LIVE.discard(tmp)
            continue
        except OSError as exc:
            _LIVE.discard(tmp)
            raise OutputError(f"{out_path}: cannot write in {parent} ({exc.strerror}); "
                              f"choose another {option}") from None
        os.close(fd)
        return tmp
    raise OutputError(f"{out_path}: cannot create a temporary file in {parent}; choose another {option}")


@contextlib.contextmanager
def atomic_output(out_path: str | os.PathLike, inputs: Iterable[str | os.PathLike | None] = (), *,
                  option: str = "-o") -> Iterator[Path]:
    """Context manager for writing ``out_path`` atomically; yields the temporary path to write.

    Never over one of ``inputs`` (paths), a run's .in file or another dump, nor over anything that
    is not a regular file (checked again just before the rename); the folder must exist and have
    write bits; the temporary file sits in the same folder and is renamed onto ``out_path`` on
    success, removed on any error (Ctrl-C and, through the CLI's handler, SIGTERM included).
    """
    check_target(out_path, option)
    out_path = Path(out_path)
    for src in inputs:
        if src is not None and (_same_file(out_path, Path(src)) or out_path.resolve() == Path(src).resolve()):
            raise OutputError(f"{out_path}: refusing to overwrite an input ({Path(src).name}); choose another {option}")
    kind = _run_file_kind(out_path)
    if kind:
        raise OutputError(f"{out_path}: refusing to overwrite {kind}; choose another {option}")
    if _noted_input(out_path):
        raise OutputError(f"{out_path}: refusing to overwrite an EOS table this run reads; choose another {option}")
    parent = out_path.parent if str(out_path.parent) else Path(".")
    if not parent.is_dir():
        raise OutputError(f"{out_path}: output folder {parent} does not exist; create it or choose another {option}")
    if parent.stat().st_mode & 0o222 == 0:
        raise OutputError(f"{out_path}: folder {parent} is read-only; write elsewhere with {option}")
    tmp = _new_temporary(out_path, parent, option)
    try:
        yield Path(tmp)
        check_target(out_path, option)  # a FIFO or device put there meanwhile is still never replaced
        if _noted_input(out_path):  # a table read while the output was being written
            raise OutputError(f"{out_path}: refusing to overwrite an EOS table this run reads; choose another "
                              f"{option}")
        try:
            os.replace(tmp, out_path)
        except OSError as exc:
            raise OutputError(f"{out_path}: cannot rename the finished temporary file onto it ({exc.strerror}); "
                              f"choose another {option}") from None
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    finally:
        _LIVE.discard(tmp)


def write_file_atomically(out_path: str | os.PathLike, data: bytes, inputs: Iterable[str | os.PathLike | None] = (), *,
                          option: str = "-o") -> None:
    """Small outputs (sidecars, the run history) in one go, atomically; a failed write (disk full)
    is one :class:`OutputError` line naming ``out_path``, not the temporary file."""
    with atomic_output(out_path, inputs, option=option) as tmp:
        try:
            with open(tmp, "wb") as fh:
                fh.write(data)
        except OSError as exc:
            raise OutputError(f"{out_path}: cannot write ({exc.strerror or exc}); check the free space, or choose "
                              f"another {option}") from None
