"""Phantom's runtime parameter (``.in``) files: ``name = value ! comment`` lines, ``#`` section lines.

Values are kept as text (converted when a parameter is resolved).  Found beside a dump by
Phantom's naming: ``disc_00100`` (or ``disc_00100.h5``) -> ``disc.in``.
"""
from __future__ import annotations

import os
from pathlib import Path

from ..errors import InfileError, ParameterError
from ..validation import shown


def parse_infile_text(text: str, name: str = ".in file") -> dict:
    """{key: value text} from the text of a .in file.

    Tolerates lines without a ``!`` comment, blank lines, ``#`` sections and Windows line ends;
    a ``!`` inside a quoted string is kept.  A later duplicate key wins (as Phantom's reader does).
    A bad line is quoted in the error shortened to about 60 characters (a 50 MB line was echoed whole).
    Values stay text; :mod:`phantomeos_cli.validation` reads them with Fortran's number syntax.
    """
    out: dict[str, str] = {}
    for lineno, raw in enumerate(text.splitlines(), 1):
        line = raw.strip()
        if not line or line.startswith("#") or line.startswith("!"):
            continue
        line = _strip_comment(line)
        if "=" not in line:
            raise ParameterError(f"{name}:{lineno}: expected 'name = value', got {shown(raw.strip())}; "
                                 f"fix the line or pass --infile with a valid Phantom .in file")
        key, value = line.split("=", 1)
        key, value = key.strip(), value.strip().strip("'\"")
        if not key:
            raise ParameterError(f"{name}:{lineno}: missing option name in {shown(raw.strip())}")
        out[key] = value
    return out


def _strip_comment(line: str) -> str:
    quote = None
    for i, ch in enumerate(line):
        if ch in "'\"":
            quote = None if quote == ch else (ch if quote is None else quote)
        elif ch == "!" and quote is None:
            return line[:i].strip()
    return line


def read_infile(path: str | os.PathLike) -> dict:
    """Parse a .in file; a one-line error if it is missing, unreadable or not a regular file (a
    FIFO given as --infile hung in open())."""
    from .files import open_regular

    path = Path(path)
    try:
        with open_regular(path, "parameter (.in)", InfileError) as fh:
            raw = fh.read()
    except FileNotFoundError:
        raise InfileError(f"{path}: parameter file not found; give the run's .in file with --infile") from None
    except InfileError as exc:
        if "no such file" in str(exc):
            raise InfileError(f"{path}: parameter file not found; give the run's .in file with --infile") from None
        raise
    except OSError as exc:
        raise InfileError(f"{path}: cannot read parameter file ({exc.strerror or exc})") from None
    return parse_infile_text(raw.decode("utf-8", errors="replace"), str(path))


def infile_for_dump(dump_path: str | os.PathLike) -> Path | None:
    """The .in file Phantom's naming gives for a dump (``disc_00100`` -> ``disc.in``), if it exists."""
    p = Path(dump_path)
    stem = p.name
    for suffix in (".h5", ".hdf5"):
        if stem.endswith(suffix):
            stem = stem[: -len(suffix)]
    candidates = []
    if "_" in stem:
        # Phantom takes the text before the last '_' of the dump name, digits or not
        candidates.append(p.with_name(stem.rsplit("_", 1)[0] + ".in"))
    candidates.append(p.with_name(stem + ".in"))
    for c in candidates:
        if c.is_file():
            return c
    for c in candidates:  # a FIFO or device of that name: read_infile refuses it in one line
        if c.exists() and not c.is_dir():
            return c
    return None


def parse_logical(value: str) -> bool:
    """Fortran logical text (T, F, .true., .false.)."""
    v = value.strip().upper().strip(".")
    if v in ("T", "TRUE"):
        return True
    if v in ("F", "FALSE"):
        return False
    raise ValueError(f"not a Fortran logical: {value!r}")


def parse_hhhmm(value: str) -> float:
    """Phantom's wall-time format ``hhh:mm`` (or ``hhh:mm:ss``) -> seconds."""
    parts = [float(x) for x in value.strip().split(":")]
    secs = parts[0] * 3600.0 + (parts[1] * 60.0 if len(parts) > 1 else 0.0)
    return secs + (parts[2] if len(parts) > 2 else 0.0)
