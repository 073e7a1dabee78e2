"""Exceptions.  Every error a user can cause is a :class:`PhantomEOSError` whose message is
one line naming the file (where there is one), the problem and the fix.  The CLI turns these
into ``click.ClickException`` (non-zero exit, no traceback)."""
from __future__ import annotations


class PhantomEOSError(Exception):
    """Base class: a user-facing, one-line error."""


class DumpReadError(PhantomEOSError):
    """The file is missing, truncated, or not a Phantom dump."""


class ParameterError(PhantomEOSError):
    """A parameter is missing, malformed or out of range."""


class UnsupportedEOSError(PhantomEOSError):
    """The ieos is unknown or not implemented, or an output is not available for it."""


class MissingInputError(PhantomEOSError):
    """The EOS needs an input (u, positions, sinks, a table) that is not available."""


class TableNotFoundError(MissingInputError):
    """A tabulated EOS could not find its table files."""


class ConvergenceError(PhantomEOSError):
    """An iterative solver left particles unconverged and ``strict`` was asked for."""


class StrictModeError(PhantomEOSError):
    """Some particles got NaN (a Phantom fatal case) and ``strict`` was asked for."""
