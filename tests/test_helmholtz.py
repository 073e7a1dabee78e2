"""ieos 15 (Helmholtz free energy): table reader, Hermite interpolation, ion/radiation/Coulomb
pieces, Phantom's T-from-u iteration and its hard cases.

Everything here runs on a synthetic helm_data.tab written in Phantom's format from an analytic
free energy (phantomeos_cli.testing.helmholtz_tables); one test reads a real table when
$PHANTOM_EOS_TABLES holds one.  The interpolation and physics layers are checked on the numpy
oracle (tests/oracles/helmholtz.py: free_energy, cubic, pres_sound with every component), which the
kernels that the program runs are held equal to bit for bit.  Phantom's reference data (../shared) has no ieos 15 rows (the
tables are not in Phantom's repository); Phantom's own numbers on a synthetic table are compared in
tests/test_tabulated_vs_phantom.py.
"""
import math
import os

import numpy as np
import pytest
from oracles import helmholtz as hi
from oracles.helmholtz import pres_sound
from phantom_reference import have_reference

from phantomeos_cli import compute
from phantomeos_cli.eos import tables
from phantomeos_cli.eos.helmholtz import kernels as hk
from phantomeos_cli.eos.helmholtz import model as helm
from phantomeos_cli.eos.helmholtz.physics import abar_zbar
from phantomeos_cli.eos.helmholtz.table import read_helm_table
from phantomeos_cli.errors import MissingInputError, ParameterError, StrictModeError, TableNotFoundError
from phantomeos_cli.testing.helmholtz_tables import AnalyticElectronGas, write_helm_table
from phantomeos_cli.units import Units

MODEL = AnalyticElectronGas()
_ORIG_ENV = os.environ.get("PHANTOM_EOS_TABLES")
CO = abar_zbar([0.0, 0.0, 0.5, 0.5, 0.0, 0.0])  # Phantom's default 50/50 C/O

# physcon values, written out here independently of the package
PI, KB, NA, C, SIGMA, QE = 3.1415926536, 1.38066e-16, 6.0221408577e23, 2.997924e10, 5.67051e-5, 4.8032068e-10


@pytest.fixture(scope="module")
def table_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("helm")
    write_helm_table(d, MODEL)
    return d


@pytest.fixture(scope="module")
def table(table_dir):
    return read_helm_table(table_dir / "helm_data.tab")


@pytest.fixture(autouse=True)
def _no_env_tables(monkeypatch):
    monkeypatch.delenv(tables.ENV_VAR, raising=False)


def _points(n, seed=1, lt=(3.0, 13.0), ld=(-12.0, 15.0)):
    rng = np.random.default_rng(seed)
    return 10 ** rng.uniform(*lt, n), 10 ** rng.uniform(*ld, n)


# -------------------------------------------------------------------------------- the reader --
def test_reader_round_trips_writer(table):
    assert table.shape == (271, 101)
    ref = MODEL.arrays()
    for name, arr in ref.items():
        np.testing.assert_array_equal(table.arrays[name], arr, err_msg=name)
    g = table.grid
    # Phantom's fixed grid: log10 T = 3..13, log10(ye rho) = -12..15, step 0.1
    assert g.tstp == pytest.approx(0.1, rel=1e-15) and g.dstp == pytest.approx(0.1, rel=1e-15)
    assert g.tempmin == pytest.approx(1e3, rel=1e-14) and g.tempmax == pytest.approx(1e13, rel=1e-14)
    assert g.rhomin == pytest.approx(1e-12, rel=1e-14) and g.rhomax == pytest.approx(1e15, rel=1e-14)
    np.testing.assert_allclose(np.diff(np.log10(g.d)), 0.1, rtol=1e-12)


def test_reader_file_order_is_temperature_outer(tmp_path):
    """Record k of a block is (i, j) = (k mod imax, k div imax): density runs fastest."""
    imax, jmax = 3, 2
    lines = []
    for blk, nval in ((0, 9), (1, 4), (2, 4), (3, 4)):
        for j in range(jmax):
            for i in range(imax):
                lines.append(" ".join(f"{1000 * blk + 100 * k + 10 * i + j}.0D0" for k in range(nval)))
    p = tmp_path / "helm_data.tab"
    p.write_text("\n".join(lines) + "\n")
    t = read_helm_table(p, shape=(imax, jmax))
    assert t.f[2, 1] == 21.0 and t.fd[0, 1] == 101.0 and t.fddtt[1, 0] == 810.0
    assert t.dpdfdt[2, 0] == 1320.0 and t.efd[1, 1] == 2111.0 and t.xf[0, 0] == 3000.0


def test_reader_list_directed_records(tmp_path):
    """A record split over lines, Fortran D and E-less exponents, extra numbers on a line ignored."""
    imax, jmax = 2, 2
    out = []
    for _ in range(4):
        out.append("1.5D0 2.0d0 3.0E-100 4.0-100 5.0")  # 5 of the 9 values
        out.append("6.0 7.0 8.0 9.0 99.0 99.0")  # the other 4; the 99s are skipped
    for _ in range(3 * 4):
        out.append("1.0 2.0 3.0 4.0")
    p = tmp_path / "helm_data.tab"
    p.write_text("\n".join(out) + "\n")
    t = read_helm_table(p, shape=(imax, jmax))
    assert t.f[0, 0] == 1.5 and t.fd[1, 1] == 2.0 and t.ft[0, 1] == 3.0e-100 and t.fdd[0, 0] == 4.0e-100
    assert t.fddtt[1, 0] == 9.0 and t.xfdt[1, 1] == 4.0


def test_git_lfs_pointer_is_refused(tmp_path):
    p = tmp_path / "helm_data.tab"
    p.write_text("version https://git-lfs.github.com/spec/v1\noid sha256:abc\nsize 12345\n")
    with pytest.raises(MissingInputError, match="git-lfs"):
        read_helm_table(p)


def test_truncated_table_is_a_clear_error(tmp_path, table_dir):
    text = (table_dir / "helm_data.tab").read_text().splitlines()
    p = tmp_path / "helm_data.tab"
    p.write_text("\n".join(text[: 271 * 101 + 5]) + "\n")
    with pytest.raises(MissingInputError, match="dpdf block") as e:
        read_helm_table(p)
    assert "\n" not in str(e.value)


def test_missing_table_is_a_one_line_error(tmp_path):
    with pytest.raises(TableNotFoundError) as e:
        compute(15, [1.0], u=[1e15], temperature=[1e7], tables=tmp_path)
    msg = str(e.value)
    assert "helm_data.tab" in msg and "ieos=15" in msg and "\n" not in msg


def test_table_found_in_phantom_checkout_layout_and_cached(tmp_path, table_dir, monkeypatch):
    sub = tmp_path / "phantom" / "data" / "eos" / "helmholtz"
    sub.mkdir(parents=True)
    (sub / "helm_data.tab").write_bytes((table_dir / "helm_data.tab").read_bytes())
    monkeypatch.setenv(tables.ENV_VAR, str(tmp_path / "phantom"))
    t1 = helm.load_table()
    t2 = helm.load_table()
    assert t1 is t2 and t1.path == str(sub / "helm_data.tab")


# ---------------------------------------------------------------------- the interpolation --
def test_free_energy_within_stated_error_bound(table):
    """Stated bound.  The model is a sum of products g(T) h(d) in which one factor is always a
    polynomial of degree <= 5 in its variable (which quintic Hermite reproduces exactly), so the
    tensor-product error is exactly E_d + E_T, and the 1-D Hermite remainder gives, in each cell,
        |f - H5 f| <= |(d-d_i)^3 (d_i+1 - d)^3|/6! max|d^6f/dd^6| + |(T-T_j)^3 (T_j+1 - T)^3|/6! max|d^6f/dT^6|
    (the sixth derivatives are largest at the cell's lower corner), plus round-off 1e-14 times the
    size of the terms summed.  For the 0.1 dex grid this is ~1e-8 of f."""
    T, D = _points(20000)
    fe = hi.free_energy(table, T, D, want=("free",))["free"]
    q = MODEL.derivatives(D, T)
    iat, jat = hi.locate(table, T, D)
    g = table.grid
    d0, d1, t0, t1 = g.d[iat], g.d[iat + 1], g.t[jat], g.t[jat + 1]
    e_d = np.abs((D - d0) ** 3 * (d1 - D) ** 3) / 720.0 * MODEL.d6_density(d0, T)
    e_t = np.abs((T - t0) ** 3 * (t1 - T) ** 3) / 720.0 * MODEL.d6_temperature(D, t0)
    hd, ht = d1 - d0, t1 - t0
    size = (np.abs(q["f"]) + np.abs(q["fd"]) * hd + np.abs(q["fdd"]) * hd * hd + np.abs(q["ft"]) * ht
            + np.abs(q["ftt"]) * ht * ht)
    err = np.abs(fe - q["f"])
    bound = e_d + e_t + 1e-14 * size
    worst = np.argmax(err / bound)
    assert np.all(err <= bound), f"worst err/bound {err[worst] / bound[worst]:.3g} at T={T[worst]:.4g} d={D[worst]:.4g}"
    # and the bound is not vacuous: it is a small fraction of f
    assert np.median(bound / np.abs(q["f"])) < 1e-7


@pytest.mark.parametrize("quantity,exact,order", [
    ("free", "f", 6), ("df_d", "fd", 5), ("df_t", "ft", 5), ("df_tt", "ftt", 4), ("df_dt", "fdt", 4),
    ("dpdf", "dpdf", 4)])
def test_interpolation_converges_at_the_hermite_order(quantity, exact, order):
    """Halving the spacing (Phantom's 'half as dense' 136x51 -> standard 271x101) divides the
    typical error by 2^order: h^6 for the biquintic value, h^(6-k) for its k-th derivatives, h^4
    for the bicubic dpdf (asserted with a factor-2 margin on the median over random points)."""
    T, D = _points(4000, seed=3)
    q = MODEL.derivatives(D, T)
    errs = []
    for shape in ((136, 51), (271, 101)):
        tab = MODEL.table(shape)
        if quantity == "dpdf":
            v = hi.cubic(tab, ("dpdf", "dpdfd", "dpdft", "dpdfdt"), T, D)
        else:
            v = hi.free_energy(tab, T, D, want=(quantity,))[quantity]
        errs.append(np.median(np.abs(v - q[exact]) / np.abs(q[exact])))
    ratio = errs[0] / errs[1]
    assert ratio >= 0.5 * 2 ** order, f"{quantity}: error ratio {ratio:.3g} for halved spacing"


def test_interpolation_reproduces_table_at_nodes(table):
    g = table.grid
    i = np.array([5, 100, 200, 269])
    j = np.array([3, 50, 77, 99])
    # nudge inside the cell so the lookup lands on node (i, j) as the lower corner
    T = g.t[j] * (1 + 1e-14)
    D = g.d[i] * (1 + 1e-14)
    fe = hi.free_energy(table, T, D)
    for k, name in (("free", "f"), ("df_d", "fd"), ("df_t", "ft"), ("df_tt", "ftt"), ("df_dt", "fdt")):
        np.testing.assert_allclose(fe[k], table.arrays[name][i, j], rtol=1e-9, err_msg=k)
    ef = hi.cubic(table, ("ef", "efd", "eft", "efdt"), T, D)
    np.testing.assert_allclose(ef, table.ef[i, j], rtol=1e-9)


def test_below_the_table_uses_the_edge_values(table):
    """Phantom clamps the in-cell coordinate at 0 from below: any T < 1e3 or ye*rho < 1e-12 gives
    exactly the interpolant at the table edge; above the top it extrapolates the polynomial."""
    g = table.grid
    d = np.array([1e-3, 1e-3, 1e-3])
    lowT = hi.free_energy(table, np.array([1.0, 10.0, 999.0]), d)
    edge = hi.free_energy(table, np.array([g.t[0]] * 3), d)
    for k in lowT:
        np.testing.assert_array_equal(lowT[k], edge[k])
    lowd = hi.free_energy(table, np.full(2, 1e6), np.array([1e-20, 1e-13]))
    assert lowd["free"][0] == lowd["free"][1]
    iat, jat = hi.locate(table, np.array([1e20]), np.array([1e20]))
    assert iat[0] == g.imax - 2 and jat[0] == g.jmax - 2
    # extrapolation above the top: not the edge value (the polynomial continues)
    hiT = hi.free_energy(table, np.array([2e13]), np.array([1.0]))["free"]
    top = hi.free_energy(table, np.array([g.t[-1]]), np.array([1.0]))["free"]
    assert hiT[0] != top[0]


def test_chunking_does_not_change_results(table, monkeypatch):
    T, D = _points(1000, seed=5)
    a = hi.free_energy(table, T, D)
    monkeypatch.setattr(hi, "CHUNK", 37)
    b = hi.free_energy(table, T, D)
    for k in a:
        np.testing.assert_array_equal(a[k], b[k])


# ------------------------------------------------------------------- ions, radiation, Coulomb --
def _coulomb_independent(rho, T, abar, zbar, p_ion):
    """Yakovlev & Shalybkov (1989) uniform-background correction, P and e per gram."""
    n_ion = NA * rho / abar
    a_ion = (4.0 * PI * n_ion / 3.0) ** (-1.0 / 3.0)
    gam = zbar ** 2 * QE ** 2 / (a_ion * KB * T)
    strong = gam >= 1.0
    e_s = NA / abar * KB * T * (-0.898004 * gam + 0.96786 * gam ** 0.25 + 0.220703 * gam ** -0.25 - 0.86097)
    p_s = rho * e_s / 3.0
    p_w = -p_ion * (0.288675 * gam ** 1.5 - 0.29561 * gam ** 1.9885 / 3.0)
    e_w = 3.0 * p_w / rho
    return np.where(strong, p_s, p_w), np.where(strong, e_s, e_w), gam


def test_pressure_and_energy_against_independent_formulas(table):
    """P = a T^4/3 + n_ion k T + P_e + P_coul, e likewise, with the electron part from the analytic
    model: agreement to the interpolation error of P_e (d^2 f_d, < 2e-5 on this grid)."""
    abar, zbar = CO
    rng = np.random.default_rng(7)
    rho = 10 ** rng.uniform(-8, 9, 3000)
    T = 10 ** rng.uniform(5, 12, 3000)
    r = pres_sound(table, T, rho, abar, zbar, full=True)
    a_rad = 4.0 * SIGMA / C
    prad = a_rad * T ** 4 / 3.0
    pion = NA * rho / abar * KB * T
    ye = zbar / abar
    din = ye * rho
    pele = MODEL.electron_pressure(din, T)
    eele = MODEL.electron_energy(din, T, ye)
    pcoul, ecoul, gam = _coulomb_independent(rho, T, abar, zbar, pion)
    np.testing.assert_allclose(r["prad"], prad, rtol=1e-14)
    np.testing.assert_allclose(r["pion"], pion, rtol=1e-14)
    np.testing.assert_allclose(r["plasg"], gam, rtol=1e-13)
    np.testing.assert_allclose(r["pcoul"][~r["coulomb_dropped"]], pcoul[~r["coulomb_dropped"]], rtol=1e-12)
    kept = ~r["coulomb_dropped"]
    pc, ec = np.where(kept, pcoul, 0.0), np.where(kept, ecoul, 0.0)
    ptot = prad + pion + pele + pc
    erad, eion = 3 * prad / rho, 1.5 * pion / rho
    etot = erad + eion + eele + ec
    # relative to the size of the parts (the Coulomb energy can nearly cancel the rest)
    assert np.all(np.abs(r["pres"] - ptot) <= 2e-5 * (prad + pion + np.abs(pele) + np.abs(pc)))
    assert np.all(np.abs(r["ener"] - etot) <= 2e-5 * (erad + eion + np.abs(eele) + np.abs(ec)))
    assert np.all(np.isfinite(r["sound"])) and np.all(r["sound"] > 0)


def test_coulomb_correction_dropped_when_it_makes_energy_negative(table):
    """Phantom zeroes the Coulomb terms where P, e or s would come out <= 0 (cold, dense, strongly
    coupled: ecoul < -(eion + eele))."""
    abar, zbar = CO
    rho = np.array([30.0, 1e-2])
    T = np.array([1.2e3, 1e8])
    r = pres_sound(table, T, rho, abar, zbar, full=True)
    assert r["coulomb_dropped"][0] and not r["coulomb_dropped"][1]
    assert r["pres"][0] == r["prad"][0] + (r["pion"][0] + r["pele"][0] + 0.0)
    pion = NA * rho / abar * KB * T
    pc, ec, gam = _coulomb_independent(rho, T, abar, zbar, pion)
    e_with = r["erad"][0] + r["eion"][0] + r["eele"][0] + ec[0]
    assert e_with <= 0.0 or (r["srad"] + r["sion"] + r["sele"] + r["scoul"])[0] <= 0.0 \
        or (r["prad"][0] + pion[0] + r["pele"][0] + pc[0]) <= 0.0


def test_sound_speed_formula(table):
    """cs = c sqrt(Gamma1 / (1 + (e + c^2) rho/P)), Gamma1 = chi_T^2 P/(rho T c_v) + chi_rho."""
    abar, zbar = CO
    T, rho = np.array([1e6, 1e8, 3e9]), np.array([1.0, 1e5, 1e-3])
    r = pres_sound(table, T, rho, abar, zbar, full=True)
    chit = T / r["pres"] * r["dpresdt"]
    chid = r["dpresdd"] * rho / r["pres"]
    gam1 = chit * chit * r["pres"] / (rho * T * r["denerdt"]) + chid
    np.testing.assert_allclose(r["gam1"], gam1, rtol=1e-13)
    np.testing.assert_allclose(r["sound"], C * np.sqrt(gam1 / (1 + (r["ener"] + C * C) * rho / r["pres"])),
                               rtol=1e-13)


# --------------------------------------------------------------------------- composition --
def test_composition_from_mass_fractions():
    abar, zbar = CO
    assert abar == pytest.approx(1 / (0.5 / 12 + 0.5 / 16), rel=1e-15)
    assert zbar == pytest.approx(abar * (0.5 * 6 / 12 + 0.5 * 8 / 16), rel=1e-15)
    he = helm.composition({"xh": 0.0, "xhe": 1.0, "xc": 0.0, "xo": 0.0, "xne": 0.0, "xmg": 0.0})
    assert he == (4.0, 2.0)
    with pytest.raises(ParameterError, match="sum to 1.1"):
        helm.composition({"xh": 0.0, "xhe": 0.0, "xc": 0.6, "xo": 0.5, "xne": 0.0, "xmg": 0.0})


def test_composition_options_from_infile(table_dir):
    rho, T = np.array([1e4]), np.array([1e8])
    he = abar_zbar([0, 1.0, 0, 0, 0, 0])
    table = read_helm_table(table_dir / "helm_data.tab")
    u = helm.energy_from_rhoT(table, rho, T, *he)
    res = compute(15, rho, u=u, temperature=T, tables=table_dir,
                  infile={"xc": "0.0", "xo": "0.0", "xhe": "1.0"})
    assert res.params.sources["xhe"] == ".in"
    assert res["temperature"][0] == pytest.approx(1e8, rel=1e-6)


# -------------------------------------------------------------------- the T-from-u iteration --
def test_temperature_from_u_round_trip(table_dir, table):
    """u = e(rho, T) from the table, then Phantom's Newton iteration from a guess 0.6..1.6 T:
    converges (|dT| < 1e-4 T0) and returns T to within that tolerance (in practice ~1e-9)."""
    abar, zbar = CO
    rng = np.random.default_rng(11)
    n = 4000
    rho = 10 ** rng.uniform(-4, 8, n)
    T = 10 ** rng.uniform(6, 9.5, n)
    u = helm.energy_from_rhoT(table, rho, T, abar, zbar)
    t0 = T * rng.uniform(0.6, 1.6, n)
    res = compute(15, rho, u=u, temperature=t0, tables=table_dir)
    assert res.converged.all() and not res.flags
    assert res.iterations.max() <= 10
    np.testing.assert_array_less(np.abs(res["temperature"] - T), 1e-4 * t0)
    # P is that of the last table call, at a T within the tolerance of the returned one
    r = pres_sound(table, res["temperature"], rho, abar, zbar, full=True)
    chit = res["temperature"] / r["pres"] * r["dpresdt"]
    dlnp = np.abs(res["pressure"] / r["pres"] - 1)
    assert np.all(dlnp <= 1.01 * chit * 1e-4 * t0 / res["temperature"] + 1e-12)
    assert np.all(res.extra["gamma1"] > 1.0)


def test_code_units(table_dir, table):
    """Code units in, code units out: same physics as cgs."""
    units = Units.from_dist_mass_G1(6.9595e10, 1.9891e33)
    abar, zbar = CO
    rho_cgs, T = np.array([1e2, 1e6]), np.array([1e7, 3e8])
    u_cgs = helm.energy_from_rhoT(table, rho_cgs, T, abar, zbar)
    cgs = compute(15, rho_cgs, u=u_cgs, temperature=T, tables=table_dir)
    code = compute(15, rho_cgs / units.unit_density, u=u_cgs / units.unit_ergg, temperature=T,
                   tables=table_dir, units=units)
    np.testing.assert_allclose(code["temperature"], cgs["temperature"], rtol=1e-12)
    np.testing.assert_allclose(code["pressure"] * units.unit_pressure, cgs["pressure"], rtol=1e-12)
    np.testing.assert_allclose(code["sound_speed"] * units.unit_velocity, cgs["sound_speed"], rtol=1e-12)


def test_returned_pressure_is_at_the_temperature_before_the_last_update(table):
    """Phantom's quirk, checked step by step with maxiter = 1: one Newton step from T0 to T1
    (limited to [T0/2, 2 T0]); the loop evaluates the table at T1 and updates to T2; P and cs come
    from the T1 evaluation, the temperature returned is T2."""
    abar, zbar = CO
    rho, T = np.array([1e3, 1e6]), np.array([2e7, 4e8])
    u = helm.energy_from_rhoT(table, rho, T, abar, zbar)
    t0 = T * np.array([1.7, 0.8])
    r0 = pres_sound(table, t0, rho, abar, zbar)
    t1 = np.clip(t0 - (r0["ener"] - u) / r0["denerdt"], 0.5 * t0, 2 * t0)
    r1 = pres_sound(table, t1, rho, abar, zbar)
    t2 = np.clip(t1 - (r1["ener"] - u) / r1["denerdt"], 0.5 * t1, 2 * t1)
    out = helm.solve_temperature(table, rho, u, t0, abar, zbar, maxiter=1)
    np.testing.assert_array_equal(out["pres"], r1["pres"])
    np.testing.assert_array_equal(out["sound"], r1["sound"])
    np.testing.assert_array_equal(out["temperature"], t2)


def test_newton_step_limits_and_iteration_count(table):
    """Each step is limited to a factor 2 of the previous T: from T0 = T/50 the solver needs at
    least log2(50) ~ 6 steps to climb."""
    abar, zbar = CO
    rho, T = np.array([1.0]), np.array([5e7])
    u = helm.energy_from_rhoT(table, rho, T, abar, zbar)
    r = helm.solve_temperature(table, rho, u, T / 50, abar, zbar)
    assert r["converged"][0] and r["iterations"][0] >= 6
    assert r["temperature"][0] == pytest.approx(5e7, rel=1e-4)


def test_phantom_fatal_cases_are_nan_and_flagged(table_dir):
    rho = np.array([0.0, -1.0, 1.0, 1.0, 1.0, 1.0])
    t0 = np.array([1e7, 1e7, 0.0, -1.0, np.nan, 1e7])
    res = compute(15, rho, u=np.full(6, 1e15), temperature=t0, tables=table_dir)
    assert np.all(np.isnan(res["pressure"][:5])) and np.all(np.isnan(res["temperature"][:5]))
    assert np.isfinite(res["pressure"][5])
    assert res.flags[helm.FLAG_RHO] == 2 and res.flags[helm.FLAG_NO_GUESS] == 3
    with pytest.raises(StrictModeError, match="ieos=15"):
        compute(15, rho, u=np.full(6, 1e15), temperature=t0, tables=table_dir, strict=True)


def test_temperature_guess_and_u_are_required(table_dir):
    with pytest.raises(MissingInputError, match="temperature"):
        compute(15, [1.0], u=[1e15], tables=table_dir)
    with pytest.raises(MissingInputError, match="u"):
        compute(15, [1.0], temperature=[1e7], tables=table_dir)


def test_off_table_temperature_is_clamped_and_flagged(table_dir):
    """u far above/below what the table spans: T is clamped at 1e13 / 1e3 K and the iteration
    stops there (Phantom's 'too hot/too cold' exit); counted, values kept."""
    rho = np.array([1.0, 1.0, 1e3])
    table = read_helm_table(table_dir / "helm_data.tab")
    u = np.array([1e40, -1e10, helm.energy_from_rhoT(table, [1e3], [1e7], *CO)[0]])
    t0 = np.array([5e12, 2e3, 1e7])
    res = compute(15, rho, u=u, temperature=t0, tables=table_dir)
    assert res["temperature"][0] == pytest.approx(1e13, rel=1e-14)
    assert res["temperature"][1] == pytest.approx(1e3, rel=1e-14)
    assert res.flags[helm.FLAG_T_LIMIT] == 2
    assert np.all(np.isfinite(res["pressure"])) and not res.converged[:2].any()


def test_density_off_table_is_extrapolated_and_flagged(table_dir, table):
    abar, zbar = CO
    rho = np.array([1e-13, 5e15])  # ye*rho = 5e-14 and 2.5e15: outside 1e-12..1e15
    T = np.array([1e6, 1e9])
    u = helm.energy_from_rhoT(table, rho, T, abar, zbar)
    res = compute(15, rho, u=u, temperature=T * 1.1, tables=table_dir)
    assert res.flags[helm.FLAG_RHO_RANGE] == 2
    assert np.all(np.isfinite(res["pressure"]))


def test_unconverged_after_max_iterations_keeps_values(table):
    abar, zbar = CO
    rho, T = np.array([1.0, 10.0]), np.array([1e7, 1e8])
    u = helm.energy_from_rhoT(table, rho, T, abar, zbar)
    r = helm.solve_temperature(table, rho, u, T * 3, abar, zbar, maxiter=2, tol=1e-300)
    assert r["maxed"].all() and not r["converged"].any()
    assert np.all(r["iterations"] == 2) and np.all(np.isfinite(r["pres"]))


def test_grid_nodes_are_c_library_pow():
    """Phantom's nodes are 10.0**(lo + (k-1)*step) with gfortran calling the C library's pow;
    numpy's SIMD power can be 1 ulp off at some nodes, which shifts every in-cell coordinate there.
    (Learned by building Phantom's module: with np.power nodes ~10% of evaluations differed.)"""
    from phantomeos_cli.eos.helmholtz.table import make_grid
    g = make_grid()
    tstp, dstp = (13.0 - 3.0) / 100.0, (15.0 - (-12.0)) / 270.0
    assert all(g.t[k] == math.pow(10.0, 3.0 + k * tstp) for k in range(101))
    assert all(g.d[k] == math.pow(10.0, -12.0 + k * dstp) for k in range(271))
    assert all(g.ddi[k] == 1.0 / (g.d[k + 1] - g.d[k]) for k in range(270))


def test_coulomb_powers_are_c_library_pow(table):
    """lami = 1/s**third, plasg**0.25 (strong) and plasg**1.9885 (weak) evaluated with the C pow,
    one scalar at a time here, agree bit for bit with the vectorised pres_sound."""
    abar, zbar = CO
    rng = np.random.default_rng(11)
    den = 10 ** rng.uniform(-6, 9, 300)
    temp = 10 ** rng.uniform(3, 9, 300)
    r = pres_sound(table, temp, den, abar, zbar, full=True)
    third = 1.0 / 3.0
    for k in range(den.size):
        xni = NA * (1.0 / abar) * den[k]
        s = (4.0 / 3.0) * PI * xni
        lami = 1.0 / math.pow(s, third)
        plasg = zbar * zbar * (QE * QE) * (1.0 / (KB * temp[k])) * (1.0 / lami)
        assert r["plasg"][k] == plasg
        pion = xni * (KB * temp[k])
        if plasg >= 1.0:
            x = math.pow(plasg, 0.25)
            ec = NA * (1.0 / abar) * KB * temp[k] * (-0.898004 * plasg + 0.96786 * x + 0.220703 / x - 0.86097)
            pc = (1.0 / 3.0) * den[k] * ec
        else:
            z = 0.288675 * (plasg * math.sqrt(plasg)) - (1.0 / 3.0) * 0.29561 * math.pow(plasg, 1.9885)
            pc = -pion * z
        if not r["coulomb_dropped"][k]:
            assert r["pcoul"][k] == pytest.approx(pc, rel=1e-15, abs=0)


def test_infinite_u_climbs_to_the_table_limit_by_factor_two(table_dir, table):
    """u = +inf: every Newton step is cut to T -> 2T, so from T0 = 1e6 the first step gives 2e6 and
    iteration k gives 2^(k+1) 1e6; it passes 1e13 at k = 23 and is clamped there.  P and cs are those
    at 2^23 1e6 (the T before the last update), finite; u = -inf halves down to 1e3 K likewise."""
    res = compute(15, [1.0, 1.0], u=[np.inf, -np.inf], temperature=[1e6, 1e6], tables=table_dir)
    k_hot = math.ceil(math.log2(1e13 / 1e6)) - 1
    assert res["temperature"][0] == table.grid.tempmax and res.iterations[0] == k_hot
    ref = pres_sound(table, np.array([1e6 * 2.0 ** k_hot]), np.array([1.0]), *CO)
    assert res["pressure"][0] == ref["pres"][0] and res["sound_speed"][0] == ref["sound"][0]
    k_cold = math.ceil(math.log2(1e6 / 1e3)) - 1
    assert res["temperature"][1] == table.grid.tempmin and res.iterations[1] == k_cold
    assert res.flags[helm.FLAG_T_LIMIT] == 2


def test_nan_u_runs_thirty_iterations_to_nan(table_dir):
    """nan u (or rho): Phantom has no check, runs its 30 iterations on nan and warns; nan, flagged."""
    res = compute(15, [1.0, np.nan], u=[np.nan, 1e15], temperature=[1e6, 1e6], tables=table_dir)
    assert np.all(np.isnan(res["temperature"])) and np.all(np.isnan(res["pressure"]))
    assert np.all(res.iterations == 30) and res.flags[helm.FLAG_MAXITER] == 2


def test_kernel_equals_numpy_oracle(table):
    """The compiled kernel repeats the oracle's arithmetic: bit-identical T, P, cs, gamma1,
    iteration counts and flags, over the whole table, off it, with poor guesses and non-finite u/rho."""
    rng = np.random.default_rng(21)
    n = 20000
    for comp in ((0, 0, .5, .5, 0, 0), (.7, .3, 0, 0, 0, 0)):
        abar, zbar = abar_zbar(comp)
        rho = 10 ** rng.uniform(-14, 17, n)
        T = 10 ** rng.uniform(2.5, 13.5, n)
        u = helm.energy_from_rhoT(table, rho, np.clip(T, 1e3, 1e13), abar, zbar) * rng.choice([1, 1, 1, .3, 3.], n)
        t0 = T * 10 ** rng.uniform(-1, 1, n)
        u[:20], u[20:40], u[40:60], rho[60:80], t0[80:100] = np.inf, -np.inf, np.nan, np.nan, np.inf
        a = hi.solve_temperature(table, rho, u, t0, abar, zbar)
        b = helm.solve_temperature(table, rho, u, t0, abar, zbar)
        for k in a:
            np.testing.assert_array_equal(a[k], b[k], err_msg=k)
        assert a["maxed"].any() and a["hit_limit"].any() and a["converged"].any()
        # few iterations, and maxiter = 0 (the first Newton step only, no table values returned)
        for maxiter in (0, 1, 2):
            a = hi.solve_temperature(table, rho[:2000], u[:2000], t0[:2000], abar, zbar, maxiter=maxiter)
            b = helm.solve_temperature(table, rho[:2000], u[:2000], t0[:2000], abar, zbar, maxiter=maxiter)
            for k in a:
                np.testing.assert_array_equal(a[k], b[k], err_msg=f"{k}, maxiter={maxiter}")


def test_pres_sound_kernel_equals_numpy_oracle(table):
    """The evaluation at given (rho, T) behind energy_from_rhoT: bit-identical P, cs, e, de/dT and
    Gamma1, in and off the table (both Coulomb branches, Coulomb dropped, extrapolation)."""
    rng = np.random.default_rng(22)
    n = 20000
    rho = 10 ** rng.uniform(-14, 17, n)
    T = 10 ** rng.uniform(2.5, 13.5, n)
    for comp in ((0, 0, .5, .5, 0, 0), (.7, .3, 0, 0, 0, 0)):
        abar, zbar = abar_zbar(comp)
        a = pres_sound(table, T, rho, abar, zbar, full=True)
        b = hk.pres_sound(table, T, rho, abar, zbar)
        assert a["coulomb_dropped"].any() and (a["plasg"] >= 1).any() and (a["plasg"] < 1).any()
        for k in b:
            np.testing.assert_array_equal(a[k], b[k], err_msg=k)
        np.testing.assert_array_equal(helm.energy_from_rhoT(table, rho, T, abar, zbar), a["ener"])


@pytest.mark.parametrize("n", [0, 1])
def test_zero_and_one_particle(table_dir, table, n):
    abar, zbar = CO
    rho, T = np.full(n, 1e4), np.full(n, 1e8)
    u = helm.energy_from_rhoT(table, rho, T, abar, zbar)
    assert u.shape == (n,)
    r = helm.solve_temperature(table, rho, u, 1.2 * T, abar, zbar)
    ref = hi.solve_temperature(table, rho, u, 1.2 * T, abar, zbar)
    for k in ref:
        assert r[k].shape == (n,)
        np.testing.assert_array_equal(r[k], ref[k], err_msg=k)
    res = compute(15, rho, u=u, temperature=1.2 * T, tables=table_dir)
    assert res["temperature"].shape == (n,) and res["pressure"].shape == (n,)
    np.testing.assert_array_equal(res["temperature"], ref["temperature"])
    if n:
        assert res.converged.all() and res["temperature"][0] == pytest.approx(1e8, rel=1e-4)


# ------------------------------------------------------------------------- real data --------
def test_real_helmholtz_table_when_available():
    base = _ORIG_ENV  # the autouse fixture hides the variable from the other tests
    if not base:
        pytest.skip("no real helm_data.tab: set PHANTOM_EOS_TABLES to a folder (or Phantom checkout) holding "
                    "Phantom's data/eos/helmholtz/helm_data.tab to run this test (Phantom downloads it from "
                    "https://zenodo.org/records/13163286, datafiles.f90); Phantom's numbers on a synthetic table: "
                    "tests/test_tabulated_vs_phantom.py")
    try:
        folder = tables.find_tables(15, ["helm_data.tab"], "helmholtz", tables_dir=base)
    except TableNotFoundError:
        pytest.skip(f"PHANTOM_EOS_TABLES={base} holds no helm_data.tab (Phantom's data/eos/helmholtz); "
                    "skipping the real-table test")
    tab = read_helm_table(folder / "helm_data.tab")
    assert tab.shape == (271, 101)
    abar, zbar = CO
    rho = np.logspace(-2, 9, 12)
    for T in (1e6, 1e8):
        r = pres_sound(tab, np.full(rho.size, T), rho, abar, zbar)
        assert np.all(r["pres"] > 0) and np.all(np.diff(r["pres"]) > 0)
        assert np.all(r["sound"] > 0) and np.all(r["sound"] < C)
        res = compute(15, rho, u=r["ener"], temperature=np.full(rho.size, 1.3 * T), tables=folder)
        np.testing.assert_allclose(res["temperature"], T, rtol=1e-3)


def test_phantom_reference_for_ieos15_is_the_synthetic_table():
    """Phantom's ieos 15 numbers are those on the synthetic table (tests/data/tabulated, compared in
    tests/test_tabulated_vs_phantom.py); ../shared/reference has none (tables not in Phantom's repository)."""
    from phantom_reference import TABULATED, reference_dir

    assert have_reference(15)
    if reference_dir(15) != TABULATED:
        pytest.fail(f"{reference_dir(15)} now has eos15.csv: add a validation test against it (the synthetic-table "
                    "comparison would read it instead of tests/data/tabulated)")
