"""The files of a run: which dumps a folder holds (:func:`find_dumps`), and what an output was made
from (:func:`provenance`, recorded in the output and compared by :func:`up_to_date` so a rerun skips
what is done)."""
from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING

from ._version import __version__

# which files are dumps: the one rule of every command, in io/discover.py (importable from here as before)
from .io.discover import DUMP_NAME, RunDumps, expand_paths, find_dumps  # noqa: F401

if TYPE_CHECKING:
    from .io.native import NativeLayout

#: options that change the values written (anything else, e.g. threads or chunk, does not)
VALUE_OPTIONS = ("overrides", "quantities", "system", "fmt", "tables", "strict", "select")


def header_hash(path: Path, layout: NativeLayout | None = None) -> str:
    """sha256 of the part of the dump before the particle arrays (native: every header record;
    HDF5: the /header group's values), so an edited header counts as a changed dump.  ``layout``: the
    dump's scanned native layout (``Dump.layout``), reused instead of a second scan."""
    path = Path(path)
    from .io.files import open_regular

    h = hashlib.sha256()
    with open_regular(path) as fh:
        magic = fh.read(8)
    if magic.startswith(b"\x89HDF\r\n\x1a\n"):
        from .io.hdf5 import _open, h5_errors

        with _open(path) as f, h5_errors(path, "the header"):
            g = f.get("header")
            for k in sorted(g.keys()) if g is not None else ():
                v = g[k][()]
                h.update(k.encode())
                h.update(repr(v.tolist() if hasattr(v, "tolist") else v).encode())
        return h.hexdigest()
    from .io.native import scan

    if getattr(layout, "nblocks_offset", None) is None:
        layout = scan(path)
    with open_regular(path) as fh:
        h.update(fh.read(layout.nblocks_offset))
    return h.hexdigest()


def _file_hash(path) -> str | None:
    if path is None:
        return None
    from .io.files import open_regular

    try:
        with open_regular(path, "parameter (.in)") as fh:
            return hashlib.sha256(fh.read()).hexdigest()
    except OSError:
        return None


def provenance(dump: Path, infile_path: str | os.PathLike | None, options: Mapping,
               layout: NativeLayout | None = None) -> dict:
    """What an output is made from: the dump (size, mtime, header hash), the .in file (hash), the
    tool's version and the options that change values (``layout``: see :func:`header_hash`)."""
    st = os.stat(dump)
    return {"dump": Path(dump).name, "size": st.st_size, "mtime_ns": st.st_mtime_ns,
            "header_sha256": header_hash(dump, layout), "infile": str(infile_path) if infile_path else None,
            "infile_sha256": _file_hash(infile_path), "phantom_eos_version": __version__,
            "options": {k: options.get(k) for k in VALUE_OPTIONS}}


def _stored_provenance(out: Path, fmt: str) -> dict | None:
    try:
        if fmt != "h5":
            side = json.loads(sidecar_path(out).read_text())
            side.pop("history", None)
            if side.pop("output_size", None) != os.stat(out).st_size:
                return None  # the record names another file than the one there (or none: an older record)
            read = side.pop("tables_read", {})
        else:
            import h5py

            with h5py.File(out, "r") as f:
                raw = f.attrs.get("provenance")
            if raw is None:
                return None
            side = json.loads(raw)
            read = side.pop("tables_read", {})
        return side if tables_unchanged(read) else None
    except Exception:  # noqa: BLE001 - an unreadable output is simply not up to date
        return None


# ------------------------------------------------------------------ EOS tables in the record (issue 21, item 14)
def _identity(path: str | os.PathLike) -> list | None:
    try:
        st = os.stat(path)
    except OSError:
        return None
    return [st.st_size, st.st_mtime_ns]


def tables_fingerprint(tables_dir: str | os.PathLike | None, run_dir: str | os.PathLike | None) -> dict:
    """What the table search of an EOS with tables would see (before it runs): its base folders
    (``--tables``, ``$PHANTOM_EOS_TABLES``, ``$PHANTOM_DIR``, as absolute paths) and a hash of every
    regular file (name, size, mtime) in the folders it looks in below them (BASE, BASE/*,
    BASE/data/eos/*, BASE/eos/*).  Another ``$PHANTOM_EOS_TABLES``, or a file added, changed or
    removed under ``--tables``, changes it (both still gave 'up to date': T 9.6e5 against 2.4e5 K).
    The run's own folder, which the search also reads, is left out (our outputs are written there);
    the table files read from it are recorded after the run (:func:`tables_read_since`)."""
    from .eos.tables import search_bases

    run = os.path.abspath(run_dir) if run_dir else None
    bases = [os.path.abspath(b) for b in search_bases(tables_dir) if os.path.abspath(b) != run]
    h = hashlib.sha256()
    for b in bases:
        dirs = [Path(b)]
        for sub in (Path(b), Path(b) / "data" / "eos", Path(b) / "eos"):
            try:
                dirs += sorted(e for e in sub.iterdir() if e.is_dir())
            except OSError:
                pass
        for d in dict.fromkeys(dirs):
            try:
                entries = sorted(os.scandir(d), key=lambda e: e.name)
            except OSError:
                continue
            for e in entries:
                try:
                    if e.is_file():
                        st = e.stat()
                        h.update(f"{e.path}\0{st.st_size}\0{st.st_mtime_ns}\n".encode("utf-8", "backslashreplace"))
                except OSError:
                    pass
    return {"bases": bases, "files_sha256": h.hexdigest()}


def tables_read_since(mark: int) -> dict:
    """{path: [size, mtime_ns]} of the EOS tables this process has read since ``READ_LOG`` had ``mark`` entries."""
    from .io.atomic import READ_LOG

    return {p: _identity(p) for p in dict.fromkeys(READ_LOG[mark:])}


def tables_unchanged(read: Mapping) -> bool:
    """Are the table files an output recorded as read still there, with the same size and mtime?"""
    return all(_identity(p) == list(v) for p, v in read.items())


def sidecar_path(out: Path) -> Path:
    return Path(out).with_name(Path(out).name + ".json")


def sidecar_record(out: Path, prov: Mapping, row: Mapping | None) -> bytes:
    """The sidecar of a finished copy (``--format phantom``/``splash``): its provenance, its run-summary
    row and the copy's size (a copy cut short, or another file put there, is not up to date)."""
    return json.dumps({**prov, "history": row, "output_size": os.stat(out).st_size}, sort_keys=True).encode()


def forget_record(out: Path) -> None:
    """Remove the sidecar of ``out`` before the copy is rewritten, and make that durable.

    The copy and its record are two files, renamed one after the other: a SIGKILL between the two
    renames left a new copy (another selection's values) beside the old record, and the next run
    called that pair up to date.  With the record gone first, every state a kill can leave is either
    a whole pair or a copy without a record, which is never up to date."""
    side = sidecar_path(out)
    try:
        os.unlink(side)
    except FileNotFoundError:
        return
    try:
        fd = os.open(side.parent, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)  # the unlink reaches the disk before the copy's rename does (power loss, not only kills)
    except OSError:
        pass
    finally:
        os.close(fd)


def up_to_date(out: Path, fmt: str, prov: Mapping) -> bool:
    """Does ``out`` exist and record exactly ``prov`` (the same dump, .in file, version and options)?"""
    if not Path(out).is_file():
        return False
    return _stored_provenance(Path(out), fmt) == json.loads(json.dumps(prov))


def history_from_output(out: Path, fmt: str) -> dict | None:
    try:
        if fmt != "h5":
            return json.loads(sidecar_path(out).read_text()).get("history")
        import h5py

        with h5py.File(out, "r") as f:
            raw = f.attrs.get("history_row")
        return json.loads(raw) if raw is not None else None
    except Exception:  # noqa: BLE001
        return None
