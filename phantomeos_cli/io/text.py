"""Text that leaves the program: names in CSV cells, HDF5 attributes and figure titles.

* A file name may hold bytes that are not UTF-8 (Python keeps them as lone surrogates,
  ``\\udcff``): UTF-8 writers (h5py's attributes, matplotlib's text, ``str.encode()``) refuse
  those, so they are written as backslash escapes (``\\xff``), as the one-line errors show them.
* A CSV cell that a spreadsheet would run as a formula (text starting with ``=``, ``+``, ``-``,
  ``@``, a tab or a carriage return: a dump called ``=HYPERLINK(...)_00000``) is written with a
  leading ``'``, the escape spreadsheets themselves use (OWASP's advice for CSV injection); numbers
  are never escaped (``-1.5`` stays a number).  :func:`csv_text_back` undoes it when we read our
  own CSVs.
"""
from __future__ import annotations

from ..errors import escape_undecodable

#: first characters that make a spreadsheet cell a formula
FORMULA_START = ("=", "+", "-", "@", "\t", "\r")


def safe_text(text: object) -> str:
    """``text`` with undecodable bytes of file names (lone surrogates) as backslash escapes."""
    return escape_undecodable(str(text))


def csv_text(value: object) -> object:
    """A text cell for a CSV: :func:`safe_text`, and a leading ``'`` where a spreadsheet would see a
    formula.  Anything but text is returned as it is."""
    if not isinstance(value, str):
        return value
    s = safe_text(value)
    return "'" + s if s.lstrip("'").startswith(FORMULA_START) else s  # "'=x" too, so that it reads back


def csv_text_back(cell: str) -> str:
    """The text :func:`csv_text` was given (the leading ``'`` before a formula character removed)."""
    return cell[1:] if cell.startswith("'") and cell.lstrip("'").startswith(FORMULA_START) else cell
