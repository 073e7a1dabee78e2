"""ieos 24 (Stamatellos/Lombardi table): reader, an independent scalar transcription of
getopac_opdep/search_table, interpolation error against the analytic model (bound + refinement),
off-table extrapolation and its flags, u < 0, the EOS_file option, missing table, real table.

Phantom's own numbers for ieos 24 on a synthetic table: tests/test_tabulated_vs_phantom.py."""
import math
import os

import numpy as np
import pytest
from oracles import stamatellos as oracle

from phantomeos_cli import compute, constants
from phantomeos_cli.eos import tables
from phantomeos_cli.eos.stamatellos import kernels as stk
from phantomeos_cli.eos.stamatellos import model as st
from phantomeos_cli.errors import MissingInputError, TableNotFoundError
from phantomeos_cli.testing.lombardi_tables import PowerLawGas, lombardi_grid, write_lombardi_table
from phantomeos_cli.units import Units

MODEL = PowerLawGas()


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    d = tmp_path_factory.mktemp("lom_small")
    write_lombardi_table(d)
    return d


def _tab(d):
    return st.read_optab(d / "eos_lom.dat")


# ---------------------------------------------------------------------------------------------
# scalar transcription of eos_stamatellos.f90 (1-based, loops)
# ---------------------------------------------------------------------------------------------
def search_scalar(array, n, x):
    left, right = 1, n
    while True:
        if right - left == 1 or right == left:
            return left
        mid = (right - left) // 2 + left
        if x == array[mid - 1]:
            return mid
        if x < array[mid - 1]:
            right = mid
        else:
            left = mid


def getopac_scalar(t, ui, rhoi):
    """(kappaBar, kappaPart, T, mu) as getopac_opdep computes them; t is (nx, ny, 6)."""
    nx, ny = t.shape[:2]
    o = lambda i, j, c: float(t[i - 1, j - 1, c - 1])  # optable(i, j, c)
    irho = search_scalar([o(i, 1, 1) for i in range(1, nx + 1)], nx, ui * 0 + rhoi)
    vals = {}
    for row in (irho, irho + 1):
        iu = search_scalar([o(row, j, 3) for j in range(1, ny + 1)], ny, ui)
        for c in (5, 6, 2, 4):
            m = (o(row, iu, c) - o(row, iu + 1, c)) / (o(row, iu, 3) - o(row, iu + 1, 3))
            cc = o(row, iu + 1, c) - m * o(row, iu + 1, 3)
            vals[(row, c)] = m * ui + cc
    out = []
    for c in (5, 6, 2, 4):
        m = (vals[(irho + 1, c)] - vals[(irho, c)]) / (o(irho + 1, 1, 1) - o(irho, 1, 1))
        cc = vals[(irho + 1, c)] - m * o(irho + 1, 1, 1)
        out.append(m * rhoi + cc)
    return tuple(out)


# ---------------------------------------------------------------------------------------------
def test_reader_round_trip_and_phantom_parsing(tmp_path):
    grid = lombardi_grid(nx=5, ny=4)
    path = write_lombardi_table(tmp_path, grid)
    np.testing.assert_array_equal(st.read_optab(path).data, grid)
    # comments: '#' first, '::' anywhere, blank lines; rows wrapped over lines, extra values, D exponents
    rows = grid.reshape(-1, 6)
    lines = ["", "# header", "  this line :: is a comment too", "", f"  {5} {4}  trailing"]
    for k, r in enumerate(rows):
        txt = [f"{v:.17e}" for v in r]
        if k == 0:
            lines += [" ".join(txt[:2]), " ".join(txt[2:])]  # a row over two lines
        elif k == 1:
            lines.append(" ".join(txt) + " 99 junk")  # anything after the sixth value is dropped
        elif k == 2:
            lines.append(" ".join(t.replace("e", "D") for t in txt))
        else:
            lines.append(" ".join(txt))
    p2 = tmp_path / "odd.dat"
    p2.write_text("\n".join(lines) + "\n")
    np.testing.assert_array_equal(st.read_optab(p2).data, grid)


def test_reader_errors(tmp_path):
    p = tmp_path / "t.dat"
    p.write_text("# only comments\n")
    with pytest.raises(MissingInputError, match="nx ny"):
        st.read_optab(p)
    p.write_text("3 3\n1 2 3 4 5 6\n")
    with pytest.raises(MissingInputError, match="end of data"):
        st.read_optab(p)
    p.write_text("abc def\n")
    with pytest.raises(MissingInputError, match="table size"):
        st.read_optab(p)


def test_search_table_equals_phantom_bisection():
    rng = np.random.default_rng(5)
    for n in (2, 3, 7, 64, 101):
        arr = np.sort(rng.uniform(0, 10, n))
        arr[n // 2] = arr[n // 2 - 1]  # a duplicate
        x = np.concatenate([rng.uniform(-2, 12, 300), arr, [np.nan, -np.inf, np.inf]])
        ours = oracle.search_table(arr, x) + 1
        ref = [search_scalar(list(arr), n, v) for v in x]
        np.testing.assert_array_equal(ours, ref)
        assert ours.min() >= 1 and ours.max() <= max(n - 1, 1)
        # the kernel's bisection (along the density column of a (n, 1, 1) table)
        col = np.ascontiguousarray(arr.reshape(n, 1, 1))
        np.testing.assert_array_equal([stk._bisect(col, 0, 0, n, v, True) + 1 for v in x], ref)
    # row-wise search on a non-monotonic 2-D array (the result is whatever bisection gives)
    A = rng.uniform(0, 1, (6, 9))
    rows = rng.integers(0, 6, 400)
    x = rng.uniform(-0.2, 1.2, 400)
    ours = oracle.search_table(A, x, rows=rows) + 1
    ref = [search_scalar(list(A[r]), 9, v) for r, v in zip(rows, x)]
    np.testing.assert_array_equal(ours, ref)
    A3 = np.ascontiguousarray(A[:, :, None])
    np.testing.assert_array_equal([stk._bisect(A3, r, 0, 9, v, False) + 1 for r, v in zip(rows, x)], ref)


def test_matches_scalar_transcription_including_off_table(small):
    tab = _tab(small)
    rng = np.random.default_rng(2)
    n = 400
    rho = 10 ** rng.uniform(-26, 2, n)  # beyond both ends
    u = 10 ** rng.uniform(6, 15, n)
    res = st.getopac_opdep(tab, u, rho)
    for i in range(n):
        kb, kp, T, mu = getopac_scalar(tab.data, u[i], rho[i])
        assert res["kappa_bar"][i] == kb and res["kappa_part"][i] == kp
        assert res["T"][i] == T and res["mu"][i] == mu


def test_compute_formulas_and_units(small):
    """P = kB/mH rho T/mu in cgs (not Rg), gamma = 1 + P/(rho u), cs = sqrt(gamma P/rho), code units."""
    U = Units.from_dist_mass_G1(1.496e13, 1.9891e33)
    rng = np.random.default_rng(4)
    rho_cgs = 10 ** rng.uniform(-20, -2, 200)
    T_in = 10 ** rng.uniform(1, 3.5, 200)
    u_cgs = MODEL.energy(rho_cgs, T_in)
    r = compute(24, rho_cgs / U.unit_density, u=u_cgs / U.unit_ergg, units=U, tables=str(small))
    assert not r.flags
    tab = _tab(small)
    ref = st.getopac_opdep(tab, (u_cgs / U.unit_ergg) * U.unit_ergg, (rho_cgs / U.unit_density) * U.unit_density)
    P = constants.kboltz / constants.mass_proton_cgs * rho_cgs * ref["T"] / ref["mu"]
    np.testing.assert_allclose(r["pressure"] * U.unit_pressure, P, rtol=1e-14)
    gam = 1 + P / (rho_cgs * u_cgs)
    np.testing.assert_allclose(r["sound_speed"] * U.unit_velocity, np.sqrt(gam * P / rho_cgs), rtol=1e-14)
    np.testing.assert_array_equal(r["temperature"], ref["T"])
    np.testing.assert_array_equal(r["mu"], ref["mu"])
    np.testing.assert_array_equal(r.extra["kappa_bar"], ref["kappa_bar"])
    np.testing.assert_array_equal(r.extra["kappa_part"], ref["kappa_part"])


def _bound_T(tab, rho, u):
    """Stated bound for T from the two-row, then-rho linear scheme, inside the table:
    |E| <= max_rows (du_row^2/8) max|T_uu| + (drho^2/8) max|T_rhorho|  (maxima over the cell; T_uu
    of T ~ u^p (p < 1) is largest at the cell's low u; T_rhorho sampled on 17 points, x1.05)."""
    p = 1.0 / (1.0 + MODEL.beta)
    R = tab.rho
    irho = oracle.search_table(R, rho)
    U = tab.data[:, :, 2]
    eu = np.zeros_like(rho)
    for row in (irho, irho + 1):
        iu = oracle.search_table(U, u, rows=row)
        ulo, uhi = U[row, iu], U[row, iu + 1]
        A = MODEL.temperature(R[row], 1.0)  # T = A u^p
        tuu = np.abs(A * p * (p - 1) * ulo ** (p - 2))
        eu = np.maximum(eu, (uhi - ulo) ** 2 / 8 * tuu)
    r0, r1 = R[irho], R[irho + 1]
    s = np.linspace(0, 1, 17)[:, None]
    rs = r0 + s * (r1 - r0)
    h = 1e-4 * rs
    f = lambda x: MODEL.temperature(x, u)
    trr = np.abs((f(rs + h) - 2 * f(rs) + f(rs - h)) / (h * h)).max(axis=0) * 1.05
    return eu + (r1 - r0) ** 2 / 8 * trr


def test_interpolation_error_within_bound_and_shrinks(tmp_path):
    rng = np.random.default_rng(9)
    worst_T, worst_mu = [], []
    for level, (nx, ny) in enumerate([(25, 31), (49, 61), (97, 121)]):
        d = tmp_path / f"l{level}"
        write_lombardi_table(d, nx=nx, ny=ny)
        tab = _tab(d)
        rho = 10 ** rng.uniform(-23.5, -0.5, 3000)
        T = 10 ** rng.uniform(0.8, 3.8, 3000)
        u = MODEL.energy(rho, T)
        res = st.getopac_opdep(tab, u, rho)
        assert not any(np.any(v) for v in res["flags"].values())
        errT = np.abs(res["T"] - T)
        bound = _bound_T(tab, rho, u) + 1e-12 * T
        assert np.all(errT <= bound), f"level {level}: worst err/bound {np.max(errT / bound):.3g}"
        # mu depends on rho only: linear-in-rho error <= drho^2/8 * a_mu/(rho_lo^2 ln 10)
        irho = oracle.search_table(tab.rho, rho)
        r0, r1 = tab.rho[irho], tab.rho[irho + 1]
        bmu = (r1 - r0) ** 2 / 8 * MODEL.a_mu / (r0 * r0 * math.log(10)) + 1e-13
        assert np.all(np.abs(res["mu"] - MODEL.mu(rho)) <= bmu)
        worst_T.append(float(np.max(errT / T)))
        worst_mu.append(float(np.max(np.abs(res["mu"] / MODEL.mu(rho) - 1))))
    # second order: halving the log-spacing cuts the error ~4x (rho spacing ratio shrinks faster); >= 3x
    assert worst_T[1] < worst_T[0] / 3 and worst_T[2] < worst_T[1] / 3, worst_T
    assert worst_mu[1] < worst_mu[0] / 3 and worst_mu[2] < worst_mu[1] / 3, worst_mu


def test_off_table_extrapolates_and_is_counted(small):
    tab = _tab(small)
    D = tab.data
    rho = np.array([10.0, 1e-30, 1e-10, 1e-10, 1e-10, 1e-10])
    umax0 = D[0, -1, 2]
    u = np.array([1e11, 1e11, umax0 * 2, D[0, 0, 2] / 2, 1e11, -1.0])
    r = compute(24, rho, u=u, tables=str(small))
    assert r.flags[st.FLAG_RHO_ABOVE] == 1 and r.flags[st.FLAG_RHO_BELOW] == 1
    assert r.flags[st.FLAG_U_OUT] == 2 and r.flags[st.FLAG_U_NEGATIVE] == 1
    for i in range(5):  # extrapolated values are Phantom's, not NaN
        kb, kp, T, mu = getopac_scalar(D, u[i], rho[i])
        assert r["temperature"][i] == T and r["mu"][i] == mu and np.isfinite(r["pressure"][i])
    assert np.isnan(r["pressure"][5]) and np.isnan(r["temperature"][5])
    # Phantom checks u against the lowest-density row only: a u inside that row's range but outside
    # a denser row's range is not warned about by Phantom; our extra flag counts it
    u_mid = 0.5 * (D[-1, -1, 2] + D[0, -1, 2])  # inside row 1's u range, above the densest rows'
    assert max(D[-2, -1, 2], D[-1, -1, 2]) < u_mid < D[0, -1, 2]
    rho_last = np.sqrt(D[-2, 0, 0] * D[-1, 0, 0])
    r2 = compute(24, np.array([rho_last]), u=np.array([u_mid]), tables=str(small))
    assert st.FLAG_U_OUT not in r2.flags and r2.flags[st.FLAG_U_ROWS] == 1
    with pytest.raises(Exception, match="above the table"):
        compute(24, rho[:1], u=u[:1], tables=str(small), strict=True)


def test_minus_zero_u_passes_like_phantom(small):
    """Compiled Phantom: u = -0.0 passes the u < 0 check; gamma = 1 + P/(rho*(-0)) = -inf makes
    cs = sqrt(-inf) = NaN, while u = +0 gives gamma = +inf and cs = +inf; T, mu, P are the
    extrapolated table values.  Both are counted under FLAG_U_ZERO."""
    tab = _tab(small)
    rho = np.array([1e-10, 1e-10])
    r = compute(24, rho, u=np.array([-0.0, 0.0]), tables=str(small))
    assert st.FLAG_U_NEGATIVE not in r.flags and r.flags[st.FLAG_U_ZERO] == 2
    ref = oracle.getopac_opdep(tab, np.zeros(2), rho)
    np.testing.assert_array_equal(r["temperature"], ref["T"])
    np.testing.assert_allclose(r["pressure"], constants.kb_on_mh * rho * ref["T"] / ref["mu"], rtol=1e-15)
    assert np.isnan(r["sound_speed"][0]) and r["sound_speed"][1] == np.inf


def test_kernel_equals_numpy_oracle(tmp_path):
    """The compiled lookups are bit-identical to the numpy oracle: in range, off the table on
    every side, at table nodes (the search's equality shortcut), +-0, NaN, inf; getintenerg too."""
    for k, kw in enumerate(({"nx": 25, "ny": 31}, {"nx": 7, "ny": 9, "logrho": (-20, -4), "logT": (1, 3.5)})):
        d = tmp_path / f"t{k}"
        write_lombardi_table(d, **kw)
        tab = _tab(d)
        D = tab.data
        rng = np.random.default_rng(5 + k)
        n = 3000
        lr = np.log10(D[:, 0, 0])
        lu = np.log10(D[:, :, 2])
        rho = 10 ** rng.uniform(lr[0] - 1, lr[-1] + 1, n)
        u = 10 ** rng.uniform(lu.min() - 0.5, lu.max() + 0.5, n)
        i = rng.integers(0, tab.nx, 300)
        j = rng.integers(0, tab.ny, 300)
        rho = np.concatenate([rho, D[i, 0, 0], D[i, 0, 0] * 1.5, [1e-10] * 5, [np.nan]])
        u = np.concatenate([u, D[i, j, 2], D[i, j, 2], [0.0, -0.0, -1.0, np.nan, np.inf], [1e10]])
        a = oracle.getopac_opdep(tab, u, rho)
        b = st.getopac_opdep(tab, u, rho)
        for q in ("T", "mu", "kappa_bar", "kappa_part"):
            np.testing.assert_array_equal(a[q], b[q])
        assert a["flags"].keys() == b["flags"].keys()
        for f in a["flags"]:
            np.testing.assert_array_equal(a["flags"][f], b["flags"][f])
        assert all(np.any(v) for v in a["flags"].values())
        # the inverse lookup, in and off the table, at T nodes, 0, NaN, inf
        T = np.concatenate([10 ** rng.uniform(np.log10(D[:, :, 1].min()) - 1, np.log10(D[:, :, 1].max()) + 1,
                                              rho.size - 306), D[i, j, 1], [0.0, -0.0, -1.0, np.nan, np.inf, 10.0]])
        np.testing.assert_array_equal(oracle.getintenerg_opdep(tab, T, rho), st.getintenerg_opdep(tab, T, rho))
        if k == 0:  # repeated u values in a row: the kernel falls back to Phantom's bisection
            tab2 = st.LombardiTable(tab.nx, tab.ny, D.copy())
            tab2.data[3, 5:9, 2] = tab2.data[3, 5, 2]
            tab2.data[4, 0, 2] = 0.0
            a = oracle.getopac_opdep(tab2, u, rho)
            b = st.getopac_opdep(tab2, u, rho)
            for q in ("T", "mu", "kappa_bar", "kappa_part"):
                np.testing.assert_array_equal(a[q], b[q])


@pytest.mark.parametrize("n", [0, 1])
def test_zero_and_one_particle(small, n):
    tab = _tab(small)
    rho, u = np.full(n, 1e-10), np.full(n, 1e11)
    a = oracle.getopac_opdep(tab, u, rho)
    b = st.getopac_opdep(tab, u, rho)
    for q in ("T", "mu", "kappa_bar", "kappa_part"):
        assert b[q].shape == (n,)
        np.testing.assert_array_equal(a[q], b[q])
    for f in a["flags"]:
        assert b["flags"][f].shape == (n,) and not b["flags"][f].any()
    T = np.full(n, 100.0)
    np.testing.assert_array_equal(st.getintenerg_opdep(tab, T, rho), oracle.getintenerg_opdep(tab, T, rho))
    r = compute(24, rho, u=u, tables=str(small))
    assert r["pressure"].shape == (n,) and np.all(np.isfinite(r["sound_speed"])) and not r.flags
    np.testing.assert_array_equal(r["temperature"], a["T"])


def test_getintenerg_round_trip(small):
    tab = _tab(small)
    rng = np.random.default_rng(1)
    rho = 10 ** rng.uniform(-23, -1, 500)
    T = 10 ** rng.uniform(1, 3.5, 500)
    u = st.getintenerg_opdep(tab, T, rho)
    np.testing.assert_allclose(u, MODEL.energy(rho, T), rtol=5e-3)
    back = st.getopac_opdep(tab, u, rho)["T"]
    np.testing.assert_allclose(back, T, rtol=5e-3)


def test_eos_file_option(tmp_path, monkeypatch):
    monkeypatch.delenv(tables.ENV_VAR, raising=False)
    write_lombardi_table(tmp_path / "mytab.dat")
    r = compute(24, np.array([1e-10]), u=np.array([1e11]), tables=str(tmp_path), infile={"EOS_file": "mytab.dat"})
    assert r.params.sources["eos_file"] == ".in" and np.isfinite(r["pressure"][0])
    # Phantom's eos_file is character(len=25): a longer name is cut to 25 characters
    long = "abcdefghijklmnopqrstuvwxy_ignored.dat"
    write_lombardi_table(tmp_path / "x.dat").rename(tmp_path / long[:25])
    r = compute(24, np.array([1e-10]), u=np.array([1e11]), tables=str(tmp_path), params={"eos_file": long})
    assert np.isfinite(r["pressure"][0])


def test_missing_table_is_a_clear_error(tmp_path, monkeypatch):
    monkeypatch.delenv(tables.ENV_VAR, raising=False)
    monkeypatch.delenv("PHANTOM_DIR", raising=False)
    monkeypatch.chdir(tmp_path)
    with pytest.raises(TableNotFoundError) as exc:
        compute(24, np.array([1e-10]), u=np.array([1e11]), tables=str(tmp_path / "none"))
    msg = str(exc.value)
    assert "eos_lom.dat" in msg and "ieos=24" in msg and "\n" not in msg


def test_real_phantom_table():
    base = os.environ.get(tables.ENV_VAR)
    if not base:
        pytest.skip(f"{tables.ENV_VAR} not set: no real Lombardi table (eos_lom.dat) to read (Phantom downloads it "
                    "from https://zenodo.org/records/13842491, datafiles.f90); Phantom's numbers on a synthetic "
                    "table: tests/test_tabulated_vs_phantom.py")
    try:
        path = st.table_path(st.DEFAULT_FILE, base)
    except TableNotFoundError:
        pytest.skip(f"{tables.ENV_VAR}={base} holds no eos_lom.dat (Phantom's data/eos/lombardi)")
    tab = st.read_optab(path)
    assert tab.nx >= 2 and tab.ny >= 2 and np.all(np.diff(tab.rho) > 0)
    # Phantom's own test (test_eos_stam): u from getintenerg at (rho, T), then T back, within 0.1%
    rho = np.array([1e-18, 1e-12, 1e-8])
    T = np.array([20.0, 100.0, 1000.0])
    u = st.getintenerg_opdep(tab, T, rho)
    res = st.getopac_opdep(tab, u, rho)
    np.testing.assert_allclose(res["T"], T, rtol=1e-3)
    for i in range(3):
        kb, kp, Ts, mu = getopac_scalar(tab.data, u[i], rho[i])
        assert res["T"][i] == Ts and res["mu"][i] == mu
