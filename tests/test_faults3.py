"""Issue 21 ("faults, round three"): one regression test (or a few) per numbered item of the issue,
named ``test_itemNN_...``.  docs/robustness.md says what each guarantees and what could not be made
safe."""
from __future__ import annotations

import time

import numpy as np
import pytest
from fault_tools import SAMPLES

from phantomeos_cli.errors import ParameterError
from phantomeos_cli.selection import parse


def _mask(expr: str, cols: dict, **kw) -> np.ndarray:
    return parse(expr).mask(cols, np.arange(1, len(next(iter(cols.values()))) + 1), **kw)


# ------------------------------------------------------------------ 8. --select hands a column to out=
def test_item08_max_with_three_arguments_never_writes_into_a_column():
    """numpy's third positional argument of maximum is out=: 'max(u, 1e3, u)' overwrote u with
    max(u, 1e3), and T of every particle of the star became 9.16e9 K.  Now min/max fold any number
    of arguments pairwise, and columns reach the evaluator read-only."""
    import phantomeos_cli as pe

    full = pe.recompute(SAMPLES / "star_00000")
    sel = pe.recompute(SAMPLES / "star_00000", select="max(u, 1e3, u) > 0")
    np.testing.assert_array_equal(sel.index, full.index)
    np.testing.assert_array_equal(sel.result["temperature"], full.result["temperature"])
    u = np.array([1.0, 5.0, 2.0])
    keep = u.copy()
    assert _mask("max(u, 3, u) > 2.5", {"u": u}).tolist() == [True, True, True]
    assert _mask("min(u, 3, 4, u) < 2.5", {"u": u}).tolist() == [True, False, True]
    np.testing.assert_array_equal(u, keep)


@pytest.mark.parametrize("expr,what", [("min(x)", "two or more"), ("max()", "two or more"),
                                       ("abs(x, y)", "one argument"), ("sqrt()", "one argument")])
def test_item08_arity_is_checked(expr, what):
    with pytest.raises(ParameterError, match=what):
        parse(expr)


# ------------------------------------------------------------------ 9. integer literals past int64
def test_item09_big_integer_literals_are_doubles_not_wrapped_int64():
    x = np.array([-1e300, -1.0, 0.0, 1.0, 1e300])
    idx = {"x": x}
    assert _mask("x < 10**400", idx).all()  # 10**400 is inf as a double; it kept half (wrapped to 0)
    assert _mask("index < 2**64", idx).all()  # kept nothing (2**64 wrapped to 0)
    assert _mask("index < 99999999999999999999999", idx).all()
    assert not _mask("x > 1" + "0" * 5000, idx).any()  # a 5,000-digit literal: inf, not an error
    assert _mask("index * index * index * index * index * index * index * index < 1e30", idx).all()


# ------------------------------------------------------------------ 18. linear-time parsing
def test_item18_a_sum_of_4000_unit_terms_parses_and_evaluates():
    """4,000 '1au' terms (24 KB) took 218 s (the unit pass walked the whole tree per term).  Now one
    flat node; here only checked to finish inside a generous timeout, and to be right."""
    expr = " + ".join(["1au"] * 4000) + " > 3999 au"
    t0 = time.perf_counter()
    sel = parse(expr)
    out = sel.mask({"x": np.zeros(3)}, np.arange(1, 4), udist=1.496e13)
    assert time.perf_counter() - t0 < 60  # was 218 s; a hang guard, not a benchmark
    assert out.all() and sel.uses_units


# ------------------------------------------------------------------ 21. internal errors of --select
HOSTILE = ["min(x)", "min(x,y,z,h) < 0 and max()", "_unit()", "_unit(1,'zz')", "_in_range(x)", "r_sink0 < 1",
           "r_sink" + "7" * 5000 + " < 1", " + ".join(["x"] * 1500) + " >", "-" * 30000 + "x <",
           "(" * 5000 + "x" + ")" * 5000 + " > 1", "2" + "**2" * 3000 + " > 1", "~" * 3001 + "-~" * 100 + "x",
           "x < 1e", "1_000 < x", "x < \u0661\u0662", "x = 1", "x < 1 +", "x in 1:", "0 < x in 1:2", "abs(x,)",
           "max(x, out=x) > 1", "x.real > 0", "lambda: 1", "'" * 3, "x" * 200_000, "\0", "x < 1j"]


@pytest.mark.parametrize("expr", HOSTILE, ids=range(len(HOSTILE)))
def test_item21_hostile_selections_are_one_line_errors(expr):
    with pytest.raises(ParameterError) as info:
        parse(expr)
    msg = str(info.value)
    assert "\n" not in msg and len(msg) < 400 and msg.startswith("--select"), msg


def test_item21_sink_names_are_checked_against_the_dump():
    from phantomeos_cli.pipeline import recompute_dump

    with pytest.raises(ParameterError, match="sink 2 but the dump has 1"):
        recompute_dump(SAMPLES / "disc_00000", select="r_sink2 < 1")
    with pytest.raises(ParameterError, match="sink 1 but the dump has 0"):
        recompute_dump(SAMPLES / "star_00000", select="r_sink1 < 1")


def test_item21_the_grammar_keeps_pythons_precedence():
    x = np.array([-2.0, 0.5, 3.0])
    c = {"x": x, "y": np.array([1.0, 0.0, 1.0])}
    assert _mask("-2**2 == -4", c).all() and _mask("2**-1 == 0.5", c).all() and _mask("2**3**2 == 512", c).all()
    assert _mask("1 < x < 4", c).tolist() == [False, False, True]
    assert _mask("x in -2:1", c).tolist() == [True, True, False]
    assert _mask("not x > 0 or y == 0", c).tolist() == [True, True, False]
    assert _mask("(x > 0) & (y > 0) | (x < -1)", c).tolist() == [True, False, True]
    assert _mask("(x > 0) - (y > 0) == 0", c).tolist() == [False, False, True]  # bools as 0/1
    assert _mask("--x == x and ~~~(x > 0) == (x <= 0)", c).all()
    assert _mask("x % 2 == 1", c).tolist() == [False, False, True]
