"""Selections: which particles a command reads and evaluates (``--select EXPR``, ``--box``).

An expression is parsed once, by the small parser below (not Python's: nothing is ever passed to
``eval`` or ``ast``), into a tree of allowed operations and evaluated on chunks of rows with numpy.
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

import re
from dataclasses import dataclass, field

import numpy as np

from .errors import ParameterError

#: length units accepted after a number, in cm
LENGTH_UNITS = {"cm": 1.0, "m": 1e2, "km": 1e5, "au": 1.496e13, "pc": 3.086e18, "kpc": 3.086e21,
                "rsun": 6.9595e10, "rearth": 6.371315e8, "rjup": 7.1492e9}
#: functions of one argument
UNARY_FUNCTIONS = {"abs": np.abs, "sqrt": np.sqrt, "log10": np.log10, "log": np.log, "exp": np.exp}
#: functions of two or more arguments (folded pairwise: never a third positional argument, which
#: numpy would take as ``out=`` and write into)
NARY_FUNCTIONS = {"min": np.minimum, "max": np.maximum}
FUNCTIONS = {**UNARY_FUNCTIONS, **NARY_FUNCTIONS}
DERIVED = re.compile(r"^(?:R|r|m|rho|index|[rR]_sink([0-9]+))$", re.ASCII)
#: the longest expression accepted (characters)
MAX_LENGTH = 100_000
#: how deep parentheses, function calls and ``**`` may nest
MAX_DEPTH = 32
#: the most unary operators in a row (after ``--`` and ``~~~`` cancel)
MAX_PREFIX = 64
#: the longest sink number (digits)
_MAX_SINK_DIGITS = 9

_TOKEN = re.compile(r"""
    (?P<ws>[ \t\r\n\f\v]+)
  | (?P<num>(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?)
  | (?P<name>[A-Za-z_][A-Za-z0-9_]*)
  | (?P<op>\*\*|<=|>=|==|!=|[-+*/%<>()&|~,:])
  | (?P<str>'[^']*'|"[^"]*")
  | (?P<bad>.)
""", re.VERBOSE | re.DOTALL | re.ASCII)
_KEYWORDS = {"and", "or", "not", "in"}
_CMP = {"<": np.less, "<=": np.less_equal, ">": np.greater, ">=": np.greater_equal, "==": np.equal,
        "!=": np.not_equal}
_ARITH = {"+": np.add, "-": np.subtract, "*": np.multiply, "/": np.true_divide, "%": np.mod}


def _show(text: str, limit: int = 60) -> str:
    """``text`` for a one-line message: repr, shortened to about ``limit`` characters."""
    return repr(text if len(text) <= limit else text[: limit - 3] + "...")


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


def _number(v):
    """``v`` as numbers (a bool array as 0/1 floats: numpy refuses arithmetic on bools)."""
    v = np.asarray(v)
    return v.astype(np.float64) if v.dtype == bool else v


def _readonly(a: np.ndarray) -> np.ndarray:
    v = a.view()
    v.flags.writeable = False
    return v


class _Env:
    def __init__(self, columns, index, sinks, massoftype, udist, hfact):
        self.c, self.index, self.sinks, self.mot, self.udist, self.hfact = \
            columns, index, sinks, massoftype, udist, hfact

    def name(self, n: str):
        # every value is float64 (integer columns and index too: no int64 wrap-around), and a column
        # of the caller's is only ever handed on read-only
        if n == "index":
            return _readonly(np.asarray(self.index, dtype=np.float64))
        if n in self.c:
            return _readonly(np.asarray(self.c[n], dtype=np.float64))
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
            k = int(m.group(1))
            if self.sinks is None or not 1 <= k <= len(self.sinks):
                raise ParameterError(f"--select uses sink {k} but the dump has "
                                     f"{0 if self.sinks is None else len(self.sinks)} sink(s)")
            s = self.sinks[k - 1]
            d2 = (x("x") - s[0]) ** 2 + (x("y") - s[1]) ** 2
            if n.startswith("r"):
                d2 = d2 + (x("z") - s[2]) ** 2
            return np.sqrt(d2)
        raise ParameterError(f"--select: unknown name '{n}'")

    def eval(self, node):
        kind = node[0]
        if kind == "num":
            return node[1]
        if kind == "unit":
            return node[1] * LENGTH_UNITS[node[2]] / self.udist
        if kind == "name":
            return self.name(node[1])
        if kind == "prefix":  # ops applied right to left
            v = self.eval(node[2])
            for op in reversed(node[1]):
                v = np.logical_not(v) if op == "~" else np.negative(_number(v))
            return v
        if kind == "arith":
            acc = self.eval(node[1])
            for op, operand in node[2]:
                acc = _ARITH[op](_number(acc), _number(self.eval(operand)))
            return acc
        if kind == "pow":  # a0 ** P1 (a1 ** P2 (a2 ...)), right to left
            operands, prefixes = node[1], node[2]
            v = self.eval(operands[-1])
            for i in range(len(operands) - 2, -1, -1):
                for op in reversed(prefixes[i]):
                    v = np.logical_not(v) if op == "~" else np.negative(_number(v))
                v = np.power(_number(self.eval(operands[i])), _number(v))
            return v
        if kind in ("and", "or"):
            f = np.logical_and if kind == "and" else np.logical_or
            acc = self.eval(node[1][0])
            for v in node[1][1:]:
                acc = f(acc, self.eval(v))
            return acc
        if kind == "cmp":
            left = self.eval(node[1])
            out = True
            for op, right in node[2]:
                r = self.eval(right)
                out = np.logical_and(out, _CMP[op](_number(left), _number(r)))
                left = r
            return out
        if kind == "range":
            v, a, b = (_number(self.eval(x)) for x in node[1:])
            return np.logical_and(v >= a, v < b)
        if kind == "call":
            fname, args = node[1], node[2]
            if fname in UNARY_FUNCTIONS:
                return UNARY_FUNCTIONS[fname](_number(self.eval(args[0])))
            f = NARY_FUNCTIONS[fname]
            acc = _number(self.eval(args[0]))
            for a in args[1:]:
                acc = f(acc, _number(self.eval(a)))  # exactly two arguments, never out=
            return acc
        raise AssertionError(kind)  # parse() builds nothing else


class _Parser:
    """Recursive descent over Python's precedence levels; same-level operators are collected into
    one flat node (a sum of 4,000 terms is one node, not 4,000 nested ones), unary operators in a
    row are counted in a loop, and only parentheses, calls and ``**`` nest (at most MAX_DEPTH)."""

    def __init__(self, src: str):
        self.src = src
        self.toks = []  # (kind, text, position)
        for m in _TOKEN.finditer(src):
            kind = m.lastgroup
            if kind == "ws":
                continue
            if kind == "bad":
                ch = m.group()
                hint = "; compare with ==" if ch == "=" else ""
                raise self.error(f"{ch!r} (character {m.start() + 1}) is not allowed{hint}; use column names, "
                                 f"numbers, + - * / ** %, comparisons, and/or/not")
            if kind == "str":
                raise self.error("text is not allowed; use numbers and column names")
            if kind == "name" and m.group() in _KEYWORDS:
                kind = "kw"
            self.toks.append((kind, m.group(), m.start()))
        self.toks.append(("end", "", len(src)))
        self.i = 0
        self.depth = 0
        self.names: set = set()
        self.uses_units = False

    def error(self, what: str) -> ParameterError:
        return ParameterError(f"--select {_show(self.src)}: {what}")

    def syntax(self, what: str = "") -> ParameterError:
        kind, text, pos = self.toks[self.i]
        at = "the end" if kind == "end" else f"{_show(text, 20)} (character {pos + 1})"
        return self.error(f"not a valid expression ({what or 'unexpected ' + at}); "
                          f"e.g. 'R < 10 and abs(z) < 0.1*R'")

    def peek(self, *texts) -> bool:
        kind, text, _ = self.toks[self.i]
        return kind in ("op", "kw") and text in texts

    def take(self, text: str) -> None:
        if not self.peek(text):
            raise self.syntax(f"expected {text!r} at " + ("the end" if self.toks[self.i][0] == "end" else
                                                          f"character {self.toks[self.i][2] + 1}"))
        self.i += 1

    def nest(self):
        self.depth += 1
        if self.depth > MAX_DEPTH:
            raise self.error(f"nested more than {MAX_DEPTH} levels deep (parentheses, calls, **); simplify it")

    def parse(self) -> tuple:
        tree = self.or_()
        if self.toks[self.i][0] != "end":
            raise self.syntax()
        return tree

    def _flat(self, kind, sub, word):
        first = sub()
        items = [first]
        while self.peek(word):
            self.i += 1
            items.append(sub())
        return first if len(items) == 1 else (kind, items)

    def or_(self):
        return self._flat("or", self.and_, "or")

    def and_(self):
        return self._flat("and", self.not_, "and")

    def not_(self):
        n = 0
        while self.peek("not"):
            self.i += 1
            n += 1
        v = self.comparison()
        return _prefix(["~"] * n, v, self) if n else v

    def comparison(self):
        left = self.bitor()
        if self.peek("in"):
            self.i += 1
            a = self.bitor()
            self.take(":")
            b = self.bitor()
            if self.peek(*_CMP, "in"):
                raise self.syntax("'NAME in A:B' cannot be chained; join conditions with and")
            return ("range", left, a, b)
        pairs = []
        while self.peek(*_CMP):
            op = self.toks[self.i][1]
            self.i += 1
            pairs.append((op, self.bitor()))
        if pairs and self.peek("in"):
            raise self.syntax("'NAME in A:B' cannot be chained; join conditions with and")
        return ("cmp", left, pairs) if pairs else left

    def bitor(self):
        return self._flat("or", self.bitand, "|")

    def bitand(self):
        return self._flat("and", self.arith, "&")

    def _arith(self, sub, ops):
        first = sub()
        rest = []
        while self.peek(*ops):
            op = self.toks[self.i][1]
            self.i += 1
            rest.append((op, sub()))
        return ("arith", first, rest) if rest else first

    def arith(self):
        return self._arith(self.term, ("+", "-"))

    def term(self):
        return self._arith(self.unary, ("*", "/", "%"))

    def prefixes(self) -> list:
        ops = []
        while self.peek("-", "+", "~"):
            op = self.toks[self.i][1]
            self.i += 1
            if op == "+":
                continue
            if op == "-" and ops and ops[-1] == "-":
                ops.pop()  # -(-v) is v
            elif op == "~" and len(ops) >= 2 and ops[-1] == ops[-2] == "~":
                ops.pop()  # not not not v is not v
            else:
                ops.append(op)
            if len(ops) > MAX_PREFIX:
                raise self.error(f"more than {MAX_PREFIX} unary operators in a row")
        return ops

    def unary(self):
        ops = self.prefixes()
        return _prefix(ops, self.power(), self)

    def power(self):
        operands = [self.atom()]
        prefixes = []
        start = self.depth
        while self.peek("**"):
            self.i += 1
            self.nest()
            prefixes.append(self.prefixes())
            operands.append(self.atom())
        self.depth = start
        return ("pow", operands, prefixes) if prefixes else operands[0]

    def atom(self):
        kind, text, pos = self.toks[self.i]
        if kind == "num":
            self.i += 1
            value = float(text)  # any length: the nearest double (inf past 1.8e308), never an OverflowError
            nk, nt, _ = self.toks[self.i]
            if nk == "name" and nt.lower() in LENGTH_UNITS:
                self.i += 1
                self.uses_units = True
                return ("unit", value, nt.lower())
            if nk in ("name", "num"):
                raise self.syntax()
            return ("num", value)
        if kind == "name":
            self.i += 1
            if self.peek("("):
                return self.call(text)
            m = DERIVED.match(text)
            if m and m.group(1) is not None:
                digits = m.group(1)
                if len(digits) > _MAX_SINK_DIGITS:
                    raise self.error(f"sink number {_show(digits, 20)} is too large; sinks are numbered 1 to the "
                                     f"dump's nptmass")
                if int(digits) == 0:
                    raise self.error(f"{text}: sinks are numbered from 1 (r_sink1 is the first)")
            self.names.add(text)
            return ("name", text)
        if self.peek("("):
            self.i += 1
            self.nest()
            v = self.or_()
            self.take(")")
            self.depth -= 1
            return v
        raise self.syntax()

    def call(self, fname: str):
        if fname not in FUNCTIONS:
            raise self.error(f"function {fname}() is not allowed; use {', '.join(FUNCTIONS)}")
        self.take("(")
        self.nest()
        args = []
        if not self.peek(")"):
            args.append(self.or_())
            while self.peek(","):
                self.i += 1
                args.append(self.or_())
        self.take(")")
        self.depth -= 1
        if fname in UNARY_FUNCTIONS and len(args) != 1:
            raise self.error(f"{fname}() takes one argument ({len(args)} given)")
        if fname in NARY_FUNCTIONS and len(args) < 2:
            raise self.error(f"{fname}() takes two or more arguments ({len(args)} given), e.g. {fname}(x, y)")
        return ("call", fname, args)


def _prefix(ops: list, v: tuple, parser: _Parser) -> tuple:
    return ("prefix", ops, v) if ops else v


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


#: the most a map window may be wider than high (or higher than wide): a map needs pixels both ways
MAX_WINDOW_ASPECT = 1e4


def check_window(win: tuple | list, what: str = "the map window") -> tuple:
    """``win`` = (xmin, xmax, ymin, ymax) as floats if it can be drawn: finite bounds, xmin < xmax and
    ymin < ymax, a finite width and height, an aspect ratio within :data:`MAX_WINDOW_ASPECT`; a
    one-line ParameterError otherwise (a reversed or zero box, 1e300 or -1e999 bounds, a centre at
    1e308 were internal errors)."""
    try:
        x0, x1, y0, y1 = (float(v) for v in win)
    except (TypeError, ValueError):
        raise ParameterError(f"{what}: give xmin,xmax,ymin,ymax") from None
    if not all(np.isfinite((x0, x1, y0, y1))):
        raise ParameterError(f"{what}: bounds ({x0:g}, {x1:g}, {y0:g}, {y1:g}) must be finite numbers")
    if not (x0 < x1 and y0 < y1):
        raise ParameterError(f"{what}: give xmin < xmax and ymin < ymax (got x {x0:g}..{x1:g}, y {y0:g}..{y1:g})")
    w, h = x1 - x0, y1 - y0
    if not (np.isfinite(w) and np.isfinite(h)) or max(w / h, h / w) > MAX_WINDOW_ASPECT:
        raise ParameterError(f"{what}: x {x0:g}..{x1:g} by y {y0:g}..{y1:g} cannot be drawn (width and height "
                             f"must be finite and within a factor {MAX_WINDOW_ASPECT:g} of each other)")
    return (x0, x1, y0, y1)


def empty_window_error(where: str, win: tuple, xyz: np.ndarray) -> ParameterError:
    """The one-line error of a map window that holds no gas particle: where the gas is."""
    x0, x1, y0, y1 = win
    span = ""
    ok = np.isfinite(xyz).all(axis=1) if len(xyz) else np.zeros(0, bool)
    if ok.any():
        lo, hi = xyz[ok, :2].min(axis=0), xyz[ok, :2].max(axis=0)
        span = f"; the gas spans x {lo[0]:.4g}..{hi[0]:.4g}, y {lo[1]:.4g}..{hi[1]:.4g} (code units)"
    return ParameterError(f"{where}: the map window x {x0:.4g}..{x1:.4g}, y {y0:.4g}..{y1:.4g} (code units) holds "
                          f"no gas particle, not even within 2h{span}; give a --box over the gas")
