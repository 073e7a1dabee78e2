"""Selections: which particles a command reads and evaluates (``--select EXPR``, ``--box``).

An expression is parsed once, by a small parser (``selection_grammar.py``; not Python's: nothing is
ever passed to ``eval`` or ``ast``), into a tree of allowed operations and evaluated on chunks of rows
with numpy (``selection_eval.py``); ``--box`` and map windows are ``selection_box.py``.
Names:

* dump columns (``x``, ``y``, ``z``, ``h``, ``u``, ``itype``, ``vx``, ... whatever the file holds);
* ``index`` (1-based position in the file);
* derived positions: ``R`` (cylindrical, sqrt(x^2 + y^2)), ``r`` (spherical), ``r_sinkN`` and
  ``R_sinkN`` (distance to sink N, spherical and cylindrical; sinks are numbered from 1), ``m``
  (particle mass), ``rho`` (the SPH density m (hfact/|h|)^3 in code units, as Phantom's rhoh: the
  total density in dusty dumps);
* functions ``abs``, ``sqrt``, ``log10``, ``log``, ``exp`` (one argument), ``min``, ``max`` (two or
  more); operators ``+ - * / ** %``, comparisons (chains too: ``1 < R < 10``), ``and``, ``or``,
  ``not``, ``&``, ``|``, ``~`` (with Python's precedence);
* ``index in A:B`` (A <= index < B, as a Python slice), and ``NAME in A:B`` for any name.

Numbers are decimal (``12``, ``0.5``, ``1e-3``) and evaluated as float64, as every value is: an
integer literal of any size is its nearest double (``2**64`` is 1.8e19, ``10**400`` is inf), never
a wrapped int64.  They are in code units, or carry a unit where the dump has physical units:
``R < 10 au``, ``r < 2 rsun`` (lengths: cm, m, km, au, pc, kpc, rsun, rearth, rjup).
``--box xmin,xmax,ymin,ymax[,zmin,zmax]`` is shorthand for ``xmin <= x < xmax and ...``.

Parsing takes time linear in the text; the text is at most :data:`MAX_LENGTH` characters and
parentheses, calls and ``**`` nest at most :data:`MAX_DEPTH` deep, so no input can exhaust the
stack or the memory: anything outside the grammar is a one-line :class:`ParameterError`.

:func:`parse` gives a :class:`Selection`; ``Selection.mask(columns, ...)`` the rows it keeps;
``Selection.columns`` the file columns it needs (read first, before any EOS input).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .errors import ParameterError
from .selection_box import (  # noqa: F401 - the --box and map-window names, importable from here
    MAX_WINDOW_ASPECT,
    box_expression,
    box_window,
    check_window,
    empty_window_error,
)
from .selection_eval import _Env
from .selection_grammar import (  # noqa: F401 - the grammar's names, importable from here
    _MAX_SINK_DIGITS,
    DERIVED,
    FUNCTIONS,
    LENGTH_UNITS,
    MAX_DEPTH,
    MAX_LENGTH,
    MAX_PREFIX,
    NARY_FUNCTIONS,
    UNARY_FUNCTIONS,
    _Parser,
    _show,
)


@dataclass
class Selection:
    """A parsed selection (see the module docstring)."""

    text: str
    tree: tuple
    names: set = field(default_factory=set)  # every name used
    uses_units: bool = False

    @property
    def columns(self) -> set:
        """File columns needed to evaluate it (positions for derived radii, itype for the mass)."""
        cols = set()
        for n in self.names:
            m = DERIVED.match(n)
            if not m:
                cols.add(n)
            elif n == "R":
                cols |= {"x", "y"}
            elif n.startswith(("r_sink", "R_sink")) or n == "r":
                cols |= {"x", "y", "z"}
            elif n == "m":
                cols.add("itype")
            elif n == "rho":
                cols |= {"itype", "h"}
        return cols

    def sinks_needed(self) -> int:
        """The highest sink number it refers to (0: none)."""
        return max([int(m.group(1)) for n in self.names if (m := DERIVED.match(n)) and m.group(1)] or [0])

    def check(self, available: set, nsink: int, where: str, udist: float = 1.0) -> None:
        """One-line errors for names the dump does not have, and for units without physical units."""
        if self.uses_units and udist == 1.0:
            raise ParameterError(f"{where}: --select {_show(self.text)} gives a length unit but the dump is in units "
                                 f"of 1 (udist = 1): give plain numbers in code units")
        for n in sorted(self.names):
            if DERIVED.match(n):
                continue
            if n not in available:
                raise ParameterError(f"{where}: --select uses unknown column '{n}'; the dump has "
                                     f"{', '.join(sorted(available))}; derived: R, r, m, rho, index, r_sinkN, R_sinkN")
        need = self.sinks_needed()
        if need > nsink:
            raise ParameterError(f"{where}: --select uses sink {need} but the dump has {nsink} sink(s)")

    def mask(self, columns: dict, index: np.ndarray, sinks: np.ndarray | None = None,
             massoftype: np.ndarray | None = None, udist: float = 1.0, hfact: float = float("nan")) -> np.ndarray:
        """Bool mask of the rows (of ``columns``, file positions ``index``) the selection keeps."""
        env = _Env(columns, index, sinks, massoftype, udist, hfact)
        with np.errstate(all="ignore"):
            out = env.eval(self.tree)
        out = np.asarray(out)
        if out.dtype != bool:
            raise ParameterError(f"--select {_show(self.text)} is not a condition (it gives numbers, not true/false);"
                                 f" compare it, e.g. '{self.text if len(self.text) < 40 else 'EXPR'} < 1'")
        return np.broadcast_to(out, (len(index),))


def parse(text: str) -> Selection:
    """A :class:`Selection` from ``text``; a one-line :class:`ParameterError` for anything not in the
    grammar (the module docstring lists it)."""
    src = str(text).strip()
    if not src:
        raise ParameterError("--select: empty expression; e.g. --select 'R < 10'")
    if len(src) > MAX_LENGTH:
        raise ParameterError(f"--select {_show(src)}: {len(src)} characters; the limit is {MAX_LENGTH}")
    p = _Parser(src)
    try:
        tree = p.parse()
    except RecursionError:  # MAX_DEPTH keeps this out of reach; kept so that no stack can turn it into a traceback
        raise p.error(f"nested too deeply; at most {MAX_DEPTH} levels of parentheses, calls and **") from None
    return Selection(text=src, tree=tree, names=p.names, uses_units=p.uses_units)


def combine(select: str | None, box: str | None) -> Selection | None:
    """The selection of ``--select`` and ``--box`` together (both must hold), or None."""
    texts = [t for t in ((f"({select})" if select else None), (box_expression(box) if box else None)) if t]
    return parse(" and ".join(texts)) if texts else None
