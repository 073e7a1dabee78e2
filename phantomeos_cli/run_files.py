"""The files of a run: which dumps a folder holds (:func:`find_dumps`), and what an output was made
from (:func:`provenance`, recorded in the output and compared by :func:`up_to_date` so a rerun skips
what is done)."""
from __future__ import annotations

import hashlib
import json
import os
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING

from ._version import __version__
from .errors import PhantomEOSError

if TYPE_CHECKING:
    from .io.native import NativeLayout

#: Phantom's dump names: a prefix, an underscore, digits; ``.h5`` for phantom2hdf5 twins
DUMP_NAME = re.compile(r"^(?P<prefix>.+)_(?P<number>\d+)(?P<h5>\.h5)?$")


@dataclass
class RunDumps:
    """The dumps :func:`find_dumps` chose, and what it left aside (and why)."""

    dumps: list
    twins_skipped: list = field(default_factory=list)  # .h5 files whose native dump is also there


def find_dumps(folder: str | os.PathLike) -> RunDumps:
    """Every dump of a run folder, oldest first (by dump number, then name)."""
    folder = Path(folder)
    found: dict = {}
    twins = []
    try:
        entries = sorted(os.scandir(folder), key=lambda e: e.name)
    except OSError as exc:
        raise PhantomEOSError(f"{folder}: cannot list the folder ({exc.strerror or exc})") from None
    for e in entries:
        m = DUMP_NAME.match(e.name)
        if not m or not e.is_file():
            continue
        key = (int(m.group("number")), m.group("prefix"))
        if m.group("h5"):
            if key in found:
                twins.append(e.name)
                continue
            found[key] = Path(e.path)
        else:
            if key in found and found[key].name.endswith(".h5"):
                twins.append(found[key].name)
            found[key] = Path(e.path)
    return RunDumps(dumps=[found[k] for k in sorted(found)], twins_skipped=twins)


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
        if fmt == "phantom":
            side = json.loads(sidecar_path(out).read_text())
            side.pop("history", None)
            return side
        import h5py

        with h5py.File(out, "r") as f:
            raw = f.attrs.get("provenance")
        return json.loads(raw) if raw is not None else None
    except Exception:  # noqa: BLE001 - an unreadable output is simply not up to date
        return None


def sidecar_path(out: Path) -> Path:
    return Path(out).with_name(Path(out).name + ".json")


def up_to_date(out: Path, fmt: str, prov: Mapping) -> bool:
    """Does ``out`` exist and record exactly ``prov`` (the same dump, .in file, version and options)?"""
    if not Path(out).is_file():
        return False
    return _stored_provenance(Path(out), fmt) == json.loads(json.dumps(prov))


def history_from_output(out: Path, fmt: str) -> dict | None:
    try:
        if fmt == "phantom":
            return json.loads(sidecar_path(out).read_text()).get("history")
        import h5py

        with h5py.File(out, "r") as f:
            raw = f.attrs.get("history_row")
        return json.loads(raw) if raw is not None else None
    except Exception:  # noqa: BLE001
        return None
