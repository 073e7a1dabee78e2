"""Evaluation of a parsed ``--select`` tree (:mod:`phantomeos_cli.selection_grammar`) on a chunk of
rows with numpy: every value float64, the caller's columns handed on read-only."""
from __future__ import annotations

import numpy as np

from .errors import ParameterError
from .selection_grammar import _CMP, DERIVED, LENGTH_UNITS, NARY_FUNCTIONS, UNARY_FUNCTIONS

_ARITH = {"+": np.add, "-": np.subtract, "*": np.multiply, "/": np.true_divide, "%": np.mod}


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
