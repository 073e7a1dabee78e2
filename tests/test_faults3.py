"""Issue 21 ("faults, round three"): one regression test (or a few) per numbered item of the issue,
named ``test_itemNN_...``.  docs/robustness.md says what each guarantees and what could not be made
safe."""
from __future__ import annotations

import os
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


# ------------------------------------------------------------------ 10. .in values checked like --set
def _star_with_in(tmp_path, line: str):
    import shutil

    shutil.copy(SAMPLES / "star_00000", tmp_path / "star_00000")
    text = (SAMPLES / "star.in").read_text()
    (tmp_path / "star.in").write_text(text.replace("mu =          0.6", line, 1))
    assert line in (tmp_path / "star.in").read_text()
    return tmp_path / "star_00000"


@pytest.mark.parametrize("line,what", [("mu = -0.6", "minimum 0"), ("mu = 0", "minimum 0"),
                                       ("mu = 1_000", "not a valid float"),
                                       ("mu = \u0661.\u0662", "not a valid float"), ("mu = 0x10", "not a valid"),
                                       ("mu = NaN", "not a finite")])
def test_item10_infile_values_are_checked_like_set(tmp_path, line, what):
    """gmw = -0.6 in the .in gave T down to -7.4e6 K with exit 0; mu = 0 gave T = 0; 1_000 and Unicode
    digits were read as numbers (Python's float(); Fortran reads neither)."""
    from fault_tools import run

    from phantomeos_cli.pipeline import recompute_dump

    dump = _star_with_in(tmp_path, line)
    with pytest.raises(ParameterError, match=what) as info:
        recompute_dump(dump)
    assert "star.in" in str(info.value) and "\n" not in str(info.value)
    proc = run(["recompute", dump, "-o", tmp_path / "o.h5"])
    assert proc.returncode == 1 and "star.in" in proc.stderr and "Traceback" not in proc.stderr
    assert not (tmp_path / "o.h5").exists()


@pytest.mark.parametrize("text,value", [("1.2", 1.2), ("1.2d0", 1.2), ("12D-1", 1.2), ("0.12e+1", 1.2),
                                        (".12E1", 1.2), ("1.2q0", 1.2), ("12.-1", 1.2)])
def test_item10_fortran_number_syntax_is_read(tmp_path, text, value):
    """What Fortran's list-directed read takes (d and q exponents, a signed exponent without a
    letter) gives the same answer as --set mu=1.2."""
    import phantomeos_cli as pe

    dump = _star_with_in(tmp_path, f"mu = {text}")
    a = pe.recompute(dump)
    b = pe.recompute(dump, overrides={"mu": value})
    assert a.params.sources["mu"] == ".in"
    np.testing.assert_array_equal(a.result["temperature"], b.result["temperature"])


def test_item10_ieos_text_uses_fortran_syntax():
    from phantomeos_cli.eos.registry import as_ieos
    from phantomeos_cli.errors import UnsupportedEOSError

    assert as_ieos("2") == 2 and as_ieos("2d0") == 2 and as_ieos(" 12 ") == 12
    for bad in ("1_2", "\u0661\u0662", "0x2", "2.5"):
        with pytest.raises(UnsupportedEOSError):
            as_ieos(bad)


# ------------------------------------------------------------------ 11. per-particle parameters checked
def test_item11_per_particle_parameters_are_checked():
    from phantomeos_cli import compute

    rho, u = np.full(3, 1e-6), np.full(3, 1e12)
    with pytest.raises(ParameterError, match=r"mu: 2 of 3 per-particle value\(s\) .* index 1"):
        compute(12, rho, u=u, params={"mu": np.array([0.6, -1.0, 0.0])})  # gave T = -8018 K, unflagged
    with pytest.raises(ParameterError, match="not finite"):
        compute(12, rho, u=u, params={"mu": np.array([0.6, np.nan, 0.6])})
    for X in (np.array([0.7, 1.2, 0.7]), np.array([0.7, -0.1, 0.7])):
        with pytest.raises(ParameterError, match="X: 1 of 3"):
            compute(20, rho, u=u, params={"X": X, "Z": 0.02})
    with pytest.raises(ParameterError, match=r"Y = 1 - X - Z = -0.2"):
        compute(20, rho, u=u, params={"X": 0.7, "Z": 0.5})
    with pytest.raises(ParameterError, match="1 of 3 particle"):
        compute(20, rho, u=u, params={"X": np.array([0.7, 0.9, 0.7]), "Z": 0.02 + np.array([0, 0.2, 0])})
    ok = compute(20, rho, u=u, params={"X": 0.7, "Z": 0.3})  # Y = -5.6e-17 in floating point: allowed
    assert np.isfinite(ok["temperature"]).all()
    good = compute(12, rho, u=u, params={"mu": np.array([0.6, 1.2, 2.4])})
    assert np.isfinite(good["temperature"]).all() and not good.flags


# ------------------------------------------------------------------ 12. ieos 20 tests the residual
UNITS_SUN = {"udist": 6.9595e10, "umass": 1.9891e33, "utime": 1593.7103639003628}


def test_item12_a_tiny_guess_is_not_returned_as_a_root():
    """A guess of 1e-30 K came back as the converged temperature (the Newton step was tiny where the
    fit is flat); the root is 103194 K, the same as a cold start's."""
    from phantomeos_cli import compute

    kw = dict(u=[0.017229158977209644], params={"mu": 0.6, "X": 0.7, "Z": 0.02}, units=UNITS_SUN)
    warm = compute(20, [9.667353498374565], temperature=[1e-30], **kw)
    cold = compute(20, [9.667353498374565], **kw)
    assert warm.converged.all() and not warm.flags
    assert warm["temperature"][0] == pytest.approx(103194.11, rel=1e-6)
    assert warm["temperature"][0] == pytest.approx(cold["temperature"][0], rel=1e-11)


def test_item12_cold_start_at_tiny_u_meets_the_energy():
    """u below ~3e-9 erg/g: 6,106 of 40,000 points came back at T ~ 2e-27 K holding a quarter of the
    energy.  Now every point returned meets e(T) = rho u (to the residual bound, 1e-8 in ln e)."""
    from oracles.gasradrec import internal_energy

    from phantomeos_cli import compute
    from phantomeos_cli.eos.gasradrec import ionization as ion

    rng = np.random.default_rng(1)
    rho = 10 ** rng.uniform(-20, 6, 4000)
    u = 10 ** rng.uniform(-20, -8, 4000)
    r = compute(20, rho, u=u, params={"mu": 0.6, "X": 0.7, "Z": 0.02})
    T = r["temperature"]
    ok = np.isfinite(T)
    assert ok.sum() + sum(r.flags.values()) == rho.size and ok.sum() > 0.9 * rho.size
    e = internal_energy(rho[ok], T[ok], 0.7, 0.28, ion.eion_for(0))
    assert np.max(np.abs(np.log(e / (rho[ok] * u[ok])))) <= 1.01e-8


@pytest.mark.parametrize("rtol", ["0", "1e-16", "1e-15", "0.01"])
def test_item12_eos_rtol_is_bounded(rtol):
    from phantomeos_cli import compute

    with pytest.raises(ParameterError, match="eos_rtol"):
        compute(20, [1e-6], u=[1e12], params={"X": 0.7, "eos_rtol": rtol})


def test_item12_the_tightest_eos_rtol_converges_everywhere():
    from phantomeos_cli import compute

    rng = np.random.default_rng(2)
    rho, u = 10 ** rng.uniform(-20, 6, 4000), 10 ** rng.uniform(6, 20, 4000)
    r = compute(20, rho, u=u, params={"mu": 0.6, "X": 0.7, "Z": 0.02, "eos_rtol": 1e-14})
    assert r.converged.all() and not r.flags


# ------------------------------------------------------------------ 26. an .in line without '='
def test_item26_a_huge_bad_infile_line_is_quoted_short(tmp_path):
    from phantomeos_cli.io.infile import read_infile

    p = tmp_path / "run.in"
    p.write_text("ieos = 2\n" + "x" * 5_000_000 + "\n")
    with pytest.raises(ParameterError) as info:
        read_infile(p)
    msg = str(info.value)
    assert "run.in:2" in msg and "expected 'name = value'" in msg and len(msg) < 300


# ------------------------------------------------------------------ 13. ieos 25: negative P flagged
def test_item13_zerotemp_negative_pressure_is_flagged_and_kept():
    """Below ~1e-2 g/cm^3 Phantom's degenerate-electron formula gives P < 0 from round-off (documented as
    Phantom's): the value is kept (Phantom's) and now counted under a flag; --strict refuses it."""
    from phantomeos_cli import compute
    from phantomeos_cli.eos import zerotemp
    from phantomeos_cli.errors import StrictModeError

    rho = np.logspace(-8, 4, 2000)
    r = compute(25, rho)
    neg = r["pressure"] < 0
    assert 0 < neg.sum() < rho.size and rho[neg].max() < 1e-2
    assert r.flags == {zerotemp.FLAG_P_NEGATIVE: int(neg.sum())}
    np.testing.assert_array_equal(r.flag_masks[zerotemp.FLAG_P_NEGATIVE], neg)
    P, _ = zerotemp.zerotemp_cgs(rho, 2.0)  # the formula itself: the value is Phantom's, not replaced
    np.testing.assert_array_equal(r["pressure"], P / rho * rho)  # P/rho * rho, as Phantom's ponrho
    with pytest.raises(StrictModeError, match="P < 0"):
        compute(25, rho, strict=True)
    assert not compute(25, np.logspace(3, 8, 50)).flags


# ------------------------------------------------------------------ 15. check's numeric options
@pytest.mark.parametrize("opt", ["--tmin", "--tmax", "--jump-factor"])
@pytest.mark.parametrize("value", ["nan", "inf", "-inf", "NaN"])
def test_item15_check_refuses_nonfinite_thresholds(opt, value):
    from click.testing import CliRunner

    from phantomeos_cli.cli import cli

    res = CliRunner().invoke(cli, ["check", str(SAMPLES / "star_00000"), opt, value])
    assert res.exit_code == 2 and "not a finite number" in res.output and "within" not in res.output


def test_item15_check_jump_factor_must_exceed_one():
    from click.testing import CliRunner

    from phantomeos_cli.cli import cli

    assert CliRunner().invoke(cli, ["check", str(SAMPLES / "star_00000"), "--jump-factor", "1"]).exit_code == 2
    ok = CliRunner().invoke(cli, ["check", str(SAMPLES / "star_00000"), "--tmin", "1", "--tmax", "1e9",
                                  "--jump-factor", "3"])
    assert ok.exit_code == 0, ok.output


# ------------------------------------------------------------------ 22. plot --kind map windows
@pytest.mark.parametrize("args,what", [
    (["--box", "100,200,100,200"], "holds no gas particle"),
    (["--box", "10,0,0,10"], "xmin < xmax"),
    # a second window of the same message: slow tier (each case is a plotting process, 3-4 s of CPU)
    pytest.param(["--box", "0,0,0,0"], "xmin < xmax", marks=pytest.mark.slow),
    (["--box", "0,1e300,0,10"], "cannot be drawn"),
    (["--box", "-1e999,10,0,10"], "must be finite"),
    pytest.param(["--box", "-1e308,1e308,0,10"], "cannot be drawn", marks=pytest.mark.slow),
    (["--centre", "1e308,0,0"], "must be finite"),
])
def test_item22_map_windows_that_cannot_be_drawn_are_one_line_errors(tmp_path, args, what):
    from fault_tools import run

    out = tmp_path / "m.png"
    proc = run(["plot", SAMPLES / "disc_00000", "--kind", "map", *args, "-o", out, "--size", "300x240",
                "--dpi", "50"])
    assert proc.returncode == 1 and "Traceback" not in proc.stderr and "internal error" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and what in lines[0] and "disc_00000" in lines[0], proc.stderr
    assert not out.exists()


def test_item22_check_window_accepts_what_can_be_drawn():
    from phantomeos_cli.selection import check_window

    assert check_window(("0", 1, -1, 1.5)) == (0.0, 1.0, -1.0, 1.5)
    assert check_window((0, 1e300, 0, 1e300)) == (0.0, 1e300, 0.0, 1e300)
    for bad in ((0, 1, 1, 1), (0, float("nan"), 0, 1), (0, 1, 0, 1e5), (1, 2, 3)):
        with pytest.raises(ParameterError):
            check_window(bad)


# ------------------------------------------------------------------ 23. non-UTF-8 bytes in names
def _bytes_run(args, **kw):
    import subprocess

    from fault_tools import EXE

    return subprocess.run([a.encode() if isinstance(a, str) else bytes(a) for a in EXE + args], capture_output=True,
                          timeout=300, **kw)


def test_item23_non_utf8_dump_and_folder_names(tmp_path):
    """A folder b'run\\xff' with dumps b'st\\xfe_0000N': HDF5 output was 'cannot write ... check the free
    space' (h5py refused the name in the provenance attributes), plot a TypeError (matplotlib refused
    it in the title).  Now every command works; text shows the bytes as escapes."""
    import shutil

    import h5py

    from phantomeos_cli.history import read_history

    run_dir = os.fsencode(tmp_path) + b"/run\xff"
    os.mkdir(run_dir)
    for i in (0, 1):
        shutil.copy(SAMPLES / "star_00000", run_dir + b"/st\xfe_0000%d" % i)
    shutil.copy(SAMPLES / "star.in", run_dir + b"/st\xfe.in")
    out = run_dir + b"/o/"
    p = _bytes_run(["recompute", run_dir, "-o", out])
    assert p.returncode == 0, p.stderr
    assert b"st\\xfe_00000" in p.stdout and b"Traceback" not in p.stderr
    assert sorted(os.listdir(out)) == [b"phantom-eos-run.csv", b"st\xfe_00000.eos.h5", b"st\xfe_00001.eos.h5"]
    with h5py.File(out + b"st\xfe_00000.eos.h5", "r") as f:
        assert f["temperature"].shape == (3000,)
    rows = read_history(os.fsdecode(out + b"phantom-eos-run.csv"))
    assert [r["dump"] for r in rows] == ["st\\xfe_00000", "st\\xfe_00001"]
    p = _bytes_run(["plot", run_dir + b"/st\xfe_00000", "-o", run_dir + b"/p\xfc.png", "--data",
                    run_dir + b"/p\xfc.csv", "--size", "300x240", "--dpi", "50"])
    assert p.returncode == 0, p.stderr
    assert os.path.getsize(run_dir + b"/p\xfc.png") > 0
    assert open(run_dir + b"/p\xfc.csv", "rb").read().decode("utf-8").startswith("#")
    p = _bytes_run(["plot", out + b"phantom-eos-run.csv", "--kind", "history", "-o", run_dir + b"/h.png",
                    "--size", "300x240", "--dpi", "50"])
    assert p.returncode == 0, p.stderr
    p = _bytes_run(["info", run_dir + b"/missing\xff_00000"])
    assert p.returncode != 0 and b"missing\\xff_00000" in p.stderr and b"\\udc" not in p.stderr


# ------------------------------------------------------------------ 24. history CSV reader
def _history_csv(tmp_path) -> bytes:
    from phantomeos_cli.history import HISTORY_COLUMNS, write_history

    rows = [{c: None for c in HISTORY_COLUMNS} | {"dump": f"disc_0000{i}", "time_code": float(i), "ieos": 3,
                                                  "n": 100, "T_min": 10.0, "T_median": 20.0 + i, "T_max": 30.0}
            for i in range(3)]
    p = tmp_path / "good.csv"
    write_history(p, rows)
    return p.read_bytes()


@pytest.mark.parametrize("case,what", [
    ("empty", "is empty"), ("blank", "is empty"), ("header", "no rows"), ("truncated", "truncated"),
    ("text", "is not a number"), ("binary", "binary"), ("latin1", "not UTF-8"), ("other", "not a run summary"),
    ("intfloat", "is not an integer"),
])
def test_item24_history_plot_of_a_bad_csv_is_one_line(tmp_path, case, what):
    from click.testing import CliRunner

    from phantomeos_cli.cli import cli

    good = _history_csv(tmp_path)
    header, body = good.split(b"\n", 1)
    raw = {"empty": b"", "blank": b"\n\n  \n", "header": header + b"\n", "truncated": good[: len(good) - 40],
           "text": good.replace(b",20.0,", b",warm,", 1), "binary": bytes(range(256)) * 4,
           "latin1": good.replace(b"disc_00001", b"disc_\xe90001"), "other": b"a,b,c\n1,2,3\n",
           "intfloat": good.replace(b",3,100,", b",3,100.5,", 1)}[case]
    assert raw != good
    bad = tmp_path / f"{case}.csv"
    bad.write_bytes(raw)
    out = tmp_path / "h.png"
    res = CliRunner().invoke(cli, ["plot", str(bad), "--kind", "history", "-o", str(out)])
    assert res.exit_code == 1 and not out.exists(), res.output
    errors = [ln for ln in res.output.splitlines() if ln.startswith("Error:")]
    assert len(errors) == 1 and what in errors[0] and bad.name in errors[0], res.output
    assert "internal error" not in res.output and "Traceback" not in res.output


def test_item24_a_good_history_reads_back(tmp_path):
    from phantomeos_cli.history import read_history

    (tmp_path / "g.csv").write_bytes(_history_csv(tmp_path))
    rows = read_history(tmp_path / "g.csv")
    assert [r["T_median"] for r in rows] == [20.0, 21.0, 22.0] and rows[0]["n"] == 100 and rows[0]["P_min"] is None


# ------------------------------------------------------------------ 28. CSV formula injection
@pytest.mark.parametrize("name", ["=HYPERLINK(\"http://x\")", "+1", "-2+3", "@SUM(A1)", "'=quoted"])
def test_item28_formula_names_are_escaped_in_csvs_and_read_back(tmp_path, name):
    import csv

    from phantomeos_cli.analysis.plots import write_data
    from phantomeos_cli.history import HISTORY_COLUMNS, read_history, write_history

    p = tmp_path / "run.csv"
    write_history(p, [{c: None for c in HISTORY_COLUMNS} | {"dump": name + "_00000", "time_code": -1.5, "ieos": 2,
                                                            "n": 3}])
    cells = list(csv.reader(p.open()))[1]
    assert cells[0] == "'" + name + "_00000" and cells[1] == "-1.5"  # text escaped, numbers not
    assert read_history(p)[0]["dump"] == name + "_00000"
    write_data({"dump": [name], "T": [-3.0]}, tmp_path / "d.csv")
    cells = list(csv.reader(line for line in (tmp_path / "d.csv").open() if not line.startswith("#")))[1]
    assert cells == ["'" + name, "-3.0"]


def test_item28_a_run_of_formula_named_dumps(tmp_path):
    import csv
    import shutil

    from click.testing import CliRunner

    from phantomeos_cli.cli import cli

    for i in (0, 1):
        shutil.copy(SAMPLES / "star_00000", tmp_path / f"=cmd_0000{i}")
    shutil.copy(SAMPLES / "star.in", tmp_path / "=cmd.in")
    res = CliRunner().invoke(cli, ["recompute", str(tmp_path), "-o", str(tmp_path / "o") + "/"])
    assert res.exit_code == 0, res.output
    rows = list(csv.DictReader((tmp_path / "o" / "phantom-eos-run.csv").open()))
    assert [r["dump"] for r in rows] == ["'=cmd_00000", "'=cmd_00001"]


# ------------------------------------------------------------------ 27. messages
def test_item27_plot_data_with_a_wrong_suffix_writes_nothing(tmp_path):
    from click.testing import CliRunner

    from phantomeos_cli.cli import cli

    res = CliRunner().invoke(cli, ["plot", str(SAMPLES / "star_00000"), "--data", str(tmp_path / "x.png"),
                                   "-o", str(tmp_path / "y.png"), "--size", "300x240", "--dpi", "50"])
    assert res.exit_code == 1 and "ending in .csv" in res.output
    assert list(tmp_path.iterdir()) == []


def _two_bad_dumps(tmp_path):
    d = tmp_path / "run"
    d.mkdir()
    for i in (0, 1):
        (d / f"star_0000{i}").write_bytes(b"\0" * 100)
    return d


def test_item27_all_failed_says_nothing_was_written_and_names_no_summary(tmp_path):
    from fault_tools import run

    d = _two_bad_dumps(tmp_path)
    p = run(["recompute", d, "-o", tmp_path / "o3/"])
    assert p.returncode == 1
    assert "2 of 2 dumps failed" in p.stderr and "nothing was written" in p.stderr
    assert "the others were written" not in p.stderr + p.stdout
    assert "run summary" not in p.stderr + p.stdout and not (tmp_path / "o3" / "phantom-eos-run.csv").exists()


def test_item27_a_warning_of_one_dump_names_it_and_of_several_says_each(tmp_path):
    import shutil

    from fault_tools import run

    one = tmp_path / "one"
    one.mkdir()
    shutil.copy(SAMPLES / "star_00000", one / "star_00000")
    shutil.copy(SAMPLES / "disc_00000", one / "disc_00000")
    shutil.copy(SAMPLES / "disc.in", one / "disc.in")
    p = run(["recompute", one])
    assert p.returncode == 0, p.stderr
    assert "no .in file found beside star_00000" in p.stderr and "DUMP" not in p.stderr
    for i in (0, 1):
        shutil.copy(SAMPLES / "star_00000", tmp_path / f"s_0000{i}")
    p = run(["recompute", tmp_path / "s_00000", tmp_path / "s_00001", "-o", tmp_path / "o/"])
    assert p.returncode == 0, p.stderr
    assert "no .in file found beside each dump" in p.stderr and "(2 dumps)" in p.stderr and "DUMP" not in p.stderr


def test_item27_a_missing_path_hint_does_not_repeat_it(tmp_path):
    from fault_tools import run

    p = run(["info", tmp_path / "disc_00100"])
    assert p.returncode == 1 and "such as disc_00100" not in p.stderr and "disc_00100: no such file" in p.stderr
    (tmp_path / "disc_00100").write_bytes((SAMPLES / "disc_00000").read_bytes())
    p = run(["info", tmp_path / "disc_0010"])
    assert p.returncode == 1 and f"did you mean {tmp_path / 'disc_00100'}?" in p.stderr


def test_item27_check_of_a_missing_folder_is_a_usage_error(tmp_path):
    from fault_tools import run

    p = run(["check", tmp_path / "nosuch/"])
    assert p.returncode == 2 and "no such file or folder" in p.stderr and "Traceback" not in p.stderr
    assert len(p.stderr.strip().splitlines()) == 1


@pytest.mark.parametrize("cmd", ["recompute", "info", "plot", "check"])
def test_item27_an_unknown_set_name_is_a_usage_error(tmp_path, cmd):
    from fault_tools import run

    out = ["-o", tmp_path / "o.png"] if cmd == "plot" else (["-o", tmp_path / "o.h5"] if cmd == "recompute" else [])
    p = run([cmd, SAMPLES / "star_00000", "--set", "gamm=1.4", *out])
    assert p.returncode == 2 and "gamm" in p.stderr and "did you mean gamma?" in p.stderr, p.stderr
    assert len(p.stderr.strip().splitlines()) == 1 and "Usage:" not in p.stderr
    assert not list(tmp_path.iterdir())


# ------------------------------------------------------------------ 29. -j capped at the cores
def test_item29_jobs_are_capped_at_the_cores_with_a_message(tmp_path, monkeypatch):
    import shutil

    from click.testing import CliRunner

    from phantomeos_cli import batch, parallel
    from phantomeos_cli.cli import cli

    for i in range(4):
        shutil.copy(SAMPLES / "star_00000", tmp_path / f"star_0000{i}")
    shutil.copy(SAMPLES / "star.in", tmp_path / "star.in")
    seen = []

    def serial(tasks, nworkers, take, work, lost):
        seen.append(nworkers)
        for t in tasks:
            take(work(t))

    monkeypatch.setattr(batch, "run_processes", serial)
    monkeypatch.setattr(parallel, "available_cores", lambda: 2)
    res = CliRunner().invoke(cli, ["recompute", str(tmp_path), "-o", str(tmp_path / "o") + "/", "-j", "20"])
    assert res.exit_code == 0, res.output
    assert seen == [2] and "-j 20: this process may use 2 core(s); running 2 worker process(es)" in res.output
    rep = batch.recompute_run(tmp_path, tmp_path / "p", jobs=20)  # the Python API caps it too, and says so
    assert seen == [2, 2] and any(w.startswith("-j 20:") for w in rep.warnings) and len(rep.done) == 4


# ------------------------------------------------------------------ 1. stale temporaries: only ours
def test_item01_stale_cleanup_removes_only_what_it_can_prove_is_ours(tmp_path):
    """'.thesis.20251201.tmp' three days old in the run folder was deleted by the next recompute
    (any .X.<8 chars>.tmp older than a day).  Now only our marked name, owned by this user."""
    import shutil

    from fault_tools import run

    shutil.copy(SAMPLES / "star_00000", tmp_path / "star_00000")
    shutil.copy(SAMPLES / "star.in", tmp_path / "star.in")
    theirs = [tmp_path / ".thesis.20251201.tmp", tmp_path / ".star_00000.eos.h5.AbCd1234.tmp",
              tmp_path / ".x.phantom-eos-short.tmp"]
    ours = tmp_path / ".star_00000.eos.h5.phantom-eos-AbCd1234.tmp"
    three_days = time.time() - 3 * 86400
    for p in (*theirs, ours):
        p.write_bytes(b"mine")
        os.utime(p, (three_days, three_days))
    proc = run(["recompute", tmp_path / "star_00000"])
    assert proc.returncode == 0, proc.stderr
    assert all(p.read_bytes() == b"mine" for p in theirs) and not ours.exists()
    assert "removed 1 stale temporary file(s)" in proc.stderr


def test_item01_another_users_marked_file_is_left_alone(tmp_path):
    from phantomeos_cli.io.atomic import remove_stale_temporaries

    if os.geteuid() != 0:
        pytest.skip("needs root to give a file to another user")
    p = tmp_path / ".out.eos.h5.phantom-eos-AbCd1234.tmp"
    p.write_bytes(b"x")
    os.chown(p, 12345, 12345)
    os.utime(p, (time.time() - 3 * 86400,) * 2)
    assert remove_stale_temporaries(tmp_path) == [] and p.exists()


def test_item01_our_temporaries_carry_the_marker(tmp_path):
    from phantomeos_cli.io.atomic import TMP_PATTERN, atomic_output

    with atomic_output(tmp_path / "o.bin") as tmp:
        assert TMP_PATTERN.match(tmp.name) and ".phantom-eos-" in tmp.name
        tmp.write_bytes(b"1")
    assert (tmp_path / "o.bin").read_bytes() == b"1"


# ------------------------------------------------------------------ 5. outputs onto EOS tables
@pytest.mark.parametrize("fmt", ["h5", "phantom"])
def test_item05_output_onto_the_eos_table_the_run_reads_is_refused(tmp_path, fmt):
    """-o aimed at a MESA table the same run reads replaced the table.  Tables read are inputs."""
    import shutil

    from fault_tools import run, sha

    from phantomeos_cli.testing import mesa_tables

    tables = tmp_path / "tables"
    tables.mkdir()
    mesa_tables.write_uniform_tables(tables)
    table = tables / "output_DE_z0.02x0.60.bindata"  # one the star's X = 0.7, Z = 0.02 reads
    before = sha(table)
    shutil.copy(SAMPLES / "star_00000", tmp_path / "star_00000")
    shutil.copy(SAMPLES / "star.in", tmp_path / "star.in")
    proc = run(["recompute", tmp_path / "star_00000", "--set", "ieos=10", "--tables", tables, "-o", table,
                "--format", fmt])
    assert proc.returncode == 1 and "EOS table this run reads" in proc.stderr, proc.stderr
    assert sha(table) == before and not [p for p in tables.iterdir() if p.name.endswith(".tmp")]
    ok = run(["recompute", tmp_path / "star_00000", "--set", "ieos=10", "--tables", tables, "-o",
              tmp_path / "out.eos.h5"])
    assert ok.returncode == 0, ok.stderr


# ------------------------------------------------------------------ 20. HDF5 sink count
def _twin_with_sinks(tmp_path, nsink: int, nptmass) -> os.PathLike:
    import h5py
    from fault_tools import h5_twin

    twin = h5_twin(SAMPLES / "disc_00000", tmp_path / "disc_00000.h5")
    with h5py.File(twin, "a") as f:
        del f["sinks"]
        g = f.create_group("sinks")
        g.create_dataset("xyz", shape=(nsink, 3), dtype="f8", compression="gzip", chunks=(min(nsink, 65536), 3))
        g.create_dataset("m", shape=(nsink,), dtype="f8", compression="gzip", chunks=(min(nsink, 65536),))
        if nptmass is not None:
            f["header"]["nptmass"] = np.int32(nptmass)
    return twin


def test_item20_sink_count_is_checked_against_nptmass_before_reading(tmp_path):
    """1e7 sinks (zeros, gzip) in a small file with nptmass = 1: info took 182 s and 747 MB.  Now the
    count is compared with the header before any sink array is read: one line, at once."""
    from fault_tools import assert_clean_failure, run

    twin = _twin_with_sinks(tmp_path, 10_000_000, 1)
    assert twin.stat().st_size < 5_000_000
    t0 = time.perf_counter()
    line = assert_clean_failure(run(["info", twin], timeout=120), twin)
    assert "holds 10000000 sinks but the header says nptmass = 1" in line
    assert time.perf_counter() - t0 < 60  # a hang guard (it was 182 s), not a benchmark
    assert_clean_failure(run(["recompute", twin, "--set", "ieos=13", "-o", tmp_path / "o.h5"], timeout=120), twin)
    assert not (tmp_path / "o.h5").exists()


def test_item20_matching_or_unstated_sink_counts_are_read(tmp_path):
    from phantomeos_cli.io.hdf5 import MAX_SINKS_WITHOUT_NPTMASS, check_sink_count
    from phantomeos_cli.io.read import read_dump

    d = read_dump(_twin_with_sinks(tmp_path, 2, 2))
    assert d.sink_array().shape[0] == 2
    check_sink_count("f.h5", 5, {})  # no nptmass: a plausible count is accepted
    with pytest.raises(Exception, match="no nptmass"):
        check_sink_count("f.h5", MAX_SINKS_WITHOUT_NPTMASS + 1, {})


# ------------------------------------------------------------------ 2. two folders, one -o
def test_item02_same_dump_name_in_two_folders_into_one_output_is_refused(tmp_path):
    import shutil

    from fault_tools import run

    for sub in ("A", "B"):
        (tmp_path / sub).mkdir()
        for i in (0, 1):
            shutil.copy(SAMPLES / "disc_00000", tmp_path / sub / f"disc_0000{i}")
        shutil.copy(SAMPLES / "disc.in", tmp_path / sub / "disc.in")
    p = run(["recompute", tmp_path / "A", tmp_path / "B", "-o", tmp_path / "out/"])
    assert p.returncode == 1 and "would be written there" in p.stderr and "A/disc_00000" in p.stderr, p.stderr
    assert not (tmp_path / "out").exists() or not list((tmp_path / "out").iterdir())
    ok = run(["recompute", tmp_path / "A", "-o", tmp_path / "outA/"])
    assert ok.returncode == 0, ok.stderr


# ------------------------------------------------------------------ 3, 19, 25. dask
class _FakeFuture:
    def __init__(self, key, value=None):
        self.key, self.value = key, value

    def result(self):
        return self.value


class _FakeClient:
    """A dask Client stand-in: records task keys; ``done``: tasks complete at once, else never; ``workers``:
    how many workers the scheduler reports."""

    keys: list = []

    def __init__(self, address=None, timeout=None, done=True, workers=1):
        self.done, self.workers = done, workers

    def submit(self, work, t, pure, key):
        _FakeClient.keys.append(key)
        return _FakeFuture(key, work(t) if self.done else None)

    def scheduler_info(self):
        return {"workers": {f"w{i}": {} for i in range(self.workers)}}

    def cancel(self, futures):
        pass

    def close(self):
        pass


class _FakeCompleted:
    def __init__(self, futures, done):
        self.left = list(futures) if done else []
        self.never = not done

    def is_empty(self):
        return not self.left and not self.never

    def next_batch(self, block=False):
        out, self.left = self.left, []
        return out


def _fake_dask(monkeypatch, done=True, workers=1):
    import distributed

    _FakeClient.keys = []
    monkeypatch.setattr(distributed, "Client", lambda *a, **k: _FakeClient(*a, done=done, workers=workers, **k))
    monkeypatch.setattr(distributed, "as_completed", lambda futures: _FakeCompleted(futures, done))


def test_item03_dask_task_keys_are_unique_per_run(tmp_path, monkeypatch):
    """Keys phantom-eos-{i}-{name} were the same in two runs on one scheduler: run B got run A's results."""
    import shutil

    pytest.importorskip("distributed")
    from phantomeos_cli.batch import recompute_run

    shutil.copy(SAMPLES / "star_00000", tmp_path / "star_00000")
    shutil.copy(SAMPLES / "star.in", tmp_path / "star.in")
    _fake_dask(monkeypatch)
    a = recompute_run([tmp_path / "star_00000"], tmp_path / "a.eos.h5", scheduler="tcp://127.0.0.1:8786")
    keys_a = list(_FakeClient.keys)
    b = recompute_run([tmp_path / "star_00000"], tmp_path / "b.eos.h5", scheduler="tcp://127.0.0.1:8786")
    assert a.done and b.done and (tmp_path / "a.eos.h5").exists() and (tmp_path / "b.eos.h5").exists()
    assert len(keys_a) == 1 and len(_FakeClient.keys) == 2 and keys_a[0] not in _FakeClient.keys[1:]


def test_item04_dask_tasks_carry_absolute_paths_and_the_dump_is_checked(tmp_path, monkeypatch):
    import shutil

    pytest.importorskip("distributed")
    from phantomeos_cli import batch

    shutil.copy(SAMPLES / "star_00000", tmp_path / "star_00000")
    shutil.copy(SAMPLES / "star.in", tmp_path / "star.in")
    seen = []
    real = batch.process_dump

    def worker(t):
        seen.append(dict(t))
        return real(t)

    monkeypatch.setattr(batch, "process_dump", worker)
    monkeypatch.chdir(tmp_path)
    _fake_dask(monkeypatch)
    rep = batch.recompute_run(["star_00000"], "o/", scheduler="tcp://127.0.0.1:8786", infile="star.in")
    assert rep.done and (tmp_path / "o" / "star_00000.eos.h5").exists()
    t = seen[0]
    assert os.path.isabs(t["dump"]) and os.path.isabs(t["out"]) and os.path.isabs(t["options"]["infile"])
    t["dump_identity"] = (1, 2)  # another file at that path, as a worker on other storage would see
    bad = real(t)
    assert bad.status == "failed" and "worker sees another file" in bad.error


def test_item19_a_dask_cluster_without_workers_fails_the_dumps_left(tmp_path, monkeypatch):
    """kill -9 of the only dask worker: the run waited forever.  Now the dumps left fail after
    $PHANTOM_EOS_DASK_NO_WORKER_TIMEOUT seconds without a worker."""
    import shutil

    pytest.importorskip("distributed")
    from phantomeos_cli.batch import recompute_run

    shutil.copy(SAMPLES / "star_00000", tmp_path / "star_00000")
    shutil.copy(SAMPLES / "star.in", tmp_path / "star.in")
    _fake_dask(monkeypatch, done=False, workers=0)
    monkeypatch.setenv("PHANTOM_EOS_DASK_NO_WORKER_TIMEOUT", "0.5")
    t0 = time.monotonic()
    rep = recompute_run([tmp_path / "star_00000"], tmp_path / "o.eos.h5", scheduler="tcp://127.0.0.1:8786")
    assert time.monotonic() - t0 < 60
    assert len(rep.failed) == 1 and "no worker for 0.5 s" in rep.failed[0][1]


@pytest.mark.parametrize("address", ["garbage", "tcp://", "tcp://h:abc", "tls://", "inproc://x", "tcp://h:99999",
                                     "tcp://h:0", "http://h:80", "tcp://h", " "])
def test_item25_bad_scheduler_addresses_are_refused_at_once(tmp_path, address):
    from fault_tools import run

    t0 = time.monotonic()
    p = run(["recompute", SAMPLES / "star_00000", "-o", tmp_path / "o.h5", "--scheduler", address], timeout=60)
    assert p.returncode in (1, 2) and "--scheduler" in p.stderr and "Traceback" not in p.stderr, p.stderr
    assert len(p.stderr.strip().splitlines()) == 1 and time.monotonic() - t0 < 30
    assert not (tmp_path / "o.h5").exists()


def test_item25_good_scheduler_addresses_pass_the_check():
    from phantomeos_cli.executors import check_scheduler_address

    for a in ("local", "tcp://127.0.0.1:8786", "tcp://head-node.cluster:8786", "tls://[::1]:8786", "ucx://h:1"):
        assert check_scheduler_address(a) == a


# ------------------------------------------------------------------ 16. one dump of a run: its row
def test_item16_recomputing_one_dump_updates_its_row_in_the_run_summary(tmp_path):
    """After 'recompute run/star_00001 -o hh/ --set mu=1.2 --force' the run CSV kept the old row."""
    import shutil

    from fault_tools import run

    from phantomeos_cli.history import read_history

    r = tmp_path / "run"
    r.mkdir()
    for i in range(3):
        shutil.copy(SAMPLES / "star_00000", r / f"star_0000{i}")
    shutil.copy(SAMPLES / "star.in", r / "star.in")
    assert run(["recompute", r, "-o", tmp_path / "hh/"]).returncode == 0
    csv = tmp_path / "hh" / "phantom-eos-run.csv"
    before = {x["dump"]: x for x in read_history(csv)}
    p = run(["recompute", r / "star_00001", "-o", tmp_path / "hh/", "--set", "mu=1.2", "--force"])
    assert p.returncode == 0, p.stderr
    after = {x["dump"]: x for x in read_history(csv)}
    assert sorted(after) == ["star_00000", "star_00001", "star_00002"]
    assert after["star_00001"]["T_median"] == pytest.approx(2 * before["star_00001"]["T_median"], rel=1e-12)
    assert after["star_00000"] == before["star_00000"] and after["star_00002"] == before["star_00002"]
