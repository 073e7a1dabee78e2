"""ieos 23 (Tillotson): Phantom's reference numbers, an independent scalar evaluation, hard cases."""
import math

import numpy as np
import pytest
from phantom_reference import compare, describe, have_reference, run_reference

from phantomeos_cli import compute
from phantomeos_cli.eos import get_model
from phantomeos_cli.params import resolve
from phantomeos_cli.units import Units

BASALT = dict(rho_0=2.7, aparam=0.5, bparam=1.5, A=2.67e11, B=2.67e11, alpha_t=5.0, beta_t=5.0, u_0=4.87e12,
              u_iv=4.72e10, u_cv=1.82e11)
IMPACT = Units.from_dist_mass_G1(6.371315e8, 5.979e27)


def tillotson_scalar(rho, u, m=BASALT):
    """Textbook Tillotson (Benz & Asphaug 1999 / Kegerreis et al. 2019 sound speeds), one particle at a
    time with math.*, written independently of the library: (P, cs) in cgs."""
    r0, a, b, A, B = m["rho_0"], m["aparam"], m["bparam"], m["A"], m["B"]
    al, be, u0, uiv, ucv = m["alpha_t"], m["beta_t"], m["u_0"], m["u_iv"], m["u_cv"]
    eta = rho / r0
    mu = eta - 1
    omega = 1 + u / (u0 * eta ** 2)

    def cold():
        p = (a + b / omega) * rho * u + A * mu + B * mu ** 2
        c2 = (p / rho) * (1 + a + b / omega) + b * (omega - 1) / omega ** 2 * (2 * u - p / rho) \
            + (A + B * (eta ** 2 - 1)) / rho
        return p, c2

    def hot():
        nu = r0 / rho - 1
        ea, eb = math.exp(-al * nu ** 2), math.exp(-be * nu)
        p = a * rho * u + (b * rho * u / omega + A * mu * eb) * ea
        c2 = (p / rho) * (1 + a + b * ea / omega) \
            + ea * (b * rho * u / (omega ** 2 * eta ** 2) * ((2 * u - p / rho) / (u0 * rho) + 2 * al * nu * omega / r0)
                    + A / r0 * (1 + mu / eta ** 2 * (be + 2 * al * nu - eta)) * eb)
        return p, c2

    if rho >= r0 or u < uiv:
        p, c2 = cold()
    elif u < ucv:
        (pc, cc2), (pe, ce2) = cold(), hot()
        w = (u - uiv) / (ucv - uiv)
        p, c2 = w * pe + (1 - w) * pc, w * ce2 + (1 - w) * cc2
    else:
        p, c2 = hot()
    return p, math.sqrt(max(c2, A / r0))


def ours_cgs(rho, u, **params):
    res = compute(23, np.asarray(rho, dtype=float), u=np.asarray(u, dtype=float), params=params or None)
    return res["pressure"], res["sound_speed"], res


def assert_close(a, b, rtol, atol=0.0, what=""):
    a, b = float(a), float(b)
    assert abs(a - b) <= rtol * max(abs(a), abs(b)) + atol, f"{what}: {a!r} vs {b!r}"


# ---------------------------------------------------------------- against Phantom (../shared) --

def _materials(meta, config):
    """The reference's granite/ice/iron tables were made with a Phantom whose *defaults* (incl. u_iv, u_cv)
    were changed; the namelist does not list them, so pass the material constants explicitly."""
    mat = meta["materials"][config.split("_")[0]]
    rename = {"alpha": "alpha_t", "beta": "beta_t"}
    return {rename.get(k, k): v for k, v in mat.items()}


def test_matches_phantom_reference():
    if not have_reference(23):
        pytest.skip("no Phantom reference grid: neither ../shared/reference nor the in-repo tests/data/reference "
                    "(made by tests/data/make_reference_subset.py) is present")
    rows, ours = run_reference(23, extra_params=_materials)
    report = compare(rows, ours)
    assert {"pressure", "sound_speed"} <= set(report)
    tol = get_model(23).tolerance
    assert tol <= 1e-13
    for name, (err, i, count) in report.items():
        print(f"ieos 23 {name}: worst rel err {err:.3g} over {count} rows")
        assert err <= tol, f"{name}: rel err {err:.3g} at {describe(rows, i)}"


# ----------------------------------------------------------------- independent evaluation --

@pytest.mark.parametrize("material", [
    BASALT,
    dict(rho_0=2.68, aparam=0.5, bparam=1.3, A=1.8e11, B=1.8e11, alpha_t=5.0, beta_t=5.0, u_0=1.6e11,
         u_iv=3.5e10, u_cv=1.8e11),  # granite
    dict(rho_0=0.917, aparam=0.3, bparam=0.1, A=9.47e10, B=9.47e10, alpha_t=10.0, beta_t=5.0, u_0=1e11,
         u_iv=7.73e9, u_cv=3.04e10),  # ice
])
def test_formula_all_states(material):
    eta = np.array([1e-6, 1e-3, 0.1, 0.5, 0.8, 0.9, 0.99, 1.0, 1.01, 1.5, 2.0, 5.0])
    fu = np.array([0.0, 1e-3, 0.1, 0.5, 0.99, 1.0, 1.5, 2.0, 3.0, 5.0, 10.0, 1e3])
    E, F = np.meshgrid(eta, fu, indexing="ij")
    rho = (E * material["rho_0"]).ravel()
    u = (F * material["u_iv"]).ravel()
    p, cs, res = ours_cgs(rho, u, **material)
    assert not res.flags
    for i in range(rho.size):
        pr, c = tillotson_scalar(rho[i], u[i], material)
        # P can pass through zero (A mu + ... cancels): absolute floor at round-off of its largest term
        scale = material["A"] * abs(rho[i] / material["rho_0"] - 1) + material["B"] + rho[i] * u[i]
        assert_close(p[i], pr, 1e-12, 1e-15 * scale, f"P eta={rho[i]/material['rho_0']} u={u[i]}")
        assert_close(cs[i], c, 1e-12, 0.0, f"cs eta={rho[i]/material['rho_0']} u={u[i]}")


def test_code_units_conversion():
    """ponrho = P_cgs/(unit_pressure*rho) and cs/unit_velocity, branch tested on cgs rho."""
    rho_cgs = np.array([1.0, 2.0, 2.7, 3.5])
    u_cgs = np.array([1e10, 1e11, 3e11, 5e9])
    res = compute(23, rho_cgs / IMPACT.unit_density, u=u_cgs / IMPACT.unit_ergg, units=IMPACT)
    for i in range(4):
        pr, c = tillotson_scalar(rho_cgs[i] / IMPACT.unit_density * IMPACT.unit_density,
                                 u_cgs[i] / IMPACT.unit_ergg * IMPACT.unit_ergg)
        assert_close(res["pressure"][i] * IMPACT.unit_pressure, pr, 1e-13)
        assert_close(res["sound_speed"][i] * IMPACT.unit_velocity, c, 1e-13)


# ---------------------------------------------------------------------------- hard cases --

def test_rho_equal_rho0_is_compressed_branch():
    """rho = rho_0 exactly: '>=' puts it in the compressed form even for u far above u_cv; mu = 0."""
    u = np.array([0.0, 1e10, 4.72e10, 1e12, 1e14])
    p, cs, _ = ours_cgs(np.full(5, 2.7), u)
    omega = u / 4.87e12 + 1
    np.testing.assert_allclose(p, (0.5 + 1.5 / omega) * 2.7 * u, rtol=1e-15)
    assert p[0] == 0.0
    # just below rho_0 with u > u_cv the expanded form applies instead, which at eta ~ 1 is ~ the same
    p2, _, _ = ours_cgs(np.full(5, np.nextafter(2.7, 0)), u)
    np.testing.assert_allclose(p2[1:], p[1:], rtol=1e-9)


def test_thresholds_u_iv_u_cv_ulps():
    rho = np.full(3, 0.5 * 2.7)
    uiv, ucv = 4.72e10, 1.82e11
    u_iv3 = np.array([np.nextafter(uiv, 0), uiv, np.nextafter(uiv, np.inf)])
    p, cs, _ = ours_cgs(rho, u_iv3)
    pc, cc = tillotson_scalar(rho[0], u_iv3[0])  # cold form just below u_iv
    assert_close(p[0], pc, 1e-14)
    # at u = u_iv the intermediate weight of P_e is exactly 0: P = P_c, continuous
    np.testing.assert_allclose(p, p[0], rtol=1e-13)
    np.testing.assert_allclose(cs, cs[0], rtol=1e-13)
    u_cv3 = np.array([np.nextafter(ucv, 0), ucv, np.nextafter(ucv, np.inf)])
    p, cs, _ = ours_cgs(rho, u_cv3)
    pe, ce = tillotson_scalar(rho[2], u_cv3[2])  # expanded form from u_cv on
    assert_close(p[1], pe, 1e-14)
    np.testing.assert_allclose(p, p[1], rtol=1e-13)
    np.testing.assert_allclose(cs, cs[1], rtol=1e-13)


def test_deep_compression_and_strong_expansion():
    rho = 2.7 * np.array([100.0, 1e4, 1e-6, 1e-6])
    u = np.array([1e10, 1e12, 1e12, 1e9])
    p, cs, res = ours_cgs(rho, u)
    assert np.all(np.isfinite(p)) and np.all(np.isfinite(cs)) and not res.flags
    for i in range(4):
        pr, c = tillotson_scalar(rho[i], u[i])
        assert_close(p[i], pr, 1e-13, what=f"P[{i}]")
        assert_close(cs[i], c, 1e-13, what=f"cs[{i}]")
    assert p[1] > 2.67e11 * 1e8 * 0.99  # B mu^2 dominates
    # eta = 1e-6, u > u_cv: exp(-alpha nu^2) underflows to 0 -> P = a rho u exactly
    assert p[2] == 0.5 * rho[2] * u[2]
    # eta = 1e-6, u < u_iv: cold form, P ~ -A (tension), cs at the floor
    assert p[3] < 0
    assert cs[3] == math.sqrt(2.67e11 / 2.7)


def test_negative_pressure_and_sound_speed_floor():
    rho = 2.7 * np.array([0.9, 0.5, 0.99])
    p, cs, _ = ours_cgs(rho, np.zeros(3))
    mu = rho / 2.7 - 1
    np.testing.assert_allclose(p, 2.67e11 * mu + 2.67e11 * mu * mu, rtol=1e-14)
    assert np.all(p < 0)
    assert np.all(cs >= math.sqrt(2.67e11 / 2.7))


def test_rho_zero_is_nan_and_flagged():
    p, cs, res = ours_cgs(np.array([0.0, 0.0, 2.7]), np.array([0.0, 1e12, 1e10]))
    assert np.isnan(p[:2]).all() and np.isnan(cs[:2]).all()
    assert np.isfinite(p[2])
    assert sum(v for k, v in res.flags.items() if "rho = 0" in k) == 2


def test_negative_u_accepted():
    rho = np.array([2.0, 3.0, 1e-3])
    u = np.array([-1e10, -1e11, -5e9])
    p, cs, res = ours_cgs(rho, u)
    assert not res.flags
    for i in range(3):
        pr, c = tillotson_scalar(rho[i], u[i])
        assert_close(p[i], pr, 1e-13, what="P")
        assert_close(cs[i], c, 1e-13, what="cs")


def test_parameters_sources():
    model = get_model(23)
    p = resolve(model)
    for k, v in BASALT.items():
        assert p[k] == v and p.sources[k] == "default"
    # .in options are read; u_iv/u_cv are not .in options in Phantom, so a .in entry is ignored
    p = resolve(model, infile={"rho_0": "3.0", "alpha_t": "10.", "u_iv": "1e9"})
    assert p.rho_0 == 3.0 and p.alpha_t == 10.0 and p.u_iv == 4.72e10
    p = resolve(model, overrides={"u_iv": "1e9", "u_cv": "2e9"})
    assert p.u_iv == 1e9 and p.sources["u_iv"] == "--set"
    assert "temperature" not in model.yields


def test_u_iv_override_changes_branch():
    rho, u = np.array([1.35]), np.array([5e10])
    p_basalt, _, _ = ours_cgs(rho, u)
    p_alt, _, _ = ours_cgs(rho, u, u_iv=6e10, u_cv=2e11)  # now u < u_iv: cold form
    assert_close(p_alt[0], tillotson_scalar(1.35, 5e10, dict(BASALT, u_iv=6e10, u_cv=2e11))[0], 1e-14)
    assert p_alt[0] != p_basalt[0]


def test_nan_input_propagates():
    p, cs, res = ours_cgs(np.array([np.nan, 2.7]), np.array([1e10, np.nan]))
    assert np.isnan(p).all() and np.isnan(cs).all()
    assert res.flags.get("non-finite input (rho or u)") == 2


# ------------------------------------------------------- compiled kernel == numpy oracle --

import oracles.closed_forms as oracle  # noqa: E402

from phantomeos_cli.eos import tillotson as till  # noqa: E402
from phantomeos_cli.eos.registry import EOSState  # noqa: E402


def _both_backends(rho, u, units, params=None):
    """(numpy oracle with numpy's own exp -- the numpy code as it ran before --, compiled kernel), each as
    {"ponrho": P/rho, "sound_speed": cs} with P/rho formed from P the same way for both."""
    p = resolve(get_model(23), overrides=params or {})
    rho = np.asarray(rho, float)
    st = EOSState(rho=rho, u=np.asarray(u, float), units=units, quantities=frozenset())
    with oracle.numpy_math():
        a = oracle.tillotson(st, p)
    b = till.tillotson(st.read_only(), p)  # as compute() hands it (EOSState.read_only)
    with np.errstate(all="ignore"):
        return ({"ponrho": (a["ponrho"] * rho) / rho, "sound_speed": a["sound_speed"]},
                {"ponrho": b["pressure"] / rho, "sound_speed": b["sound_speed"]})


def test_numba_kernel_matches_numpy_reference():
    rng = np.random.default_rng(23)
    n = 20000
    rho_cgs = np.concatenate([10 ** rng.uniform(-7, 4.5, n) * 2.7, [0.0, 2.7, np.nextafter(2.7, 0), np.nan, 1.0]])
    u_cgs = np.concatenate([10 ** rng.uniform(6, 15, n) * rng.choice([1.0, -1.0], n, p=[0.9, 0.1]),
                            [1e10, 1e12, 1e12, 1e10, np.nan]])
    rho, u = rho_cgs / IMPACT.unit_density, u_cgs / IMPACT.unit_ergg
    a, b = _both_backends(rho, u, IMPACT)
    np.testing.assert_array_equal(np.isnan(a["ponrho"]), np.isnan(b["ponrho"]))
    np.testing.assert_array_equal(np.isnan(a["sound_speed"]), np.isnan(b["sound_speed"]))
    ok = np.isfinite(a["ponrho"])
    # exp() may differ in the last bit between numpy and LLVM; P can cancel towards 0, so the absolute
    # part is round-off of the largest term (A|mu| + B mu^2 + rho u) in code units
    eta = rho_cgs / 2.7
    with np.errstate(divide="ignore", invalid="ignore"):
        scale = (2.67e11 * (np.abs(eta - 1) + (eta - 1) ** 2) + np.abs(rho_cgs * u_cgs)) / (IMPACT.unit_pressure * rho)
    assert np.all(np.abs(a["ponrho"][ok] - b["ponrho"][ok]) <= 4e-16 * np.abs(a["ponrho"][ok]) + 1e-15 * scale[ok])
    np.testing.assert_allclose(b["sound_speed"][ok], a["sound_speed"][ok], rtol=1e-14)
    assert (a["ponrho"] == b["ponrho"]).mean() > 0.95  # bit-identical nearly everywhere


@pytest.mark.skipif(not have_reference(23), reason="no ieos 23 reference grid in ../shared nor tests/data")
def test_numba_kernel_matches_phantom_reference():
    from phantom_reference import config_units, load, relative_error
    rows, meta = load(23)
    status = np.array(rows["status"]).astype(str)
    cfg = np.array(rows["config"])
    worst = 0.0
    for config in dict.fromkeys(rows["config"]):
        sel = np.flatnonzero((cfg == config) & (rows["mode"] == 1) & (status == "ok"))
        _, b = _both_backends(rows["rho"][sel], rows["u"][sel], config_units(meta, config), _materials(meta, config))
        worst = max(worst, relative_error(b["ponrho"] * rows["rho"][sel], rows["pressure"][sel]).max(),
                    relative_error(b["sound_speed"], rows["spsound"][sel]).max())
    assert worst <= get_model(23).tolerance, worst


@pytest.mark.parametrize("which", ["alpha", "beta"])
def test_exp_underflow_band_is_libms_bit_for_bit(which):
    """The kernel passes exp an argument below till.EXP_ZERO as -inf (libm's fast exit, +0 as libm gives such
    an argument through its slow underflow path): where exp's result is subnormal or just rounds to 0
    (arguments -760 .. -700), P follows exp alone (a = b = 0, the other exp = 1) and equals the oracle's,
    computed with libm's exp on the true argument, bit for bit; a threshold above -745.13 would zero a
    subnormal, and the test sees it."""
    x = np.concatenate([np.linspace(-760.0, -700.0, 4001), -745.1332191019412 + np.arange(-40, 41) * 1e-4,
                        [till.EXP_ZERO, np.nextafter(till.EXP_ZERO, 0.0), np.nextafter(till.EXP_ZERO, -np.inf)]])
    rate = 5.0
    nu = np.sqrt(-x / rate) if which == "alpha" else -x / rate  # -alpha nu^2 or -beta nu = x
    rho_cgs = 2.7 / (1.0 + nu)
    u_cgs = np.full_like(x, 1e13)  # > u_cv: the expanded-hot form
    params = dict(aparam=0.0, bparam=0.0, alpha_t=rate if which == "alpha" else 0.0,
                  beta_t=rate if which == "beta" else 0.0)
    p = resolve(get_model(23), overrides=params)
    rho, u = rho_cgs / IMPACT.unit_density, u_cgs / IMPACT.unit_ergg
    st = EOSState(rho=rho, u=u, units=IMPACT, quantities=frozenset())
    want = oracle.tillotson(st, p)["ponrho"] * rho  # libm's exp (the oracle's default)
    got = till.tillotson(st.read_only(), p)["pressure"]
    sub = (want != 0.0) & (np.abs(want) < 1e-290)
    assert sub.sum() > 100 and (want == 0.0).sum() > 100, (sub.sum(), (want == 0.0).sum())  # both sides of 0
    np.testing.assert_array_equal(got.view(np.uint64), want.view(np.uint64))
