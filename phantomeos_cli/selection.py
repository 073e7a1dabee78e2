"""Selections: which particles a command reads and evaluates (``--select EXPR``, ``--box``).

An expression is parsed once into a tree of allowed operations and evaluated on chunks of rows
with numpy; nothing is ever passed to ``eval``.  Names:

* dump columns (``x``, ``y``, ``z``, ``h``, ``u``, ``itype``, ``vx``, ... whatever the file holds);
* ``index`` (1-based position in the file);
* derived positions: ``R`` (cylindrical, sqrt(x^2 + y^2)), ``r`` (spherical), ``r_sinkN`` and
  ``R_sinkN`` (distance to sink N, spherical and cylindrical), ``m`` (particle mass), ``rho`` (the
  SPH density m (hfact/|h|)^3 in code units, as Phantom's rhoh: the total density in dusty dumps);
* functions ``abs``, ``sqrt``, ``log10``, ``log``, ``exp``, ``min``, ``max``; operators
  ``+ - * / ** %``, comparisons (chains too: ``1 < R < 10``), ``and``, ``or``, ``not``, ``&``, ``|``, ``~``;
* ``index in A:B`` (A <= index < B, as a Python slice), and ``NAME in A:B`` for any name.

Numbers are in code units, or carry a unit where the dump has physical units: ``R < 10 au``,
``r < 2 rsun`` (lengths: cm, m, km, au, pc, kpc, rsun, rearth, rjup).  ``--box xmin,xmax,ymin,ymax[,zmin,zmax]``
is shorthand for ``xmin <= x < xmax and ...``.

:func:`parse` gives a :class:`Selection`; ``Selection.mask(columns, ...)`` the rows it keeps;
``Selection.columns`` the file columns it needs (read first, before any EOS input).
"""
from __future__ import annotations

import ast
import re
from dataclasses import dataclass, field

import numpy as np

from .errors import ParameterError

#: length units accepted after a number, in cm
LENGTH_UNITS = {"cm": 1.0, "m": 1e2, "km": 1e5, "au": 1.496e13, "pc": 3.086e18, "kpc": 3.086e21,
                "rsun": 6.9595e10, "rearth": 6.371315e8, "rjup": 7.1492e9}
FUNCTIONS = {"abs": np.abs, "sqrt": np.sqrt, "log10": np.log10, "log": np.log, "exp": np.exp,
             "min": np.minimum, "max": np.maximum}
DERIVED = re.compile(r"^(?:R|r|m|rho|index|[rR]_sink(\d+))$")
_NUM = r"(?<![\w.])((?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)"
_UNIT_RE = re.compile(_NUM + r"\s*(" + "|".join(sorted(LENGTH_UNITS, key=len, reverse=True)) + r")\b", re.IGNORECASE)
_RANGE_RE = re.compile(r"\b([A-Za-z_]\w*)\s+in\s+([^\s:()]+)\s*:\s*([^\s:()]+)")
_BIN = {ast.Add: np.add, ast.Sub: np.subtract, ast.Mult: np.multiply, ast.Div: np.true_divide,
        ast.Pow: np.power, ast.Mod: np.mod, ast.BitAnd: np.logical_and, ast.BitOr: np.logical_or}
_CMP = {ast.Lt: np.less, ast.LtE: np.less_equal, ast.Gt: np.greater, ast.GtE: np.greater_equal,
        ast.Eq: np.equal, ast.NotEq: np.not_equal}


@dataclass
class Selection:
    """A parsed selection (see the module docstring)."""

    text: str
    tree: ast.AST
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
            raise ParameterError(f"{where}: --select {self.text!r} gives a length unit but the dump is in units of 1 "
                                 f"(udist = 1): give plain numbers in code units")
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
            raise ParameterError(f"--select {self.text!r} is not a condition (it gives numbers, not true/false); "
                                 f"compare it, e.g. '{self.text} < 1'")
        return np.broadcast_to(out, (len(index),))


class _Env:
    def __init__(self, columns, index, sinks, massoftype, udist, hfact):
        self.c, self.index, self.sinks, self.mot, self.udist, self.hfact = \
            columns, index, sinks, massoftype, udist, hfact

    def name(self, n: str):
        if n == "index":
            return self.index
        if n in self.c:
            return np.asarray(self.c[n], dtype=np.float64) if self.c[n].dtype.kind == "f" else self.c[n]
        x = lambda k: np.asarray(self.c[k], dtype=np.float64)  # noqa: E731
        if n == "R":
            return np.sqrt(x("x") ** 2 + x("y") ** 2)
        if n == "r":
            return np.sqrt(x("x") ** 2 + x("y") ** 2 + x("z") ** 2)
        if n in ("m", "rho"):
            it = np.asarray(self.c["itype"], dtype=np.int64) if "itype" in self.c else np.ones(len(self.index), int)
            m = np.asarray(self.mot)[np.clip(it, 1, len(self.mot)) - 1]
            if n == "m":
                return m
            from .density import rho_from_h

            return rho_from_h(m, self.hfact, self.c["h"])
        m = DERIVED.match(n)
        if m and m.group(1):
            s = self.sinks[int(m.group(1)) - 1]
            d2 = (x("x") - s[0]) ** 2 + (x("y") - s[1]) ** 2
            if n.startswith("r"):
                d2 = d2 + (x("z") - s[2]) ** 2
            return np.sqrt(d2)
        raise ParameterError(f"--select: unknown name '{n}'")

    def eval(self, node):
        if isinstance(node, ast.Expression):
            return self.eval(node.body)
        if isinstance(node, ast.Constant):
            return node.value
        if isinstance(node, ast.Name):
            return self.name(node.id)
        if isinstance(node, ast.UnaryOp):
            v = self.eval(node.operand)
            if isinstance(node.op, ast.USub):
                return -v
            if isinstance(node.op, ast.UAdd):
                return v
            return np.logical_not(v)  # not, ~
        if isinstance(node, ast.BinOp):
            return _BIN[type(node.op)](self.eval(node.left), self.eval(node.right))
        if isinstance(node, ast.BoolOp):
            vals = [self.eval(v) for v in node.values]
            f = np.logical_and if isinstance(node.op, ast.And) else np.logical_or
            out = vals[0]
            for v in vals[1:]:
                out = f(out, v)
            return out
        if isinstance(node, ast.Compare):
            left = self.eval(node.left)
            out = True
            for op, right in zip(node.ops, node.comparators):
                r = self.eval(right)
                out = np.logical_and(out, _CMP[type(op)](left, r))
                left = r
            return out
        if isinstance(node, ast.Call):
            if node.func.id == "_unit":
                return LENGTH_UNITS[node.args[1].value.lower()] * float(node.args[0].value) / self.udist
            if node.func.id == "_in_range":
                v, a, b = (self.eval(x) for x in node.args)
                return np.logical_and(v >= a, v < b)
            return FUNCTIONS[node.func.id](*(self.eval(a) for a in node.args))
        raise AssertionError(type(node))  # parse() admits nothing else


def parse(text: str) -> Selection:
    """A :class:`Selection` from ``text``; a one-line :class:`ParameterError` for anything not in the
    grammar (the module docstring lists it)."""
    src = str(text).strip()
    if not src:
        raise ParameterError("--select: empty expression; e.g. --select 'R < 10'")
    uses_units = bool(_UNIT_RE.search(src))
    prepared = _UNIT_RE.sub(lambda m: f"_unit({m.group(1)}, '{m.group(2)}')", src)
    prepared = _RANGE_RE.sub(lambda m: f"_in_range({m.group(1)}, {m.group(2)}, {m.group(3)})", prepared)
    try:
        tree = ast.parse(prepared, mode="eval")
    except SyntaxError as exc:
        raise ParameterError(f"--select {src!r}: not a valid expression ({exc.msg}); e.g. 'R < 10 and abs(z) < 0.1*R'")\
            from None
    names: set = set()
    for node in ast.walk(tree):
        ok = isinstance(node, (ast.Expression, ast.Constant, ast.Name, ast.UnaryOp, ast.BinOp, ast.BoolOp,
                               ast.Compare, ast.Call, ast.Load, ast.And, ast.Or, ast.Not, ast.USub, ast.UAdd,
                               ast.Invert)) or type(node) in _BIN or type(node) in _CMP
        if isinstance(node, ast.Constant) and not isinstance(node.value, (int, float, str)) or \
                isinstance(node, ast.Constant) and isinstance(node.value, bool):
            ok = False
        if isinstance(node, ast.Call):
            fname = getattr(node.func, "id", None)
            ok = isinstance(node.func, ast.Name) and (fname in FUNCTIONS or fname in ("_unit", "_in_range")) \
                and not node.keywords
            if ok and fname in ("abs", "sqrt", "log10", "log", "exp") and len(node.args) != 1:
                raise ParameterError(f"--select {src!r}: {fname}() takes one argument")
            if not ok:
                raise ParameterError(f"--select {src!r}: function {fname or '?'}() is not allowed; use "
                                     f"{', '.join(FUNCTIONS)}")
        if not ok:
            raise ParameterError(f"--select {src!r}: '{ast.unparse(node) if hasattr(ast, 'unparse') else node}' is "
                                 f"not allowed; use column names, numbers, + - * / ** %, comparisons, and/or/not")
        if isinstance(node, ast.Name) and node.id not in FUNCTIONS and node.id not in ("_unit", "_in_range"):
            names.add(node.id)
        if isinstance(node, ast.Constant) and isinstance(node.value, str):
            parent_ok = any(isinstance(p, ast.Call) and getattr(p.func, "id", "") == "_unit" and node in p.args
                            for p in ast.walk(tree))
            if not parent_ok:
                raise ParameterError(f"--select {src!r}: text is not allowed; use numbers and column names")
    return Selection(text=src, tree=tree, names=names, uses_units=uses_units)


_BOX_PART = re.compile(r"^[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?(?:\s*(?:" + "|".join(LENGTH_UNITS) + r"))?$",
                       re.IGNORECASE)


def box_expression(spec: str) -> str:
    """``xmin,xmax,ymin,ymax[,zmin,zmax]`` -> 'xmin <= x < xmax and ...'; a one-line error otherwise."""
    parts = [p.strip() for p in str(spec).split(",")]
    if len(parts) not in (4, 6) or not all(parts):
        raise ParameterError(f"--box {spec!r}: give xmin,xmax,ymin,ymax or xmin,xmax,ymin,ymax,zmin,zmax")
    for p in parts:
        if not _BOX_PART.match(p):
            raise ParameterError(f"--box {spec!r}: {p!r} is not a number (with an optional length unit, e.g. 10 au)")
    axes = "xyz"[: len(parts) // 2]
    return " and ".join(f"({parts[2 * i]}) <= {a} < ({parts[2 * i + 1]})" for i, a in enumerate(axes))


def box_window(spec: str, udist: float = 1.0) -> tuple:
    """The (xmin, xmax, ymin, ymax) of a --box in code units (``udist``: the dump's length unit, cm)."""
    box_expression(spec)  # the same one-line errors
    out = []
    for p in [p.strip() for p in str(spec).split(",")][:4]:
        m = re.fullmatch(r"([+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)\s*([A-Za-z]*)", p)
        unit = m.group(2).lower()
        if unit and udist == 1.0:
            raise ParameterError(f"--box {spec!r} gives a length unit but the dump is in units of 1 (udist = 1): "
                                 f"give plain numbers in code units")
        out.append(float(m.group(1)) * (LENGTH_UNITS[unit] / udist if unit else 1.0))
    return tuple(out)


def combine(select: str | None, box: str | None) -> Selection | None:
    """The selection of ``--select`` and ``--box`` together (both must hold), or None."""
    texts = [t for t in ((f"({select})" if select else None), (box_expression(box) if box else None)) if t]
    return parse(" and ".join(texts)) if texts else None
