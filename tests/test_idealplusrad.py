"""ieos 12 (ideal gas + radiation): Phantom's reference numbers, a high-precision independent solve,
round trips, kernel == numpy oracle (tests/oracles/idealplusrad.py), and the decided hard cases."""
import math

import mpmath
import numpy as np
import pytest
from oracles import idealplusrad as oracle
from oracles import model_replaced
from phantom_reference import compare, describe, have_reference, load, run_reference

from phantomeos_cli import compute
from phantomeos_cli.eos import get_model
from phantomeos_cli.eos.idealplusrad import kernels as K
from phantomeos_cli.eos.idealplusrad import model as ipr
from phantomeos_cli.eos.registry import EOSState, read_only
from phantomeos_cli.params import resolve
from phantomeos_cli.units import Units

RG = 8.31446261815324e7  # Phantom's physcon values, written here independently of the library
ARAD = 7.5646e-15
STAR = Units.from_dist_mass_G1(6.9595e10, 1.9891e33)
TINY = np.finfo(float).tiny


def u_of(rho, T, mu):
    """Specific energy of gas (Phantom's 1.5, monatomic) + radiation, cgs."""
    return 1.5 * RG * T / mu + ARAD * T ** 4 / rho


def mp_solution(rho, u, mu, dps=40):
    """(T, P, gamma, cs) in cgs from a 40-digit root of 1.5 Rg T/mu + a T^4/rho = u (mpmath)."""
    with mpmath.workdps(dps):
        r, e, m = mpmath.mpf(rho), mpmath.mpf(u), mpmath.mpf(mu)
        g, a = mpmath.mpf(1.5) * mpmath.mpf(RG) / m, mpmath.mpf(ARAD) / r
        # the root lies below min(u/g, (u/a)^(1/4))
        hi = min(e / g, (e / a) ** mpmath.mpf(0.25))
        # Newton from above on a convex increasing function: monotone, no overshoot
        T = hi
        for _ in range(200):
            dT = (g * T + a * T ** 4 - e) / (g + 4 * a * T ** 3)
            T -= dT
            if abs(dT) <= mpmath.mpf(10) ** (-dps + 5) * T:
                break
        else:
            raise AssertionError("mpmath reference did not converge")
        P = mpmath.mpf(RG) * r * T / m + mpmath.mpf(ARAD) * T ** 4 / 3
        gam = 1 + P / (r * e)
        cs = mpmath.sqrt(gam * P / r)
        return float(T), float(P), float(gam), float(cs)


def run(rho, u, mu=0.6, units=None, **params):
    return compute(12, np.asarray(rho, dtype=float), u=np.asarray(u, dtype=float),
                   params=dict(mu=mu, **params), units=units)


# ---------------------------------------------------------------- against Phantom (../shared) --

def _pathological(rows):
    """Rows excluded from the tolerance check, each for a documented reason (checked separately below):
    * rho = 0: Phantom's T is a denormal left over when a T^4 underflows; we return T = 0 (P/rho NaN in both);
    * u < 0: Phantom's Newton oscillates for 1000 iterations (warning); we return NaN;
    * status != ok: 'temperature iteration did not converge' -- Phantom returns an unconverged T;
    * Phantom's T is NaN for finite rho, u > 0: its gas guess^4 overflowed; we return the root;
    * 0 < u_cgs*rho_cgs < tiny: Phantom's residual u*rho is subnormal (precision lost, ~1e-11 in T);
      we never form that product."""
    status = np.array(rows["status"]).astype(str)
    with np.errstate(all="ignore"):
        prod = np.array(rows["u_cgs"], dtype=float) * np.array(rows["rho_cgs"], dtype=float)
    phantom_nan = np.isnan(rows["temperature"]) & (rows["rho"] > 0) & (rows["u"] > 0)
    return ((rows["rho"] == 0) | (rows["u"] < 0) | (status != "ok") | phantom_nan | ((prod > 0) & (prod < TINY)),
            phantom_nan | (status == "ok_with_message") & (rows["u"] > 0))


def test_matches_phantom_reference():
    if not have_reference(12):
        pytest.skip("no Phantom reference grid: neither ../shared/reference nor the in-repo tests/data/reference "
                    "(made by tests/data/make_reference_subset.py) is present")
    rows, ours = run_reference(12)
    excluded, _ = _pathological(rows)
    assert excluded.sum() < 0.05 * excluded.size
    report = compare(rows, ours, select=~excluded)
    assert {"pressure", "sound_speed", "temperature", "gamma"} <= set(report)
    tol = get_model(12).tolerance
    assert tol <= 1e-12
    for name, (err, i, count) in report.items():
        print(f"ieos 12 {name}: worst rel err {err:.3g} over {count} rows")
        assert err <= tol, f"{name}: rel err {err:.3g} at {describe(rows, i)}"
    assert report["temperature"][0] <= 1e-14  # in fact ~4e-16: both solvers reach round-off


def test_reference_pathological_rows_follow_decided_behaviour():
    if not have_reference(12):
        pytest.skip("no Phantom reference grid: neither ../shared/reference nor the in-repo tests/data/reference "
                    "(made by tests/data/make_reference_subset.py) is present")
    rows, ours = run_reference(12)
    _, phantom_failed = _pathological(rows)
    rho0 = rows["rho"] == 0
    assert rho0.any() and np.isnan(ours["pressure"][rho0]).all()
    assert (ours["temperature"][rho0 & (rows["u"] >= 0)] == 0).all()
    neg = rows["u"] < 0
    assert neg.any() and np.isnan(ours["temperature"][neg]).all()
    # where Phantom's Newton failed, ours converged to the root of the cgs equation
    assert phantom_failed.any()
    _, meta = load(12)
    for i in np.flatnonzero(phantom_failed):
        h = meta["configs"][rows["config"][i]]["driver_header_after_init_eos"]
        rho_c, u_c = rows["rho"][i] * h["unit_density"], rows["u"][i] * h["unit_ergg"]
        T = ours["temperature"][i]
        mu = rows["mu_in"][i] if rows["mode"][i] == 1 else 2.381
        assert np.isfinite(T) and T > 0
        assert math.isclose(mp_solution(rho_c, u_c, mu)[0], T, rel_tol=1e-14), describe(rows, i)


# ----------------------------------------------------------------- independent evaluation --

def _regime_grid():
    rho = np.repeat(10.0 ** np.arange(-20, 7, 2.0), 9)
    T = np.tile(10.0 ** np.arange(1.0, 10.0), rho.size // 9)
    return rho, T


@pytest.mark.parametrize("mu", [0.6, 2.381])
def test_against_mpmath_all_regimes(mu):
    rho, T = _regime_grid()
    u = u_of(rho, T, mu)
    res = run(rho, u, mu)
    assert not res.flags and res.converged.all()
    beta = (RG * rho * T / mu) / (RG * rho * T / mu + ARAD * T ** 4 / 3)
    assert beta.min() < 1e-10 and beta.max() > 0.999 and ((beta > 0.1) & (beta < 0.9)).any()
    for i in range(rho.size):
        Tm, Pm, gm, cm = mp_solution(rho[i], u[i], mu)
        assert math.isclose(res["temperature"][i], Tm, rel_tol=2e-15), (rho[i], T[i])
        assert math.isclose(res["pressure"][i], Pm, rel_tol=1e-14), (rho[i], T[i])
        assert math.isclose(res["gamma"][i], gm, rel_tol=1e-14), (rho[i], T[i])
        assert math.isclose(res["sound_speed"][i], cm, rel_tol=1e-14), (rho[i], T[i])


def test_code_units_as_phantom():
    """rho*unit_density, u*unit_ergg in; ponrho = (P/unit_pressure)/rho, cs/unit_velocity out."""
    rho_cgs = np.array([1e-9, 1e-3, 1.0])
    u_cgs = u_of(rho_cgs, np.array([1e4, 3e6, 1e8]), 0.6)
    rho, u = rho_cgs / STAR.unit_density, u_cgs / STAR.unit_ergg
    res = run(rho, u, 0.6, units=STAR)
    for i in range(3):
        Tm, Pm, gm, cm = mp_solution(rho[i] * STAR.unit_density, u[i] * STAR.unit_ergg, 0.6)
        assert math.isclose(res["temperature"][i], Tm, rel_tol=2e-15)
        assert math.isclose(res["pressure"][i] * STAR.unit_pressure, Pm, rel_tol=1e-14)
        assert math.isclose(res["sound_speed"][i] * STAR.unit_velocity, cm, rel_tol=1e-14)


def test_round_trip_T_u_T():
    rng = np.random.default_rng(12)
    n = 20000
    rho = 10.0 ** rng.uniform(-15, 5, n)
    T = 10.0 ** rng.uniform(0, 10, n)
    mu = rng.uniform(0.5, 2.5, n)  # per-particle mu
    res = run(rho, u_of(rho, T, mu), mu)
    assert res.converged.all()
    # dlnT/dlnu <= 1, so T inherits only u's rounding
    np.testing.assert_allclose(res["temperature"], T, rtol=2e-15)
    assert res.iterations.max() <= 2


# --------------------------------------------------------------------- kernel == oracle --

def _mixed_inputs(n=5000):
    rng = np.random.default_rng(7)
    rho = 10.0 ** rng.uniform(-25, 8, n)
    u = 10.0 ** rng.uniform(-10, 25, n)
    specials_rho = [0.0, 0.0, 1e-300, 1.0, 1.0, np.nan, 1.0, -1.0, 1e-300, 1e300, 1.0]
    specials_u = [0.0, 1e20, 1e80, 0.0, -1.0, 1.0, np.inf, 1.0, 1e-300, 1e300, -0.0]
    return np.concatenate([rho, specials_rho]), np.concatenate([u, specials_u])


def _kernel(rho, u, *args, **kw):
    """The kernel's wrapper with rho and u read-only, as the model hands them over (registry.EOSState.read_only):
    the specialisation the warm-up compiled and users run, not one of the test's own."""
    return K.evaluate(read_only(rho), read_only(u), *args, **kw)


@pytest.mark.parametrize("rtol", [1e-15, 1e-9, 1e-6])
def test_kernel_equals_oracle(rtol):
    rho, u = _mixed_inputs()
    for mu in (0.6, np.linspace(0.5, 2.5, rho.size)):
        a = oracle.evaluate_numpy(rho, u, mu, STAR, rtol)
        b = _kernel(rho, u, mu, STAR, rtol)
        assert set(a) == set(b)
        for key in a:
            np.testing.assert_array_equal(a[key], b[key], err_msg=key)
            assert a[key].dtype == b[key].dtype, key


@pytest.mark.parametrize("n", [0, 1, 2, 11, 1999, 2000])
def test_kernel_every_n(n):
    """The kernel runs for every N (the numpy version used to take N < 2000): N = 0 gives empty
    outputs; small N, special inputs and per-particle mu are bit-identical to the oracle."""
    rho, u = _mixed_inputs(max(n - 11, 0))
    rho, u = rho[-n:] if n else rho[:0], u[-n:] if n else u[:0]  # n = 1: the last special (u = -0)
    assert rho.size == n
    for mu in (0.6, np.linspace(0.5, 2.5, n)):
        a = oracle.evaluate_numpy(rho, u, mu, STAR)
        b = _kernel(rho, u, mu, STAR)
        for key in a:
            assert b[key].shape == (n,), key
            np.testing.assert_array_equal(a[key], b[key], err_msg=key)
    res = run(rho, u, units=STAR)
    assert res["temperature"].shape == (n,) and res.converged.shape == (n,)


def test_one_particle():
    u = u_of(1e-3, 1e5, 0.6)
    one = run([1e-3], [u])
    assert one.converged[0] and not one.flags and one.iterations[0] == 2
    Tm, Pm, gm, cm = mp_solution(1e-3, u, 0.6)
    assert math.isclose(one["temperature"][0], Tm, rel_tol=2e-15)
    assert math.isclose(one["pressure"][0], Pm, rel_tol=1e-14)
    assert math.isclose(one["gamma"][0], gm, rel_tol=1e-14)
    assert math.isclose(one["sound_speed"][0], cm, rel_tol=1e-14)


def test_model_equals_oracle_model():
    rho, u = _mixed_inputs(3000)
    p = resolve(get_model(12), overrides={"mu": 0.6})
    st = EOSState(rho=rho, u=u, units=STAR, quantities=frozenset())
    # read-only inputs, as compute() hands a model (EOSState.read_only): the specialisation users run
    a, b = oracle.idealplusrad_numpy(st, p), ipr.idealplusrad(st.read_only(), p)
    for key in ("ponrho", "sound_speed", "temperature", "gamma", "iterations", "converged"):
        np.testing.assert_array_equal(a[key], b[key], err_msg=key)
    assert {k: v.sum() for k, v in a["flags"].items()} == {k: v.sum() for k, v in b["flags"].items()}
    for flag in (ipr.FLAG_U_NEG, ipr.FLAG_U_ZERO, ipr.FLAG_RHO_ZERO, ipr.FLAG_RHO_NEG, ipr.FLAG_CGS):
        assert b["flags"][flag].any(), flag  # the special inputs reach every decided case


def test_kernel_equals_oracle_on_phantom_rows():
    """The oracle through compute() (put in the registry for this test only) on Phantom's rows."""
    if not have_reference(12):
        pytest.skip("no Phantom reference grid: neither ../shared/reference nor the in-repo tests/data/reference "
                    "(made by tests/data/make_reference_subset.py) is present")
    _, ours = run_reference(12)
    with model_replaced(12, oracle.idealplusrad_numpy):
        _, theirs = run_reference(12)
    for key in ours:
        np.testing.assert_array_equal(ours[key], theirs[key], err_msg=key)


# ---------------------------------------------------------------------------- hard cases --

def test_radiation_dominated():
    rho, T = np.array([1e-12]), np.array([1e7])
    res = run(rho, u_of(rho, T, 0.6))
    assert math.isclose(res["temperature"][0], 1e7, rel_tol=2e-15)
    assert math.isclose(res["gamma"][0], 4.0 / 3.0, rel_tol=1e-6)
    assert math.isclose(res["pressure"][0], ARAD * 1e28 / 3, rel_tol=1e-6)


def test_gas_dominated():
    rho, T = np.array([1.0, 1e3]), np.array([100.0, 1e3])
    u = 1.5 * RG * T / 0.6
    res = run(rho, u)
    np.testing.assert_allclose(res["temperature"], T, rtol=1e-15)  # radiation <~ 1e-16 of u
    np.testing.assert_allclose(res["gamma"], 5.0 / 3.0, rtol=1e-12)


def test_transition_beta_half():
    # P_gas = P_rad: Rg rho/mu = a T^3/3
    T = 1e6
    rho = ARAD * T ** 3 / 3 * 0.6 / RG
    res = run([rho], [u_of(rho, T, 0.6)])
    assert math.isclose(res["temperature"][0], T, rel_tol=2e-15)
    assert res.iterations[0] <= 2


def test_u_zero_T_zero_gamma_nan():
    res = run([1.0, 1e-10], [0.0, 0.0])
    assert (res["temperature"] == 0).all() and (res["pressure"] == 0).all()
    assert np.isnan(res["gamma"]).all() and np.isnan(res["sound_speed"]).all()
    assert res.flags[ipr.FLAG_U_ZERO] == 2


def test_u_negative_nan_and_flagged():
    res = run([1.0, 1e-5, 2.0], [-1.0, -1e10, 1e10])
    for q in ("pressure", "temperature", "gamma", "sound_speed"):
        assert np.isnan(res[q][:2]).all() and np.isfinite(res[q][2])
    assert res.flags[ipr.FLAG_U_NEG] == 2
    assert not res.converged[:2].any()


def test_rho_to_zero_and_rho_zero():
    u = np.array([1e10, 1e10, 1e10])
    rho = np.array([1e-300, 1e-200, 0.0])
    res = run(rho, u)
    # tiny rho: radiation-dominated, T = (u rho/a)^(1/4) (gas term negligible)
    T_rad = (u[:2] * rho[:2] / ARAD) ** 0.25
    np.testing.assert_allclose(res["temperature"][:2], T_rad, rtol=1e-14)
    assert np.isfinite(res["pressure"][:2]).all()
    # rho = 0: T = 0, P/rho = 0/0 (as Phantom), flagged
    assert res["temperature"][2] == 0.0
    assert np.isnan(res["pressure"][2]) and np.isnan(res["sound_speed"][2]) and np.isnan(res["gamma"][2])
    assert res.flags == {ipr.FLAG_RHO_ZERO: 1}


def test_nan_input():
    res = run([np.nan, 1.0, 1.0], [1e10, np.nan, 1e10])
    assert np.isnan(res["temperature"][:2]).all() and np.isfinite(res["temperature"][2])
    assert res.flags == {"non-finite input (rho or u)": 2}


def test_where_phantom_fails_we_converge():
    """Phantom's gas guess overflows (T^4 = inf -> NaN) or needs > 1000 iterations here."""
    rho = np.array([1e-300, 1e-300, 1e-250])
    u = np.array([1e80, 1e70, 1e55])
    res = run(rho, u, units=STAR)
    assert res.converged.all() and res.iterations.max() <= 2
    for i in range(3):
        Tm = mp_solution(rho[i] * STAR.unit_density, u[i] * STAR.unit_ergg, 0.6)[0]
        assert math.isclose(res["temperature"][i], Tm, rel_tol=2e-15)


def test_initial_guess_is_irrelevant():
    rho, T = _regime_grid()
    u = u_of(rho, T, 0.6)
    a = run(rho, u)
    b = compute(12, rho, u=u, params={"mu": 0.6}, temperature=np.full(rho.size, 1e20))
    np.testing.assert_array_equal(a["temperature"], b["temperature"])


def test_eos_rtol_parameter():
    model = get_model(12)
    spec = {s.name: s for s in model.parameters}["eos_rtol"]
    assert spec.default == 1e-15 and spec.infile_key is None and spec.header_key is None
    assert "not a Phantom option" in spec.doc
    assert model.iterative
    rho, T = _regime_grid()
    u = u_of(rho, T, 0.6)
    loose = run(rho, u, eos_rtol=1e-6)
    assert loose.params.sources["eos_rtol"] == "argument"
    assert loose.iterations.max() == 1 and loose.converged.all()
    np.testing.assert_allclose(loose["temperature"], T, rtol=1e-6)
    tight = run(rho, u)
    assert tight.iterations.max() == 2


def test_guess_polynomials_accurate():
    t = np.linspace(0, 1, 2001)
    assert np.max(np.abs(oracle.horner(K.GAS_GUESS, t) - K._exact_x(t))) < 3e-5
    assert np.max(np.abs(oracle.horner(K.RAD_GUESS, t) - K._exact_z(t))) < 1e-6
    # the scaled roots really solve the scaled equations
    x, z = K._exact_x(t), K._exact_z(t)
    np.testing.assert_allclose(x + t ** 4 * x ** 4, 1.0, atol=1e-15)
    np.testing.assert_allclose(t * z + z ** 4, 1.0, atol=1e-15)


def test_masked_iteration_with_a_poor_first_guess(monkeypatch):
    """With the first guess replaced by x0 = 1 (error up to 38%), particles need different numbers of
    Newton steps: the kernel's second pass (the oracle's mask) must keep iterating the unconverged
    ones, converge all, and agree with the high-precision root; with maxiter too small they are NaN
    and flagged unconverged.  The oracle gives the same bits."""
    flat_gas = np.zeros_like(K.GAS_GUESS)
    flat_gas[-1] = 1.0
    flat_rad = np.zeros_like(K.RAD_GUESS)
    flat_rad[-1] = 1.0
    monkeypatch.setattr(K, "GAS_GUESS", flat_gas)  # read at call time by the kernel's wrapper and the oracle
    monkeypatch.setattr(K, "RAD_GUESS", flat_rad)
    rho, T = _regime_grid()
    u = u_of(rho, T, 0.6)
    out = _kernel(rho, u, 0.6, Units())
    assert (out["status"] == ipr.ST_OK).all()
    assert out["iterations"].max() > out["iterations"].min() >= 2
    np.testing.assert_allclose(out["temperature"], T, rtol=2e-15)
    short = _kernel(rho, u, 0.6, Units(), maxiter=2)
    unconv = short["status"] == ipr.ST_UNCONVERGED
    assert unconv.any() and np.isnan(short["temperature"][unconv]).all()
    assert np.isfinite(short["temperature"][~unconv]).all()
    for got, maxiter in ((out, K.MAXITER), (short, 2)):
        want = oracle.evaluate_numpy(rho, u, 0.6, Units(), maxiter=maxiter)
        for key in want:
            np.testing.assert_array_equal(got[key], want[key], err_msg=key)
