"""ieos 20 (gas + radiation + recombination, HORMONE): against Phantom's numbers, and without them;
the kernel against the numpy oracle (tests/oracles/gasradrec.py)."""
import math

import numpy as np
import pytest
from oracles import gasradrec as oracle
from oracles import model_replaced
from phantom_reference import compare, describe, fatal_rows, have_reference, load, run_reference

from phantomeos_cli import compute
from phantomeos_cli.eos import get_model
from phantomeos_cli.eos.gasradrec import model as G
from phantomeos_cli.errors import ParameterError, StrictModeError

RG = 8.31446261815324e7
ARAD = 7.5646e-15


# ---- an independent scalar transcription of HORMONE's energy e(rho, T) (erg/cm^3) ---------------
def _edge():
    x, corr = 3.646738, math.inf
    while corr / x > 1e-16:
        x2 = x * x
        num = 1 - (((x2 + 105) * x2 + 945) * x) / (((x2 + 28) * x2 + 63) * 15)
        den = -((((x2 - 21) * x2 + 420) * x2 - 6615) * x2 + 59535) / (15 * ((x2 + 28) * x2 + 63) ** 2)
        corr = num / den
        x -= corr
    return x, x * (1 - ((x * x + 105) * x * x + 945) * x / (((x * x + 28) * x * x + 63) * 15))


EDGE, TC = _edge()


def _tanh_fit(x):
    if abs(x) >= EDGE:
        return math.copysign(1.0, x) - TC / x
    return ((x * x + 105) * x * x + 945) * x / (((x * x + 28) * x * x + 63) * 15)


def _sigm(x):
    if abs(x) >= 1.43713233658279:
        return math.copysign(1.0, x)
    return x * (1.01892853 + (0.61598944 + 0.12291505 * x * x) * x * x) / (1 + (0.481799 + 0.480846 * x * x) * x * x)


def energy(rho, T, X, Z, irecomb=0):
    """u [erg/g] = (a T^4/rho + Rg cveff T + erec) for HORMONE's fit."""
    Y = 1 - X - Z
    eion = [4.36e12, 1.312e13, 2.3723e13, 5.2505e13]
    leion = [math.log10(e / RG) for e in eion]
    for k in range({0: 0, 1: 1, 2: 2, 3: 4}[irecomb]):
        eion[k] = 0.0
    logd, logT = math.log10(rho), math.log10(T)
    logQ = max(-14.0, logd) - 2 * logT + 12
    a = [math.log10(3500.0) / leion[0] if logd < -9.4 else 0.753, 0.821, 0.829, 0.846]
    b = [0.0 if logd < -9.4 else 0.055, 0.055, 0.055, 0.055]
    c = [0.02, 0.025, 0.015, 0.015]
    xs = []
    for k in range(4):
        tt = (a[k] * leion[k] if k == 0 else (1 - 0.005 * Y) * a[k] * leion[k]) + b[k] * logQ
        w = tt * c[k] * (1 + 0.05 * logQ)
        xs.append(0.5 * (_tanh_fit((logT - tt) / w) + 1))
    erec = eion[0] * X * 0.5 * xs[0] + eion[1] * X * xs[1] + 0.25 * Y * (eion[2] * xs[2] + eion[3] * xs[3])
    lnT = math.log(T)
    if xs[0] < 1:
        xmol = (1 - xs[0]) * X
        cvmol = 0.5 * (_sigm((lnT - math.log(130.0)) / 0.7) + _sigm((lnT - math.log(2000.0)) / 0.7) + 5)
        imup = (0.5 * (1 + 2 * xs[1]) * xs[0] * X + 0.25 * (xs[2] + xs[3] - 1) * Y) / (1 - xmol) + 0.5
        cveff = cvmol / 2 * xmol + 1.5 * imup * (1 - xmol)
    else:
        cveff = 1.5 * (0.5 * (xs[0] + 2 * xs[1]) * X + 0.25 * (xs[2] + xs[3] - 1) * Y + 0.5)
    return ARAD * T ** 4 / rho + RG * cveff * T + erec


def _run(rho, u, **params):
    params = {"X": 0.7, "Z": 0.02, "mu": 0.6, **params}
    return compute(20, np.atleast_1d(np.asarray(rho, float)), u=np.atleast_1d(np.asarray(u, float)), params=params)


def _kernel(fn, *args, **kwargs):
    """fn(*args, **kwargs) as the program runs it (the compiled kernels)."""
    return fn(*args, **kwargs)


def _oracle(fn, *args, **kwargs):
    """fn(*args, **kwargs) -- _run, compute, run_reference -- with the numpy oracle as ieos 20."""
    with model_replaced(20, oracle.gasradrec_numpy):
        return fn(*args, **kwargs)


# kernel against oracle: libm vs numpy log10/pow can differ by an ulp; cs^2 holds Phantom's forward
# differences (dlog = 1e-4), which magnify an ulp of log10 by ~1e4
AGREE = (("pressure", 1e-13), ("temperature", 1e-13), ("mu", 1e-13), ("sound_speed", 1e-10), ("gamma", 1e-10))


def _assert_agree(kernel, oracle_result):
    np.testing.assert_array_equal(kernel.converged, oracle_result.converged)
    for q, tol in AGREE:
        np.testing.assert_allclose(oracle_result[q], kernel[q], rtol=tol, atol=0, err_msg=q)


# ---- against Phantom ---------------------------------------------------------------------------
def _ref(use_oracle=False):
    return _oracle(run_reference, 20) if use_oracle else run_reference(20)


@pytest.mark.parametrize("use_oracle", [False, True], ids=["kernel", "oracle"])
def test_matches_phantom(use_oracle):
    """Within the model tolerance (1e-10) wherever Phantom's T is resolved relatively (T >= 1 K).

    Below 1 K Phantom's stopping test max(1e-15 T, 1e-15) is an *absolute* 1e-15 K, so its T is only
    that accurate (row rho=1e-300, u=1e-10: T=1.1e-70 K after one damped step, energy residual
    2.7e-9); there we hold T to Phantom's own absolute tolerance and our residual to be smaller.
    The kernel is the program; the oracle is held to the same numbers."""
    if not have_reference(20):
        pytest.skip("no Phantom reference grid: neither ../shared/reference nor the in-repo tests/data/reference "
                    "(made by tests/data/make_reference_subset.py) is present")
    rows, ours = _ref(use_oracle)
    tol = get_model(20).tolerance
    assert tol == 1e-10
    resolved = rows["temperature"] >= 1.0
    report = compare(rows, ours, select=resolved)
    assert set(report) == {"pressure", "sound_speed", "temperature", "gamma", "mu"}
    for name, (err, i, count) in report.items():
        print(f"ieos 20 {name}: worst rel err {err:.3g} over {count} rows")
        assert err <= tol, f"{name}: rel err {err:.3g} at {describe(rows, i)}"
    ok = np.char.startswith(np.array(rows["status"]).astype(str), "ok")
    cold = ok & ~resolved
    assert cold.any()
    dT = np.abs(ours["temperature"][cold] - rows["temperature"][cold])
    assert np.all(dT <= np.maximum(tol * rows["temperature"][cold], 1e-15))


def _cgs(rows, meta, i):
    h = meta["configs"][rows["config"][i]]["driver_header_after_init_eos"]
    nl = meta["configs"][rows["config"][i]]["namelist_parameters_set_before_init_eos"]
    X, Z = (rows["X_local"][i], rows["Z_local"][i]) if rows["mode"][i] == 1 else (nl["X_in"], nl["Z_in"])
    return rows["rho"][i] * h["unit_density"], rows["u"][i] * h["unit_ergg"], X, Z, nl["irecomb"]


def test_phantom_fatal_rows_converge_or_nan():
    """Where Phantom stops ("Failed to converge", u <= 0, rho = 0, NaN in the fit) we either converge,
    with an energy residual |u(T)-u|/u < 1e-12 by the independent energy function above and the same T
    as Phantom's converged twin (same rho, u, X, Z from another guess) -- or return NaN, only for
    u <= 0, rho <= 0, X = 1 & Z = 0 (0/0 in Phantom's cveff), or eint out of range."""
    if not have_reference(20):
        pytest.skip("no Phantom reference grid: neither ../shared/reference nor the in-repo tests/data/reference "
                    "(made by tests/data/make_reference_subset.py) is present")
    rows, ours = _ref()
    _, meta = load(20)
    fatal = np.flatnonzero(fatal_rows(rows))
    assert fatal.size
    status = np.array(rows["status"]).astype(str)
    config = np.array(rows["config"])
    n_conv = n_twin = 0
    for i in fatal:
        d, u, X, Z, irec = _cgs(rows, meta, i)
        T = ours["temperature"][i]
        if np.isnan(T):
            assert u <= 0 or d <= 0 or (X == 1 and Z == 0) or not (0 < d * u < 1e300) or u < 1e-200, describe(rows, i)
            continue
        n_conv += 1
        assert abs(energy(d, T, X, Z, irec) - u) / u < 1e-12, describe(rows, i)
        # Phantom's converged neighbours 1 ulp away in rho (same config, mode, u, guess): T is continuous
        twin = (np.char.startswith(status, "ok") & (config == config[i]) & (rows["mode"] == rows["mode"][i])
                & (rows["u"] == rows["u"][i]) & (rows["temp_in"] == rows["temp_in"][i])
                & (np.abs(rows["rho"] / rows["rho"][i] - 1) < 1e-15))
        for j in np.flatnonzero(twin):
            n_twin += 1
            assert abs(T - rows["temperature"][j]) <= 1e-10 * T, describe(rows, i)
    assert n_conv >= 0.7 * fatal.size and n_twin > 0


# ---- without ../shared --------------------------------------------------------------------------
def test_known_phantom_failure_converges():
    """A point where Phantom's 500 iterations run out (README of the reference data).  The kernel,
    then the oracle: the same checks, and the two agree."""
    rho, u = 6.3031949110651142e-4, 2404668296818.7231
    runs = []
    for via in (_kernel, _oracle):
        r = via(_run, rho, u)
        assert r.converged[0] and not r.flags
        T = r["temperature"][0]
        assert 7000 < T < 9000
        assert abs(energy(rho, T, 0.7, 0.02) - u) / u < 1e-13
        # warm start from our own T: one iteration, same T
        r2 = via(compute, 20, [rho], u=[u], temperature=[T], params={"X": 0.7, "Z": 0.02})
        assert r2.iterations[0] <= 2 and abs(r2["temperature"][0] / T - 1) < 1e-13
        runs.append((r, r2))
    _assert_agree(runs[0][0], runs[1][0])
    _assert_agree(runs[0][1], runs[1][1])


def _grid():
    """States with logQ = max(-14, log rho) - 2 log T + 12 > -19: at logQ = -20 the fit's widths
    pass through 0 (and turn negative below), where ionisation fractions jump and e(T) is no longer
    monotonic -- outside the fit (Phantom's comment: valid for roughly -6 < logQ < -3.5)."""
    rho, T = np.meshgrid(10.0 ** np.arange(-16, 4.1, 1.0), 10.0 ** np.arange(0.5, 9.1, 0.25))
    rho, T = rho.ravel(), T.ravel()
    keep = np.maximum(-14, np.log10(rho)) - 2 * np.log10(T) + 12 > -19
    return rho[keep], T[keep]


@pytest.mark.parametrize("irecomb", [0, 1, 2, 3])
@pytest.mark.parametrize("X,Z", [(0.7, 0.02), (0.0, 0.02), (0.74, 0.0)])
def test_round_trip_T_u_T(irecomb, X, Z):
    """T -> u by the independent energy() -> T by the solver, over radiation-dominated, gas-dominated
    and ionisation-zone states (rho 1e-16..1e4 g/cm^3, T 3..1e9 K)."""
    rho, T = _grid()
    u = np.array([energy(r, t, X, Z, irecomb) for r, t in zip(rho, T)])
    r = _run(rho, u, X=X, Z=Z, irecomb=irecomb)
    assert r.converged.all() and not r.flags
    err = np.abs(r["temperature"] / T - 1)
    assert err.max() < 1e-11, (rho[err.argmax()], T[err.argmax()], err.max())


def test_limits_radiation_and_gas():
    """Radiation-dominated: P = u rho/3, gamma = 4/3; hot gas-dominated, fully ionised: P = 2/3 u rho,
    gamma = 5/3, mu = 1/(2X + 3/4 Y + Z/2) as HORMONE's fit has it (1/mu = 2X + 3Y/4 + 1/2 Z-ish).
    The kernel, then the oracle: the same checks, and the two agree."""
    runs = []
    for via in (_kernel, _oracle):
        rad = via(_run, [1e-14], [1e19])  # gas and recombination hold ~1e-6 of u here
        assert abs(rad["pressure"][0] / (1e19 * 1e-14 / 3) - 1) < 1e-5
        assert abs(rad["gamma"][0] - 4 / 3) < 1e-5
        gas = via(_run, [1e3], [1e16])
        T = gas["temperature"][0]
        assert T > 1e7
        X, Y = 0.7, 0.28
        imu = (0.5 + 1) * X + 0.25 * (2 - 1) * Y + 0.5  # fully ionised H and He
        assert abs(gas["mu"][0] * imu - 1) < 1e-12
        prad = ARAD * T ** 4 / 3
        assert abs(gas["pressure"][0] / (RG * imu * 1e3 * T + prad) - 1) < 1e-12
        assert abs(gas["gamma"][0] - 5 / 3) < 5e-3
        runs.append((rad, gas))
    _assert_agree(runs[0][0], runs[1][0])
    _assert_agree(runs[0][1], runs[1][1])


def test_ionisation_zone_random():
    """Random points of the H-ionisation zone (where Phantom can stall): all converge, tiny residual.
    The kernel, then the oracle: the same checks, and the two agree."""
    rng = np.random.default_rng(7)
    rho = 10 ** rng.uniform(-10, -1, 2000)
    u = 10 ** rng.uniform(np.log10(1.1e12), np.log10(2.5e12), 2000)
    runs = []
    for via in (_kernel, _oracle):
        r = via(_run, rho, u)
        assert r.converged.all() and not r.flags
        res = [abs(energy(a, t, 0.7, 0.02) - b) / b for a, t, b in zip(rho[:300], r["temperature"][:300], u[:300])]
        assert max(res) < 1e-12
        assert r.iterations.max() < 40
        runs.append(r)
    _assert_agree(*runs)


def test_kernel_equals_oracle():
    rng = np.random.default_rng(3)
    n = 3000
    rho = 10 ** rng.uniform(-18, 4, n)
    u = 10 ** rng.uniform(8, 18, n)
    X = rng.uniform(0, 0.8, n)
    Z = rng.uniform(0, 0.05, n)
    a = _oracle(_run, rho, u, X=X, Z=Z)
    b = _run(rho, u, X=X, Z=Z)
    # libm vs numpy log10/pow can differ by an ulp, which may move a stopping test by one iteration
    di = np.abs(a.iterations - b.iterations)
    assert di.max() <= 1 and np.count_nonzero(di) < n // 100
    np.testing.assert_array_equal(a.converged, b.converged)
    for q in ("pressure", "temperature", "mu"):
        np.testing.assert_allclose(a[q], b[q], rtol=1e-13, atol=0, err_msg=q)
    # cs^2 holds Phantom's forward differences (dlog = 1e-4), which magnify an ulp of log10 by ~1e4
    for q in ("sound_speed", "gamma"):
        np.testing.assert_allclose(a[q], b[q], rtol=1e-10, atol=0, err_msg=q)
    # warm start from the oracle's T: the kernel takes the outputs from its one evaluation (final step
    # <= 1e-14, P and mu moved to T exp(dy) to first order), the oracle evaluates them at T exp(dy)
    T = a["temperature"]
    aw = _oracle(compute, 20, rho, u=u, temperature=T, params={"X": X, "Z": Z, "mu": 0.6})
    bw = compute(20, rho, u=u, temperature=T, params={"X": X, "Z": Z, "mu": 0.6})
    ok = np.isfinite(T)
    assert bw.iterations[ok].max() == 1 and aw.iterations[ok].max() == 1
    for q, tol in (("pressure", 1e-13), ("temperature", 1e-13), ("mu", 1e-13), ("sound_speed", 1e-10),
                   ("gamma", 1e-10)):
        np.testing.assert_allclose(aw[q], bw[q], rtol=tol, atol=0, err_msg=q)
        np.testing.assert_allclose(bw[q], a[q], rtol=tol, atol=0, err_msg=q)


def test_guess_table():
    """The cold-start table (built by the energy kernel): deterministic, equal to the oracle's table
    built from its numpy energy, close to the independent energy's inverse inside its range (looked up
    by the oracle's table_guess, the kernel's lookup in array form), Phantom's guess outside it and for
    per-particle compositions; it makes cold starts short."""
    from phantomeos_cli.eos.gasradrec import ionization as ion
    eion = ion.eion_for(0)
    X, Y = np.array(0.7), np.array(0.28)
    t1 = G.guess_table(X, Y, eion)
    G._TABLES.clear()
    t2 = G.guess_table(X, Y, eion)
    np.testing.assert_array_equal(t1[0], t2[0])
    assert G.guess_table(np.array([0.7, 0.6]), np.array([0.28, 0.38]), eion) is None
    t3 = oracle.guess_table_numpy(X, Y, eion)
    assert t3[1:] == t1[1:]
    np.testing.assert_array_equal(np.isnan(t3[0]), np.isnan(t1[0]))
    np.testing.assert_allclose(t3[0], t1[0], rtol=1e-14, atol=0)  # an ulp of the energy (seen: 1.3e-15)
    rho, T = _grid()
    keep = (rho > 1e-19) & (rho < 1e5) & (T < 1e9)
    rho, T = rho[keep], T[keep]
    u = np.array([energy(r, t, 0.7, 0.02) for r, t in zip(rho, T)])
    inside = (u > 1e6) & (u < 1e22)
    g = oracle.table_guess(rho, u, np.full(rho.size, 0.6), t1)
    err = np.abs(np.log(g[inside] / T[inside]))
    assert np.median(err) < 2e-3 and err.max() < 0.3, (np.median(err), err.max())
    far = np.array([1e-25, 1e-5]), np.array([1e12, 1e30])  # off the table in rho, then in u
    np.testing.assert_array_equal(oracle.table_guess(*far, np.full(2, 0.6), t1),
                                  oracle.initial_guess(*far, np.full(2, 0.6), None))
    rng = np.random.default_rng(5)
    r = _run(10 ** rng.uniform(-10, -1, 4000), 10 ** rng.uniform(11, 15, 4000))
    assert r.converged.all() and r.iterations.mean() < 3.6


def test_per_particle_composition_equals_scalar_runs():
    rho = np.array([1e-8, 1e-4, 1e-2])
    u = np.array([2e12, 1.3e12, 5e13])
    X = np.array([0.7, 0.0, 0.74])
    Z = np.array([0.02, 0.01, 0.0])
    mu = np.array([0.6, 1.3, 2.381])  # only the initial guess
    r = _run(rho, u, X=X, Z=Z, mu=mu)
    for i in range(3):
        s = _run(rho[i], u[i], X=X[i], Z=Z[i], mu=mu[i])
        # the scalar runs start from the guess table, the mixed run from Phantom's guess (no table for
        # varying X, Z): T agrees to round-off, and cs^2 holds Phantom's dlog = 1e-4 forward differences,
        # which turn an ulp of T into ~1e-12
        for q, tol in (("pressure", 1e-14), ("temperature", 1e-14), ("mu", 1e-14), ("gamma", 1e-11),
                       ("sound_speed", 1e-11)):
            assert abs(r[q][i] / s[q][0] - 1) < tol, q


def test_irecomb_zeroes_energies():
    """irecomb=3: no recombination energy, so u = a T^4/rho + Rg cveff T exactly at the solution."""
    rho, u = 1e-6, 1.2e12
    T = {k: _run(rho, u, irecomb=k)["temperature"][0] for k in range(4)}
    # less energy locked in recombination -> hotter; at 1.1e4 K helium is still neutral, so dropping its
    # energies (irecomb 2 -> 3) only removes the fit's ~1e-15 residual fractions: equal to round-off
    assert T[3] >= T[2] * (1 - 1e-15) and T[2] > T[1] > T[0]
    assert T[2] / T[1] > 1.01 and T[1] / T[0] > 1.01
    for k in range(4):
        assert abs(energy(rho, T[k], 0.7, 0.02, k) - u) / u < 1e-13
    with pytest.raises(ParameterError, match="irecomb"):
        _run(rho, u, irecomb=4)


def test_hard_cases_nan_and_flags():
    rho = np.array([1e-6, 1e-6, 0.0, np.nan, 1e-6, 1e-6])
    u = np.array([0.0, -1e12, 1e12, 1e12, np.nan, 1e12])
    r = _run(rho, u)
    assert np.isnan(r["pressure"][:5]).all() and np.isfinite(r["pressure"][5])
    assert r.flags[G.FLAG_U] == 2 and r.flags[G.FLAG_RHO] == 1
    assert r.flags["non-finite input (rho or u)"] == 2
    assert not r.converged[:5].any() and r.converged[5]
    with pytest.raises(StrictModeError):
        compute(20, rho, u=u, params={"X": 0.7}, strict=True)


def test_tiny_u_and_rho():
    """u -> 0: Phantom fails for every u <= 3e8 erg/g; we converge (cold gas, T ~ u/(Rg cv)) down to
    the fit's floor; below it (u ~ 1e-300) there is no T: NaN, flagged.  rho -> 0: radiation only."""
    u = np.array([3e8, 1e6, 1.0, 1e-2])
    r = _run(np.full(4, 1e-4), u)
    assert r.converged.all() and not r.flags
    for t, uu in zip(r["temperature"], u):
        assert abs(energy(1e-4, t, 0.7, 0.02) - uu) / uu < 1e-12
    none = _run([1e10], [1e-290])
    assert np.isnan(none["temperature"][0]) and none.flags == {G.FLAG_NOSOL: 1}
    tiny = _run([1e-299], [1e10])
    T = tiny["temperature"][0]
    assert abs(ARAD * T ** 4 / (1e-299 * 1e10) - 1) < 1e-12
    assert abs(tiny["pressure"][0] / (1e10 * 1e-299 / 3) - 1) < 1e-12


def test_guess_independence_and_warm_start():
    rng = np.random.default_rng(11)
    rho = 10 ** rng.uniform(-12, 0, 500)
    u = 10 ** rng.uniform(10, 16, 500)
    cold = _run(rho, u)
    for guess in (cold["temperature"], np.full(500, 1e4), np.full(500, 1e9), np.full(500, np.nan)):
        w = compute(20, rho, u=u, temperature=guess, params={"X": 0.7, "Z": 0.02, "mu": 0.6})
        assert np.allclose(w["temperature"], cold["temperature"], rtol=1e-12, atol=0)
    w = compute(20, rho, u=u, temperature=cold["temperature"], params={"X": 0.7, "Z": 0.02})
    assert w.iterations.max() == 1


def test_gamma_and_units():
    """Code units: ponrho = P_cgs/(unit_pressure rho), cs = cs_cgs/unit_velocity; gamma = cs^2 rho/P."""
    units = {"udist": 6.9595e10, "umass": 1.9891e33, "utime": 1593.7103639003628}
    from phantomeos_cli.units import Units
    un = Units(**units)
    rho_c, u_c = np.array([1e-7, 2e-3]), np.array([1e-3, 0.1])
    r = compute(20, rho_c, u=u_c, units=units, params={"X": 0.7})
    c = _run(rho_c * un.unit_density, u_c * un.unit_ergg)
    assert np.allclose(r["temperature"], c["temperature"], rtol=1e-14)
    assert np.allclose(r["pressure"] * un.unit_pressure, c["pressure"], rtol=1e-14)
    assert np.allclose(r["sound_speed"] * un.unit_velocity, c["sound_speed"], rtol=1e-14)
    assert np.allclose(r["gamma"], r["sound_speed"] ** 2 * rho_c / r["pressure"], rtol=1e-13)
