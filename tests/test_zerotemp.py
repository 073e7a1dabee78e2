"""ieos 25 (zero-temperature degenerate electron gas): Phantom's reference numbers, a scalar port
evaluated here with Python's libm, the numpy oracle (tests/oracles/zerotemp.py), high-precision and
limiting-case physics, and the hard cases."""
import math
from fractions import Fraction

import numpy as np
import pytest
from oracles.zerotemp import zerotemp_cgs_numpy
from phantom_reference import compare, describe, have_reference, run_reference

from phantomeos_cli import compute
from phantomeos_cli.eos import get_model
from phantomeos_cli.eos import zerotemp as zt
from phantomeos_cli.errors import ParameterError
from phantomeos_cli.units import Units

# Phantom's physcon values, typed in again
PI, ME, C, H, AMU = 3.1415926536, 9.10938291e-28, 2.997924e10, 6.6260755e-27, 1.660538921e-24
STAR = Units.from_dist_mass_G1(6.9595e10, 1.9891e33)


def scalar_port(rho_cgs, mu_e=2.0):
    """One particle at a time with Python floats (libm), constants folded exactly as gfortran does."""
    p = lambda x, n: float(Fraction(x) ** n)  # noqa: E731
    ne = rho_cgs / (mu_e * AMU)
    x = ((3.0 * ne * p(H, 3)) / (8.0 * PI * p(ME, 3) * p(C, 3))) ** (1.0 / 3.0)
    sq = math.sqrt(1 + x * x)
    f = x * (2 * (x * x) - 3) * sq + 3 * math.log(x + sq)
    pres = (PI * p(ME, 4) * p(C, 5) / (3.0 * p(H, 3))) * f
    cs = 0.0 if rho_cgs <= 0 else math.sqrt((ME * p(C, 2) * (x * x)) / (3.0 * AMU * mu_e * math.sqrt(1.0 + x * x)))
    return pres, cs


def exact_cgs(rho_cgs, mu_e=2.0, dps=60):
    """The same physics in 60-digit arithmetic (no cancellation), same constants."""
    import mpmath as mp
    mp.mp.dps = dps
    r = mp.mpf(rho_cgs)
    ne = r / (mp.mpf(mu_e) * mp.mpf(AMU))
    x = mp.cbrt(3 * ne * mp.mpf(H) ** 3 / (8 * mp.mpf(PI) * mp.mpf(ME) ** 3 * mp.mpf(C) ** 3))
    f = x * (2 * x ** 2 - 3) * mp.sqrt(1 + x ** 2) + 3 * mp.asinh(x)
    pres = mp.mpf(PI) * mp.mpf(ME) ** 4 * mp.mpf(C) ** 5 / (3 * mp.mpf(H) ** 3) * f
    cs = mp.sqrt(mp.mpf(ME) * mp.mpf(C) ** 2 * x ** 2 / (3 * mp.mpf(AMU) * mu_e * mp.sqrt(1 + x ** 2)))
    return float(pres), float(cs)


# -- (a) against Phantom --------------------------------------------------------------------------
def test_matches_phantom():
    if not have_reference(25):
        pytest.skip("no Phantom reference grid: neither ../shared/reference nor the in-repo tests/data/reference "
                    "(made by tests/data/make_reference_subset.py) is present")
    rows, ours = run_reference(25)
    report = compare(rows, ours)
    assert set(report) == {"pressure", "sound_speed", "temperature"}
    tol = get_model(25).tolerance
    for name, (err, i, count) in report.items():
        print(f"ieos 25 {name}: worst rel err {err:.3g} over {count} rows")
        assert err <= tol, f"ieos 25 {name}: rel err {err:.3g} at {describe(rows, i)}"


# -- (b) without ../shared ------------------------------------------------------------------------
RHO_CGS = np.concatenate([10.0 ** np.linspace(-12, 14, 241), [3e-4, 5.3e-5 * 5.9, 1e5, 2e6]])


def test_kernel_is_bit_identical_to_scalar_libm_port():
    """Including the low-density regime where P is round-off noise (and can be negative)."""
    pres, cs = zt.zerotemp_cgs(RHO_CGS, 2.0)
    want = np.array([scalar_port(r) for r in RHO_CGS])
    assert np.array_equal(pres, want[:, 0])
    assert np.array_equal(cs, want[:, 1])
    assert (pres < 0).any(), "expected Phantom's negative round-off pressures at low density"


def test_kernel_small_n():
    """Every N, 0 and 1 included."""
    for n in (0, 1, 2):
        pres, cs = zt.zerotemp_cgs(RHO_CGS[-n:] if n else RHO_CGS[:0], 2.0)
        assert pres.shape == cs.shape == (n,)
        want = np.array([scalar_port(r) for r in RHO_CGS[-n:]]) if n else np.empty((0, 2))
        assert np.array_equal(pres, want[:, 0]) and np.array_equal(cs, want[:, 1])
    res = compute(25, np.array([1.0]), units=STAR)
    assert res["pressure"].shape == (1,) and res["pressure"][0] > 0 and not res.flags


def test_numpy_oracle_agrees_where_well_conditioned():
    rho = 10.0 ** np.linspace(6.5, 14, 200)  # x > ~1.3: no cancellation
    pn, cn = zerotemp_cgs_numpy(rho, 2.0)
    pb, cb = zt.zerotemp_cgs(rho, 2.0)
    assert np.allclose(pn, pb, rtol=5e-15, atol=0)
    assert np.allclose(cn, cb, rtol=2e-15, atol=0)


def test_against_high_precision_physics():
    """Phantom's formula is accurate where x >~ 1; below, cancellation costs ~x^-4 ulp (reproduced)."""
    for rho in (1e7, 1e8, 1e10, 1e12, 1e14):
        pres, cs = zt.zerotemp_cgs(np.array([rho]), 2.0)
        ep, ec = exact_cgs(rho)
        assert pres[0] == pytest.approx(ep, rel=3e-14)
        assert cs[0] == pytest.approx(ec, rel=3e-15)
    pres, _ = zt.zerotemp_cgs(np.array([1e-6]), 2.0)
    ep, _ = exact_cgs(1e-6)
    assert abs(pres[0] - ep) > 1e3 * abs(ep)  # pure round-off there, as in Phantom


def test_limits_and_sound_speed_is_dp_drho():
    mu_e = 2.0
    # non-relativistic: P = (3/pi)^(2/3) h^2/(20 m_e m_u^(5/3)) (rho/mu_e)^(5/3)
    k1 = (3 / math.pi) ** (2 / 3) * H ** 2 / (20 * ME * AMU ** (5 / 3))
    p_lo, _ = exact_cgs(1e2)
    pres = zt.zerotemp_cgs(np.array([1e2, 1e13]), mu_e)[0]
    assert p_lo == pytest.approx(k1 * (1e2 / mu_e) ** (5 / 3), rel=1e-3)
    # ultra-relativistic: P = (3/pi)^(1/3) h c/(8 m_u^(4/3)) (rho/mu_e)^(4/3)
    k2 = (3 / math.pi) ** (1 / 3) * H * C / (8 * AMU ** (4 / 3))
    assert pres[1] == pytest.approx(k2 * (1e13 / mu_e) ** (4 / 3), rel=1e-3)
    rho = np.array([1e6, 1e8, 1e10])
    dr = rho * 1e-5
    pp = zt.zerotemp_cgs(rho + dr, mu_e)[0]
    pm = zt.zerotemp_cgs(rho - dr, mu_e)[0]
    cs = zt.zerotemp_cgs(rho, mu_e)[1]
    assert np.allclose(cs ** 2, (pp - pm) / (2 * dr), rtol=1e-8)


def test_code_units_and_temperature_zero():
    rho = np.array([1e-3, 1.0, 1e3])
    res = compute(25, rho, units=STAR)
    pres, cs = zt.zerotemp_cgs(rho * STAR.unit_density, 2.0)
    assert np.array_equal(res["pressure"], (pres / STAR.unit_pressure) / rho * rho)
    assert np.array_equal(res["sound_speed"], cs / STAR.unit_velocity)
    assert np.all(res["temperature"] == 0.0)
    assert res.extra["mu_e"] == 2.0
    assert not res.flags


def test_hard_cases():
    rho = np.array([0.0, -1.0, 1e300, np.nan, 1.0])
    res = compute(25, rho, units=STAR)
    ponrho = res["pressure"] / np.where(rho == 0, 1, rho)
    assert np.isnan(res["pressure"][0]) and res["sound_speed"][0] == 0.0  # 0/0, cs guard
    # rho < 0: Phantom's guard gives cs = 0; decided for every EOS (issue 11): every output NaN
    assert np.isnan(res["pressure"][1]) and np.isnan(res["sound_speed"][1])
    assert np.isinf(ponrho[2]) and np.isnan(res["sound_speed"][2])  # inf and inf/inf
    assert np.isnan(res["pressure"][3])
    assert np.isfinite(res["pressure"][4]) and res["pressure"][4] > 0
    assert res.flags == {zt.FLAG_RHO_ZERO: 1, zt.FLAG_RHO_NEGATIVE: 1, zt.FLAG_OVERFLOW: 1,
                         "non-finite input (rho or u)": 1}


def test_composition():
    assert zt.mu_e_from([0, 0, 0.5, 0.5, 0, 0]) == 2.0
    assert zt.mu_e_from([1, 0, 0, 0, 0, 0]) == 1.0
    assert zt.mu_e_from([0.7, 0.3, 0, 0, 0, 0]) == pytest.approx(1 / (0.7 + 0.15), rel=1e-15)
    # P depends on n_e = rho/(mu_e m_u) only: pure hydrogen at rho equals C/O at 2 rho, bit for bit
    h = compute(25, np.array([3.0]), params={"xh": 1, "xc": 0, "xo": 0}, units=STAR)
    co = compute(25, np.array([6.0]), units=STAR)
    assert h["pressure"][0] == co["pressure"][0]
    assert h["sound_speed"][0] == pytest.approx(math.sqrt(2) * co["sound_speed"][0], rel=1e-15)  # dP/drho
    res = compute(25, np.ones(1), infile={"xhe": "1.0", "xc": "0.0", "xo": "0.0"}, units=STAR)
    assert res.params.sources["xhe"] == ".in" and res.extra["mu_e"] == 2.0
    with pytest.raises(ParameterError, match="sum"):
        compute(25, np.ones(1), params={"xc": 0.6}, units=STAR)
