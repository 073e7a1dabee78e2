"""Which files are a run's dumps: the one rule every command (recompute, check, plot) follows.

A dump is a file named like Phantom's ``prefix_NNNNN``, native, or its phantom2hdf5 twin
``prefix_NNNNN.h5``.  A native dump and its ``.h5`` twin are the same dump: where both are there
(in a run folder, or both named on the command line) the native one is used and the twin is left out
and reported (:attr:`Found.twins_skipped`), so a run's dumps are counted once and no output of one is
written over the other's.  Dumps are listed oldest first (dump number, then name); never ``.in``,
``.ev``, ``.log`` files or our outputs (``.eos.h5``, ``.eos``, ``.cols``).
"""
from __future__ import annotations

import os
import re
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import PhantomEOSError

#: Phantom's dump names: a prefix, an underscore, digits; ``.h5`` for phantom2hdf5 twins
DUMP_NAME = re.compile(r"^(?P<prefix>.+)_(?P<number>\d+)(?P<h5>\.h5)?$")


@dataclass
class RunDumps:
    """The dumps :func:`find_dumps` chose, and what it left aside (and why)."""

    dumps: list
    twins_skipped: list = field(default_factory=list)  # .h5 files whose native dump is also there


@dataclass
class Found:
    """The dumps :func:`expand_paths` chose from files and folders."""

    dumps: list
    twins_skipped: list = field(default_factory=list)  # names of .h5 twins left out
    folders: list = field(default_factory=list)  # the run folders among the paths

    def twin_warning(self) -> str | None:
        """The one line that says which twins were left out (None: none were)."""
        if not self.twins_skipped:
            return None
        t = self.twins_skipped
        return (f"{len(t)} .h5 twin(s) of native dumps left out ({', '.join(t[:3])}{', ...' if len(t) > 3 else ''}): "
                f"the native dumps are used")


def twin_key(path: str | os.PathLike) -> tuple | None:
    """(folder, prefix, number) shared by a native dump and its .h5 twin; None for other names."""
    p = Path(path)
    m = DUMP_NAME.match(p.name)
    if not m:
        return None
    return (os.path.abspath(p.parent), m.group("prefix"), int(m.group("number")))


def is_twin(path: str | os.PathLike) -> bool:
    """True for a name like ``prefix_NNNNN.h5``."""
    m = DUMP_NAME.match(Path(path).name)
    return bool(m and m.group("h5"))


def find_dumps(folder: str | os.PathLike) -> RunDumps:
    """Every dump of a run folder, oldest first (by dump number, then name); .h5 twins of native
    dumps left out."""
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


def expand_paths(paths: Iterable[str | os.PathLike]) -> Found:
    """Files as given, folders as their dumps (:func:`find_dumps`, in the order given); a dump
    named twice is used once, and an .h5 twin whose native dump is also among them is left out."""
    out = Found(dumps=[])
    for p in map(Path, paths):
        if p.is_dir():
            found = find_dumps(p)
            if not found.dumps:
                raise PhantomEOSError(f"{p}: no Phantom dumps (files named like prefix_00100) in this folder")
            out.dumps += found.dumps
            out.twins_skipped += found.twins_skipped
            out.folders.append(p)
        else:
            out.dumps.append(p)
    natives = {twin_key(p) for p in out.dumps if twin_key(p) is not None and not is_twin(p)}
    seen, kept = set(), []
    for p in out.dumps:
        key = twin_key(p)
        if key is not None and is_twin(p) and key in natives:
            if p.name not in out.twins_skipped:
                out.twins_skipped.append(p.name)
            continue
        ident = os.path.abspath(p)
        if ident in seen:
            continue
        seen.add(ident)
        kept.append(p)
    out.dumps = kept
    return out
