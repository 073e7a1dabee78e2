"""ieos 16 (Shen NL3 table): reader round trip, an independent scalar port of Phantom's lookup and
branches, interpolation error against the analytic model (with a stated bound and its refinement),
off-table cases, missing table, and (when PHANTOM_EOS_TABLES holds it) Phantom's real table.

../shared has no Phantom numbers for ieos 16 (the table is not in Phantom's repository); Phantom's own
numbers on a synthetic table are compared in tests/test_tabulated_vs_phantom.py.  Here faithfulness is
also tested against a plain scalar transcription of eos_shen.f90 written with Python loops and the
math module.
"""
import math
import os
from pathlib import Path

import numpy as np
import pytest
from oracles import shen as oracle

from phantomeos_cli import compute
from phantomeos_cli.eos import tables
from phantomeos_cli.eos.shen import model as shen
from phantomeos_cli.errors import MissingInputError, TableNotFoundError
from phantomeos_cli.testing.shen_tables import PolytropePlusIdeal, shen_axes, shen_grid, write_shen_table

MODEL = PolytropePlusIdeal()


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    d = tmp_path_factory.mktemp("shen_small")
    write_shen_table(d)
    return d


def _table(d):
    return shen.load_shen(Path(d) / shen.FILENAME)


# ---------------------------------------------------------------------------------------------
# a scalar transcription of eos_shen.f90 (loops, math module), independent of the vectorised code
# ---------------------------------------------------------------------------------------------
def _l10(x):
    """libm log10 with Fortran's results for 0 (-inf) and negatives (nan)."""
    if x > 0 or x != x:
        return math.log10(x) if x == x else math.nan
    return -math.inf if x == 0 else math.nan


class ScalarShen:
    def __init__(self, path):
        g = shen.read_shen_table(path)
        self.nr, self.nt, self.ny = g["nr"], g["nt"], g["ny"]
        # Fortran-style accessors val(k, i, j) with 1-based indices
        self.g = g

    def v(self, name, k, i, j):
        return float(self.g[name][i - 1, j - 1, k - 1])

    @staticmethod
    def cint(v0, v1, v2, v3, u):
        return 1. / 2. * (((-v0 + 3. * v1 - 3. * v2 + v3) * u + (2. * v0 - 5. * v1 + 4. * v2 - v3)) * u
                          + (-v0 + v2)) * u + v1

    @staticmethod
    def lin(v0, v1, u):
        return (1. - u) * v0 + u * v1

    def cubic(self, name, grho, gtem, gye, iff, jff, kff):
        nr, nt, ny = self.nr, self.nt, self.ny
        r = [[None] * 5 for _ in range(5)]
        t = [None] * 5
        for j in range(1, 5):
            if (jff == 1 or jff == ny - 1) and j in (1, 4):
                continue
            for i in range(1, 5):
                if (iff == 1 or iff == nt - 1) and i in (1, 4):
                    continue
                jj, ii = jff - 2 + j, iff - 2 + i
                if kff == 1 or kff == nr - 1:
                    val = self.lin(self.v(name, kff, ii, jj), self.v(name, kff + 1, ii, jj), grho)
                else:
                    val = self.cint(*(self.v(name, kff + d, ii, jj) for d in (-1, 0, 1, 2)), grho)
                r[j][i] = val
        for j in range(1, 5):
            if (jff == 1 or jff == ny - 1) and j in (1, 4):
                continue
            if iff == 1 or iff == nt - 1:
                t[j] = self.lin(r[j][2], r[j][3], gtem)
            else:
                t[j] = self.cint(r[j][1], r[j][2], r[j][3], r[j][4], gtem)
        if jff == 1 or jff == ny - 1:
            return self.lin(t[2], t[3], gye)
        return self.cint(t[1], t[2], t[3], t[4], gye)

    def readeos(self, tin, yin, rin):
        """(p, e) or raises LookupError(reason)."""
        if tin >= 74.989 or tin < 0.0:
            raise LookupError("T")
        if rin >= 1.496 or rin < 1e-8:
            raise LookupError("rho")
        v = self.v
        for i in range(2, self.nt + 1):
            if v("t", 1, i - 1, 1) <= tin < v("t", 1, i, 1):
                iff = i - 1
                for j in range(2, self.ny + 1):
                    if v("y", 1, 1, j - 1) <= yin < v("y", 1, 1, j):
                        jff = j - 1
                        for k in range(2, self.nr + 1):
                            if v("d", k - 1, 1, 1) <= rin < v("d", k, 1, 1):
                                kff = k - 1
                                l10 = math.log10
                                grho = (l10(rin) - l10(v("d", kff, iff, jff))) / (
                                    l10(v("d", kff + 1, iff, jff)) - l10(v("d", kff, iff, jff)))
                                if iff == 1:
                                    gtem = (tin - v("t", kff, iff, jff)) / (v("t", kff, iff + 1, jff) - v("t", kff, iff, jff))
                                else:
                                    gtem = (l10(tin) - l10(v("t", kff, iff, jff))) / (
                                        l10(v("t", kff, iff + 1, jff)) - l10(v("t", kff, iff, jff)))
                                gye = (yin - v("y", kff, iff, jff)) / (v("y", kff, iff, jff + 1) - v("y", kff, iff, jff))
                                f = self.cubic("f", grho, gtem, gye, iff, jff, kff)
                                p = self.cubic("p", grho, gtem, gye, iff, jff, kff)
                                s = self.cubic("s", grho, gtem, gye, iff, jff, kff)
                                return p, f + tin * s
        raise LookupError("cell")

    # constants exactly as eos_shen.f90 spells them
    MevtoK, amu, fmtocm, Mevtoerg = 1.1604 * 1.e10, 1.660538921 * 1.e-24, 1.e-13, 1.60217733 * 1.e-6

    def ideal(self, rin, tin, yin):
        amu, fm3, MevtoK, Mevtoerg = self.amu, self.fmtocm ** 3, self.MevtoK, self.Mevtoerg
        mh, kb = 1.67 * 1.e-24, 1.38 * 1.e-16
        pre, _ = self.readeos(tin, yin, 1.0001 * 1.e-8)
        mu = (1.0001 * 1.e-8 * (amu / fm3)) * kb * (tin * MevtoK) / ((pre * Mevtoerg / fm3) * mh)
        pre_tmp = rin * (amu / fm3) * kb * (tin * MevtoK) / (mu * mh)
        return pre_tmp / (Mevtoerg / fm3)

    def clas(self, rin, tin, yin):
        amu, fm3, Mevtoerg = self.amu, self.fmtocm ** 3, self.Mevtoerg
        r1 = rin * 1.0001
        p0, _ = self.readeos(tin, yin, rin)
        p1, _ = self.readeos(tin, yin, r1)
        d = (p0 * Mevtoerg / fm3 - p1 * Mevtoerg / fm3) / (rin * (amu / fm3) - r1 * (amu / fm3))
        return math.sqrt(abs(d))

    def rel(self, rin, tin, yin):
        amu, fm3, Mevtoerg = self.amu, self.fmtocm ** 3, self.Mevtoerg
        r1 = rin * 1.0001
        p0, e0 = self.readeos(tin, yin, rin)
        p1, e1 = self.readeos(tin, yin, r1)
        c = 3.e10
        E0 = rin * (amu / fm3) * (c * c + e0 * Mevtoerg / amu)
        E1 = r1 * (amu / fm3) * (c * c + e1 * Mevtoerg / amu)
        return math.sqrt(abs(c * c * ((p0 * Mevtoerg / fm3 - p1 * Mevtoerg / fm3) / (E0 - E1))))

    def nl3(self, rho_cgs, T_K, yin=0.05):
        amu, fm3, Mevtoerg = self.amu, self.fmtocm ** 3, self.Mevtoerg
        rin = rho_cgs / (amu / fm3)
        tin = T_K / self.MevtoK
        if rin > 1e-8:
            p, _ = self.readeos(tin, yin, rin)
        else:
            rt = rin * (amu / fm3)
            tp = (_l10(tin) + 2.373) / 0.331 + 2
            lr = _l10(rt)
            if lr < tp and math.log10(1.000001 * 1.e-8 * (amu / fm3)) < tp:
                p, _ = self.readeos(tin, yin, 1.000001 * 1.e-8)
                p1, _ = self.readeos(tin, yin, 1.000002 * 1.e-8)
                p = p + (rin - 1.000001 * 1.e-8) * ((p - p1) / (1.000001 * 1.e-8 - 1.000002 * 1.e-8))
            elif lr < tp:
                x = 10 ** tp
                p = self.ideal(x * (fm3 / amu), tin, yin)
                p1 = self.ideal(x * (fm3 / amu) * 1.000001, tin, yin)
                p = p - (x - rt) * ((p1 - p) / (x * 1.000001 - x) * .9)
            else:
                p = self.ideal(rin, tin, yin)
        tp0 = (_l10(tin) + 2.373) / 0.331
        rt = rin * (amu / fm3)
        if rin > 0.1:
            cs = self.rel(rin, tin, yin)
        elif _l10(rt) > tp0:
            cs = self.clas(rin, tin, yin)
        else:
            cs = self.clas(10 ** tp0 * (fm3 / amu), tin, yin)
        return p * Mevtoerg / fm3, cs


# ---------------------------------------------------------------------------------------------
def test_reader_round_trip(tmp_path):
    grid = shen_grid(nr=12, nt=9, ny=5)
    path = write_shen_table(tmp_path, grid)
    assert path.stat().st_size == 12 * 9 * 5 * 56  # 4-byte markers + 6 float64 per record
    back = shen.read_shen_table(path)
    assert (back["nr"], back["nt"], back["ny"]) == (12, 9, 5)
    for c in ("t", "y", "d", "f", "p", "s"):
        np.testing.assert_array_equal(back[c], grid[c])
    raw = np.fromfile(path, dtype="<i4", count=14)
    assert raw[0] == 48 and raw[13] == 48


def test_reader_phantom_size_uses_phantom_dims(tmp_path):
    """A file with 328*109*53 records is read with Phantom's fixed dims (memory-mapped)."""
    path = write_shen_table(tmp_path, nr=328, nt=109, ny=53)
    tab = shen.load_shen(path)
    assert (tab.nr, tab.nt, tab.ny) == (328, 109, 53)
    assert tab.j0 == 1 and not tab.ybnd and tab.collapsed
    res, code = oracle.lookup(tab, np.array([1.0, 10.0]), np.array([1e-3, 0.3]))
    assert np.all(code == 0)
    np.testing.assert_allclose(res["p"], MODEL.pressure(np.array([1e-3, 0.3]), np.array([1.0, 10.0])), rtol=1e-4)


def test_bad_file_is_a_clear_error(tmp_path):
    p = tmp_path / shen.FILENAME
    p.write_bytes(b"\x00" * 112)
    with pytest.raises(MissingInputError, match="record markers"):
        shen.load_shen(p)
    p.write_bytes(b"\x00" * 100)
    with pytest.raises(MissingInputError, match="multiple"):
        shen.load_shen(p)


def test_matches_scalar_transcription_all_branches(small):
    """Kernel == scalar port of eos_shen.f90 over every branch (to round-off), and == the numpy
    oracle bit for bit."""
    ref = ScalarShen(small / shen.FILENAME)
    rng = np.random.default_rng(7)
    # densities from below the table (low-density extension) to near its top; T in K over the table
    n = 300
    logn = rng.uniform(-12.0, 0.17, n)
    rho = 10 ** logn * shen.AMU_FM3
    T = 10 ** rng.uniform(-2.5, 1.87, n) * shen.MEVTOK
    rho[:5] = 0.0  # rho = 0: extension with log10(0) = -inf
    T[5:10] = 0.0  # T = 0: first T row, turning point -inf
    p, cs, code = shen.eos_shen_nl3(_table(small), rho, T)
    for x, y in zip((p, cs, code), oracle.eos_shen_nl3(_table(small), rho, T)):
        np.testing.assert_array_equal(x, y)
    seen = set()
    for i in range(n):
        try:
            pr, csr = ref.nl3(rho[i], T[i])
        except LookupError as e:
            assert code[i] != 0, (i, rho[i], T[i], str(e))
            assert np.isnan(p[i]) and np.isnan(cs[i])
            seen.add(str(e))
            continue
        assert code[i] == 0
        assert p[i] == pytest.approx(pr, rel=1e-13, abs=0.0), (i, rho[i], T[i])
        assert cs[i] == pytest.approx(csr, rel=1e-12, abs=0.0), (i, rho[i], T[i])
    assert "rho" in seen  # the low-T classical sound speed below the table was exercised
    # every pressure branch was exercised
    rin = rho / shen.AMU_FM3
    tin = T / shen.MEVTOK
    with np.errstate(divide="ignore", invalid="ignore"):
        tp = (np.log10(tin) + 2.373) / 0.331 + 2
        low = rin <= 1e-8
        c1 = low & (np.log10(rin * shen.AMU_FM3) < tp) & (shen.LOG_EDGE1_CGS < tp)
        c2 = low & ~c1 & (np.log10(rin * shen.AMU_FM3) < tp)
    c3 = low & ~c1 & ~c2
    assert np.any(c1 & (code == 0)) and np.any(c2) and np.any(c3)
    # Phantom's ideal-gas continuations (c2: T < 0.226 MeV; c3) always end in an invalid-density
    # sound-speed lookup (its classical sound speed is then evaluated below the table), so no such
    # particle gets an answer from Phantom: all are flagged
    assert np.all(code[c2 | c3] == shen.BAD_RHO)
    assert np.any((rin > 0.1) & (code == 0)) and np.any((rin > 1e-8) & (rin < 0.1) & (code == 0))


def test_general_y_path_equals_collapsed(small):
    tab = _table(small)
    assert tab.collapsed
    rng = np.random.default_rng(3)
    t = 10 ** rng.uniform(-1, 1.8, 500)
    r = 10 ** rng.uniform(-7.9, 0.1, 500)
    for f in ("p", "f", "s"):
        a, _ = oracle.lookup(tab, t, r, (f,))
        b, _ = oracle.lookup(tab, t, r, (f,), force_general=True)
        np.testing.assert_array_equal(a[f], b[f])


def _peano_constants():
    """Catmull-Rom on unit-spaced nodes -1, 0, 1, 2 at u in [0, 1]:
    C = max_u int |K(t; u)| dt, where the error is int K f''' dt (Peano kernel, exact for quadratics),
    and L = max_u sum |weights| (Lebesgue constant)."""
    us = np.linspace(0.0, 1.0, 201)
    ts = np.linspace(-1.0, 2.0, 3001)
    nodes = np.array([-1.0, 0.0, 1.0, 2.0])
    C = L = 0.0
    for u in us:
        w = np.array([oracle.cint(*(np.eye(4)[m]), u) for m in range(4)])
        L = max(L, float(np.abs(w).sum()))
        k = (w[:, None] * np.maximum(nodes[:, None] - ts[None, :], 0.0) ** 2 / 2).sum(0) \
            - np.maximum(u - ts, 0.0) ** 2 / 2
        C = max(C, float(np.trapezoid(np.abs(k), ts) if hasattr(np, "trapezoid") else np.trapz(np.abs(k), ts)))
    return C, L


def _interior_points(nr, nt, ny, rng, n):
    """Points whose n_B and T stencils are fully cubic and do not touch the T = 0 row."""
    t, _, d = shen_axes(nr, nt, ny)
    lt, ld = np.log10(t[1:]), np.log10(d)
    x = rng.uniform(ld[1], ld[-3], n)
    y = rng.uniform(lt[2], lt[-3], n)  # T cell index >= 3 (1-based iff >= 3 over the full axis)
    return 10 ** x, 10 ** y, ld[1] - ld[0], lt[1] - lt[0]


def _bound(x, y, hx, hy, C, L):
    """|I_T I_n P - P| <= L C hx^3 max|P_xxx| + C hy^3 max|P_yyy| in x = log10 n, y = log10 T; the
    third derivatives of K n^G + n T grow with x and y, so their maxima are at the stencil's top corner."""
    ln10 = math.log(10.0)
    xm, ym = x + 2 * hx, y + 2 * hy
    n, T = 10 ** xm, 10 ** ym
    pxxx = (MODEL.Gamma * ln10) ** 3 * MODEL.K * n ** MODEL.Gamma + ln10 ** 3 * n * T
    pyyy = ln10 ** 3 * n * T
    return L * C * hx ** 3 * pxxx + C * hy ** 3 * pyyy


def test_interpolation_error_within_bound_and_shrinks(tmp_path):
    C, L = _peano_constants()
    assert 0.01 < C < 0.05 and 1.0 < L < 1.5
    rng = np.random.default_rng(11)
    worst = []
    for level, (nr, nt) in enumerate([(34, 28), (67, 55), (133, 109)]):
        d = tmp_path / f"lvl{level}"
        write_shen_table(d, nr=nr, nt=nt, ny=6)
        tab = _table(d)
        n, T, hx, hy = _interior_points(nr, nt, 6, rng, 4000)
        res, code = oracle.lookup(tab, T, n)
        assert np.all(code == 0)
        exact = MODEL.pressure(n, T)
        err = np.abs(res["p"] - exact)
        bound = _bound(np.log10(n), np.log10(T), hx, hy, C, L) + 1e-14 * np.abs(exact)
        assert np.all(err <= bound), f"level {level}: worst err/bound {np.max(err / bound):.3g}"
        worst.append(float(np.max(err / exact)))
    # third-order scheme: halving h should cut the error ~8x; demand at least 4x
    assert worst[1] < worst[0] / 4 and worst[2] < worst[1] / 4, worst


def test_compute_units_and_temperature(small):
    """compute(16): P, cs in code units; T [K] = the u column, untouched; P from the table in cgs."""
    units = {"udist": 1e6, "umass": 1.9891e33, "utime": 1.0}
    from phantomeos_cli.units import Units
    U = Units.from_mapping(units)
    nb = np.array([1e-3, 0.05, 0.5])
    rho_code = nb * shen.AMU_FM3 / U.unit_density
    T_K = np.array([2.0, 5.0, 20.0]) * shen.MEVTOK
    r = compute(16, rho_code, u=T_K, units=units, tables=str(small))
    assert not r.flags
    np.testing.assert_array_equal(r["temperature"], T_K)
    p_cgs = MODEL.pressure(nb, T_K / shen.MEVTOK) * shen.MEV_FM3
    np.testing.assert_allclose(r["pressure"] * U.unit_pressure, p_cgs, rtol=0.02)
    assert np.all(r["sound_speed"] > 0) and np.all(r["sound_speed"] * U.unit_velocity < 3e10)


def test_off_table_points_are_nan_and_counted(small):
    nb = np.array([0.01, 0.01, 1.4959, 1.0e-10, 0.01])
    T_MeV = np.array([80.0, -1.0, 5.0, 0.005, 5.0])
    rho = nb * shen.AMU_FM3
    r = compute(16, rho, u=T_MeV * shen.MEVTOK, tables=str(small))
    assert np.all(np.isnan(r["pressure"][:4])) and np.all(np.isnan(r["sound_speed"][:4]))
    assert np.isfinite(r["pressure"][4])
    assert r.flags[shen.FLAG_T_RANGE] == 2
    # n_B*1.0001 above 1.496 (sound speed) and the low-T classical sound speed below the table
    assert r.flags[shen.FLAG_RHO_RANGE] == 2
    with pytest.raises(Exception, match="Invalid density|stdin"):
        compute(16, rho, u=T_MeV * shen.MEVTOK, tables=str(small), strict=True)


def test_without_eni_phantom_is_fatal(small):
    r = compute(16, np.array([1e14, 1e13]), tables=str(small))
    assert np.all(np.isnan(r["pressure"])) and r.flags[shen.FLAG_NO_ENI] == 2


def test_missing_table_is_a_clear_error(tmp_path, monkeypatch):
    monkeypatch.delenv(tables.ENV_VAR, raising=False)
    monkeypatch.delenv("PHANTOM_DIR", raising=False)
    monkeypatch.chdir(tmp_path)
    with pytest.raises(TableNotFoundError) as exc:
        compute(16, np.array([1e14]), u=np.array([1e10]), tables=str(tmp_path / "nowhere"))
    msg = str(exc.value)
    assert "eos_binary_table.dat" in msg and "ieos=16" in msg and "\n" not in msg


def test_real_phantom_table():
    base = os.environ.get(tables.ENV_VAR)
    if not base:
        pytest.skip(f"{tables.ENV_VAR} not set: no real Shen table to read (eos_binary_table.dat; Phantom downloads "
                    "it from https://zenodo.org/records/13163155, datafiles.f90); Phantom's numbers on a synthetic "
                    "table: tests/test_tabulated_vs_phantom.py")
    try:
        path = shen.find_table(base)
    except TableNotFoundError:
        pytest.skip(f"{tables.ENV_VAR}={base} holds no eos_binary_table.dat (Phantom's data/eos/shen)")
    tab = shen.load_shen(path)
    assert (tab.nr, tab.nt, tab.ny) == (shen.NR, shen.NT, shen.NY)
    assert tab.t_axis[0] == 0.0 and tab.y_axis[1] == pytest.approx(0.05) and tab.d_axis[0] == pytest.approx(1e-8)
    rho = np.array([0.01, 0.1, 0.3]) * shen.AMU_FM3
    T = np.array([1.0, 5.0, 20.0]) * shen.MEVTOK
    p, cs, code = shen.eos_shen_nl3(tab, rho, T)
    assert np.all(code == 0) and np.all(p > 0) and np.all((cs > 0) & (cs < 3e10))
    ref = ScalarShen(path)
    for i in range(3):
        pr, csr = ref.nl3(rho[i], T[i])
        assert p[i] == pytest.approx(pr, rel=1e-13) and cs[i] == pytest.approx(csr, rel=1e-12)


# ---------------------------------------------------------------------------------------------
# the compiled kernel against the numpy oracle; behaviours learned from compiled Phantom
# ---------------------------------------------------------------------------------------------
def _custom_table(tmp, y_axis, jitter=0.0, seed=0):
    """A small table with a chosen Y_p axis (0.05 on a node, inside a cubic cell, in the first cell)
    and optionally a density axis that is not log-uniform."""
    nr, nt = 34, 28
    t, _, d = shen_axes(nr, nt, len(y_axis))
    if jitter:
        ld = np.log10(d)
        step = ld[1] - ld[0]
        ld[1:-1] += np.random.default_rng(seed).uniform(-jitter, jitter, nr - 2) * step
        d = 10 ** ld
        d[0] = 1.0e-8
    T, Y, D = np.meshgrid(t, np.asarray(y_axis, dtype=float), d, indexing="ij")
    yf = 1 + 7 * (Y - 0.05) ** 2
    g = {"t": T, "y": Y, "d": D, "f": MODEL.free_energy(D, T, Y) * yf, "p": MODEL.pressure(D, T, Y) * yf,
         "s": MODEL.entropy(D, T, Y)}
    return write_shen_table(tmp, g)


def _all_branch_inputs(tab, rng, n=4000):
    nb = 10 ** rng.uniform(-14, 0.25, n)
    TM = np.where(rng.uniform(size=n) < 0.1, rng.uniform(0, 0.17, n), 10 ** rng.uniform(-3.5, 1.95, n))
    k = rng.integers(0, tab.nr, 200)
    i = rng.integers(0, tab.nt, 200)
    special_nb = [1e-8, 1e-8 * 1.0001, 0.99999e-8, 1.495, 1.4959, 1.496, 1.5, 0.1, 0.1000001, 1.2e-8, np.nan,
                  1e-3, 1e-3, 1e-3, 1e-3, 1e-3, 0.0, np.inf]
    special_T = [1.0, 1.0, 1.0, 5.0, 5.0, 5.0, 5.0, 5.0, 5.0, 0.0, 1.0, 74.98, 74.989, 75.0, -0.1, np.nan, 1.0, 1.0]
    nb = np.concatenate([nb, special_nb, tab.d_axis[k], tab.d_axis[k] * 1.0001])
    TM = np.concatenate([TM, special_T, tab.t_axis[i], tab.t_axis[i]])
    return nb * shen.AMU_FM3, TM * shen.MEVTOK


@pytest.mark.parametrize("case", ["node", "cubic_y", "linear_y", "jittered_nB"])
def test_kernel_equals_numpy_oracle(tmp_path, case):
    y_node = np.concatenate([[0.0], np.linspace(0.05, 0.56, 5)])
    y_axis = {"node": y_node, "jittered_nB": y_node, "cubic_y": np.concatenate([[0.0], np.linspace(0.045, 0.56, 5)]),
              "linear_y": np.concatenate([[0.0], np.linspace(0.06, 0.56, 5)])}[case]
    path = _custom_table(tmp_path, y_axis, jitter=0.45 if case == "jittered_nB" else 0.0)
    tab = shen.load_shen(path)
    assert tab.collapsed == (case in ("node", "jittered_nB")) and tab.ybnd == (case == "linear_y")
    rho, T = _all_branch_inputs(tab, np.random.default_rng(11))
    a = oracle.eos_shen_nl3(tab, rho, T)
    b = shen.eos_shen_nl3(tab, rho, T)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)  # NaN == NaN here; bit-identical otherwise
    assert {int(c) for c in np.unique(a[2])} == {shen.OK, shen.BAD_T, shen.BAD_RHO, shen.NO_CELL}
    assert np.count_nonzero(a[2] == shen.OK) > 1000


@pytest.mark.parametrize("n", [0, 1])
def test_zero_and_one_particle(small, n):
    tab = _table(small)
    rho, T = np.full(n, 1e-3 * shen.AMU_FM3), np.full(n, 2.0 * shen.MEVTOK)
    p, cs, code = shen.eos_shen_nl3(tab, rho, T)
    for x, y in zip((p, cs, code), oracle.eos_shen_nl3(tab, rho, T)):
        assert x.shape == (n,)
        np.testing.assert_array_equal(x, y)
    r = compute(16, rho, u=T, tables=str(small))
    assert r["pressure"].shape == (n,) and np.all(np.isfinite(r["pressure"])) and not r.flags
    np.testing.assert_array_equal(r["pressure"], p)


def test_log10_is_libm():
    """The table reader's log10 (a kernel) is libm's, as gfortran's: equal to Python's math.log10
    (which calls libm) everywhere, -inf at 0 and NaN below (numpy's SIMD log10 can differ by an ulp)."""
    x = np.concatenate([10 ** np.random.default_rng(1).uniform(-300, 300, 20000),
                        [0.0, -0.0, -1.0, np.nan, np.inf, -np.inf, 5e-324, 1e-310]])
    np.testing.assert_array_equal(shen.log10(x), oracle.log10(x))
    np.testing.assert_array_equal(shen.log10(x.reshape(4, -1)), oracle.log10(x).reshape(4, -1))
    assert shen.log10(np.empty((0, 3))).shape == (0, 3)


def test_nan_temperature_is_flagged_not_zero(small):
    """Compiled Phantom, given a NaN T at an in-table density, prints nothing and returns P = 0
    (p's initial value; no table cell brackets NaN) and a NaN sound speed.  Decided here: NaN for
    both, counted under FLAG_NO_CELL, rather than a silent zero pressure."""
    r = compute(16, np.array([1e-3, 1e-3]) * shen.AMU_FM3, u=np.array([np.nan, shen.MEVTOK]), tables=str(small))
    assert np.isnan(r["pressure"][0]) and np.isnan(r["sound_speed"][0]) and np.isnan(r["temperature"][0])
    assert np.isfinite(r["pressure"][1])
    assert r.flags[shen.FLAG_NO_CELL] == 1
