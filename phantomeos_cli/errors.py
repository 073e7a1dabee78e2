"""Exceptions.  Every error a user can cause is a :class:`PhantomEOSError` whose message is
one line naming the file (where there is one), the problem and the fix.  The CLI turns these
into one-line messages with a non-zero exit (no traceback).

Each class also subclasses the built-in exception a Python caller would expect: ``ValueError``
for bad values, parameters and unsupported requests, ``OSError`` for files that are missing,
unreadable or not dumps (as unyt's and numpy's errors subclass ValueError), so
``except ValueError`` / ``except OSError`` work without importing this module.
"""
from __future__ import annotations

import re

_CONTROL = re.compile(r"[\x00-\x1f\x7f]")


def one_line(text: str) -> str:
    """``text`` as one printable line: control characters (a newline in a file name, a multi-line
    library message) written as escapes (``\\n``), so an error is always one line and the name in
    it is unambiguous."""
    named = {"\n": "\\n", "\r": "\\r", "\t": "\\t"}
    return escape_undecodable(_CONTROL.sub(lambda m: named.get(m.group(), f"\\x{ord(m.group()):02x}"), str(text)))


def escape_undecodable(text: str) -> str:
    """``text`` with the bytes of a file name that are not UTF-8 (kept by Python as lone surrogates,
    which no UTF-8 writer takes) as backslash escapes: ``run\\xff``."""
    try:
        text.encode("utf-8")
        return text
    except UnicodeEncodeError:
        pass
    try:
        return text.encode("utf-8", "surrogateescape").decode("utf-8", "backslashreplace")
    except UnicodeEncodeError:  # a surrogate that is no escaped byte (not from a file name)
        return text.encode("utf-8", "backslashreplace").decode("utf-8")


class PhantomEOSError(Exception):
    """Base class: a user-facing, one-line error."""


class DumpReadError(PhantomEOSError, OSError):
    """The file is missing, truncated, or not a Phantom dump."""


class ParameterError(PhantomEOSError, ValueError):
    """A parameter is missing, malformed or out of range."""


class InfileError(ParameterError, OSError):
    """The run's .in file is missing, unreadable or malformed."""


class UnsupportedEOSError(PhantomEOSError, ValueError):
    """The ieos is unknown or not implemented, or an output is not available for it."""


class MissingInputError(PhantomEOSError, ValueError):
    """The EOS needs an input (u, positions, sinks, a table) that is not available."""


class TableNotFoundError(MissingInputError, OSError):
    """A tabulated EOS could not find its table files."""


class ConvergenceError(PhantomEOSError, ValueError):
    """An iterative solver left particles unconverged and ``strict`` was asked for."""


class StrictModeError(PhantomEOSError, ValueError):
    """Some particles got NaN (a Phantom fatal case) and ``strict`` was asked for."""


class OutputError(PhantomEOSError, OSError):
    """An output cannot be written where asked (an input, a run file, a read-only folder...)."""
