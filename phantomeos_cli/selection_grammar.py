"""The ``--select`` grammar: its tokenizer and parser (names, functions, units and limits of the
language; :mod:`phantomeos_cli.selection` documents it).  The parser turns the text into a tree of
tuples; :mod:`phantomeos_cli.selection_eval` evaluates the tree on chunks of rows."""
from __future__ import annotations

import re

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


def _show(text: str, limit: int = 60) -> str:
    """``text`` for a one-line message: repr, shortened to about ``limit`` characters."""
    return repr(text if len(text) <= limit else text[: limit - 3] + "...")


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
