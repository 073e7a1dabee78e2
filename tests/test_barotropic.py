"""ieos 8, barotropic: Phantom's numbers, init_eos behaviour, every threshold at and one ulp either side."""
import math

import numpy as np
import pytest
from oracles.closed_forms import branch_index
from phantom_reference import compare, describe, have_reference, run_reference

from phantomeos_cli import compute
from phantomeos_cli.api import FLAG_RHO_NEGATIVE, FLAG_RHO_ZERO
from phantomeos_cli.eos import get_model
from phantomeos_cli.eos.barotropic import FLAG_TRANSITION_NAN, WARN_NO_WARM, barotropic_setup
from phantomeos_cli.errors import ParameterError
from phantomeos_cli.params import resolve
from phantomeos_cli.units import Units

CLOUD = Units.from_dist_mass_G1(1e16, 1.9891e33)
UD = CLOUD.unit_density
POLYK = (2e4 / CLOUD.unit_velocity) ** 2
POLYK2 = (1e5 / CLOUD.unit_velocity) ** 2
CGS = (1e-18, 1e-14, 1e-10, 1e-3, 1e-1)  # Phantom's default rhocrit0..4 [g/cm^3]
GAMMAS = (1.4, 1.1, 5.0 / 3.0, 1.1)


def run(rho, **par):
    par.setdefault("polyk", POLYK)
    return compute(8, np.atleast_1d(np.asarray(rho, dtype=float)), params=par, units=CLOUD)


def setup_for(**par):
    par.setdefault("polyk", POLYK)
    p = resolve(get_model(8), overrides=par)
    return barotropic_setup(p, UD)


def expected(rho, polyk2, drho):
    """P/rho from the published piecewise definition, one density at a time (math module)."""
    rc = [c / UD for c in CGS]
    g1, g2, g3, g4 = GAMMAS
    if polyk2 > 0 and drho > 0:
        rT = rc[0] * (1 - drho)
        if rho < rT:
            return polyk2
        if rho < rc[0]:  # straight line in log(P/rho)-log(rho) from (rT, polyk2) to (rc0, polyk)
            f = (math.log(rho) - math.log(rT)) / (math.log(rc[0]) - math.log(rT))
            return math.exp(math.log(polyk2) + f * (math.log(POLYK) - math.log(polyk2)))
    elif polyk2 > 0 and rho < rc[0]:
        return polyk2
    if rho < rc[1]:
        return POLYK
    p1 = POLYK
    if rho < rc[2]:
        return p1 * (rho / rc[1]) ** (g1 - 1)
    p2 = p1 * (rc[2] / rc[1]) ** (g1 - 1)
    if rho < rc[3]:
        return p2 * (rho / rc[2]) ** (g2 - 1)
    p3 = p2 * (rc[3] / rc[2]) ** (g2 - 1)
    if rho < rc[4]:
        return p3 * (rho / rc[3]) ** (g3 - 1)
    return p3 * (rc[4] / rc[3]) ** (g3 - 1) * (rho / rc[4]) ** (g4 - 1)


# -- Phantom's own numbers -------------------------------------------------------------------------

def test_matches_phantom():
    if not have_reference(8):
        pytest.skip("no Phantom reference grid: neither ../shared/reference nor the in-repo tests/data/reference "
                    "(made by tests/data/make_reference_subset.py) is present")
    rows, ours = run_reference(8)
    # gamma is our addition; the reference gamma_out only echoes gamma_in, so it is not compared
    report = compare(rows, ours, columns=("pressure", "sound_speed", "temperature"))
    assert set(report) == {"pressure", "sound_speed", "temperature"}
    tol = get_model(8).tolerance
    for name, (err, i, count) in report.items():
        print(f"ieos 8 {name}: worst rel err {err:.3g} over {count} rows")
        assert err <= tol, f"{name}: rel err {err:.3g} at {describe(rows, i)}"


def test_gamma_is_phantoms_internal_gamma():
    """Phantom's cs^2/(P/rho) recovers the gamma it used; ours must be the same."""
    if not have_reference(8):
        pytest.skip("no Phantom reference grid: neither ../shared/reference nor the in-repo tests/data/reference "
                    "(made by tests/data/make_reference_subset.py) is present")
    rows, ours = run_reference(8)
    with np.errstate(invalid="ignore", divide="ignore"):
        g = rows["spsound"] ** 2 / rows["ponrho"]
    ok = np.isfinite(g)
    assert ok.sum() > 100
    np.testing.assert_allclose(ours["gamma"][ok], g[ok], rtol=1e-13)


# -- independent evaluation -------------------------------------------------------------------------

@pytest.mark.parametrize("polyk2,drho", [(POLYK2, 0.5), (POLYK2, 0.0), (0.0, 0.5)])
def test_independent_formula(polyk2, drho):
    rho_cgs = 10 ** np.linspace(-24, 3, 541)
    rho = rho_cgs / UD
    res = run(rho, polyk2=polyk2, drhocrit0=drho, mu=2.381)
    exp = np.array([expected(r, polyk2, drho) for r in rho])
    np.testing.assert_allclose(res["pressure"] / rho, exp, rtol=1e-13)
    np.testing.assert_allclose(res["sound_speed"] ** 2, res["gamma"] * exp, rtol=1e-13)
    np.testing.assert_allclose(res["temperature"], CLOUD.temperature_coef * 2.381 * exp, rtol=1e-13)


# -- init_eos behaviour -------------------------------------------------------------------------------

def test_default_polyk2_zero_removes_warm_medium():
    s = setup_for()  # polyk2 defaults to 0 (Phantom's set_defaults_eos)
    assert s.warm_medium_reset and s.rhocritT == 0.0 and s.rhocrit[0] == 0.0 and s.drhocrit0 == 0.0
    rho = np.array([1e-30, 0.5 * CGS[0], 2 * CGS[0]]) / UD
    res = run(rho)
    assert np.all(res["sound_speed"] == math.sqrt(POLYK)) and np.all(res["gamma"] == 1.0)
    np.testing.assert_allclose(res["pressure"], rho * POLYK, rtol=1e-15)
    assert WARN_NO_WARM in res.params.warnings


def test_thresholds_converted_once_with_unit_density():
    s = setup_for(polyk2=POLYK2, drhocrit0=0.5)
    assert s.rhocrit[1:] == tuple(c / UD for c in CGS[1:])
    assert s.rhocrit[0] == CGS[0] / UD and s.rhocritT == (CGS[0] / UD) * 0.5
    # fac4 carries gamma3 (what makes P continuous at rhocrit4)
    fac3 = s.fac[1]
    assert s.fac[2] == fac3 * (s.rhocrit[4] / s.rhocrit[3]) ** (GAMMAS[2] - 1.0)


def test_drhocrit_zero_moves_boundary():
    s = setup_for(polyk2=POLYK2, drhocrit0=0.0)
    assert s.rhocritT == CGS[0] / UD and s.rhocrit[0] == 0.0 and not s.warm_medium_reset


def test_order_of_thresholds_checked():
    with pytest.raises(ParameterError, match="ordering"):
        setup_for(rhocrit2cgs=1e-15)


def test_infile_names():
    infile = {"drhocrit": "0.3", "rhocrit0": "1e-20", "rhocrit4": "1.0E-02", "gamma4": "1.05", "gamma3": "1.6"}
    p = resolve(get_model(8), infile=infile, header={"RK2": 1.5 * POLYK, "polyk2": POLYK2})
    assert (p.drhocrit0, p.rhocrit0cgs, p.rhocrit4cgs, p.gamma4, p.gamma3) == (0.3, 1e-20, 1e-2, 1.05, 1.6)
    assert p.sources["drhocrit0"] == ".in" and p.sources["polyk2"] == "header"
    assert (p.rhocrit1cgs, p.gamma1, p.gamma2) == (1e-14, 1.4, 1.1)  # module defaults


# -- hard cases: each threshold exactly, and one ulp either side --------------------------------------

def _around(t):
    return np.array([np.nextafter(t, -np.inf), t, np.nextafter(t, np.inf)])


@pytest.mark.parametrize("k", [1, 2, 3, 4])
@pytest.mark.parametrize("polyk2,drho", [(POLYK2, 0.5), (POLYK2, 0.0), (0.0, 0.5)])
def test_upper_thresholds_strict_and_continuous(k, polyk2, drho):
    t = CGS[k] / UD
    res = run(_around(t), polyk2=polyk2, drhocrit0=drho)
    gam_lo = 1.0 if k == 1 else GAMMAS[k - 2]
    assert list(res["gamma"]) == [gam_lo, GAMMAS[k - 1], GAMMAS[k - 1]]  # rho == t takes the upper branch
    ponrho = res["pressure"] / _around(t)
    assert ponrho[0] == pytest.approx(ponrho[1], rel=1e-14)  # P continuous, cs jumps with gamma
    assert ponrho[2] == pytest.approx(ponrho[1], rel=1e-14)
    if k == 1:
        assert ponrho[1] == POLYK * 1.0  # (rho/rhocrit1)**(gamma1-1) = 1 exactly at rhocrit1


def test_warm_thresholds_with_transition():
    s = setup_for(polyk2=POLYK2, drhocrit0=0.5)
    rT, r0 = s.rhocritT, s.rhocrit[0]
    rho = np.concatenate([_around(rT), _around(r0)])
    assert list(branch_index(rho, s.thresholds())) == [0, 1, 1, 1, 2, 2]
    res = run(rho, polyk2=POLYK2, drhocrit0=0.5)
    ponrho = res["pressure"] / rho
    assert ponrho[0] == POLYK2 and ponrho[4] == POLYK and ponrho[5] == POLYK
    assert ponrho[1] == pytest.approx(POLYK2, rel=1e-14)  # continuous at rhocritT
    assert ponrho[3] == pytest.approx(POLYK, rel=1e-14)  # continuous at rhocrit0
    assert np.all(res["gamma"] == 1.0)


def test_designed_jump_when_drhocrit_zero():
    t = CGS[0] / UD
    res = run(_around(t), polyk2=POLYK2, drhocrit0=0.0)
    ponrho = res["pressure"] / _around(t)
    assert list(ponrho) == [POLYK2, POLYK, POLYK]  # jump by polyk2/polyk at the original rhocrit0
    assert not res.flags


def test_no_warm_threshold_when_polyk2_zero():
    t = CGS[0] / UD
    res = run(_around(t), polyk2=0.0)
    assert list(res["pressure"] / _around(t)) == [POLYK] * 3


def test_rho_zero_nan_negative():
    rho = np.array([0.0, np.nan, -1.0, np.inf])
    warm = run(rho, polyk2=POLYK2)
    assert warm["pressure"][0] == 0.0 and warm["sound_speed"][0] == math.sqrt(POLYK2)
    assert np.isnan(warm["pressure"][1]) and np.isnan(warm["sound_speed"][1]) and np.isnan(warm["temperature"][1])
    # negative rho: Phantom's warm branch would give P/rho = polyk2, P < 0 (not checked by Phantom);
    # decided for every EOS (issue 11): rho < 0 has no physical state, every output NaN and flagged
    assert all(np.isnan(warm[q][2]) for q in warm)
    assert np.isinf(warm["pressure"][3]) and warm["gamma"][3] == GAMMAS[3]
    assert warm.flags == {"non-finite input (rho or u)": 2, FLAG_RHO_NEGATIVE: 1, FLAG_RHO_ZERO: 1}
    cold = run(rho[:1])
    assert cold["sound_speed"][0] == math.sqrt(POLYK)


def test_drhocrit_one_gives_nan_band():
    """drhocrit0 = 1 (allowed by read_options): rhocritT = 0, log10(0) = -inf, Phantom's formula gives NaN."""
    r0 = CGS[0] / UD
    res = run([0.5 * r0, 2 * r0], polyk2=POLYK2, drhocrit0=1.0)
    assert np.isnan(res["pressure"][0]) and res["pressure"][1] == 2 * r0 * POLYK
    assert res.flags == {FLAG_TRANSITION_NAN: 1}
