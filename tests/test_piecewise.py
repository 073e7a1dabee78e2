"""ieos 9, piecewise polytrope: Phantom's numbers, presets, thresholds at and one ulp either side."""
import math

import numpy as np
import pytest
from phantom_reference import compare, describe, have_reference, run_reference

from phantomeos_cli import compute
from phantomeos_cli.api import FLAG_RHO_ZERO
from phantomeos_cli.eos import get_model
from phantomeos_cli.eos.piecewise import piecewise_setup
from phantomeos_cli.errors import ParameterError
from phantomeos_cli.params import resolve
from phantomeos_cli.units import Units

NS = Units.from_dist_mass_G1(1e6, 1.9891e33)
RC_CGS = (2.62780e12, 5.01187e14, 1.0e15)
DEFAULT = (2.46604e34, 5.0 / 3.0, 3.166, 3.573, 3.281)  # p1 [cgs], gamma0..3
# Read et al. (2009) table 3: log10 p1 [dyn/cm^2], Gamma1..3
READ2009 = {1: (34.392, 3.166, 3.573, 3.281), 2: (34.384, 3.005, 2.988, 2.851),
            3: (34.858, 3.224, 3.033, 1.325), 4: (34.437, 3.514, 3.130, 3.168)}


def preset_from_namelist(meta, config):
    """The reference driver calls the preset 'pwp_preset'; Phantom's setup option is EOSopt."""
    return {"EOSopt": meta["configs"][config]["namelist_parameters_set_before_init_eos"].get("pwp_preset", 0)}


def expected_ponrho(rho_cgs, p1, g0, g1, g2, g3):
    """P/rho [code] from the definition: P continuous, P(rho1) = p1, power laws in cgs, then to code units."""
    r0, r1, r2 = RC_CGS
    if rho_cgs < r0:
        P = p1 * (r0 / r1) ** g1 * (rho_cgs / r0) ** g0
    elif rho_cgs < r1:
        P = p1 * (rho_cgs / r1) ** g1
    elif rho_cgs < r2:
        P = p1 * (rho_cgs / r1) ** g2
    else:
        P = p1 * (r2 / r1) ** g2 * (rho_cgs / r2) ** g3
    return P / rho_cgs / NS.unit_velocity ** 2


def test_matches_phantom():
    if not have_reference(9):
        pytest.skip("no Phantom reference grid: neither ../shared/reference nor the in-repo tests/data/reference "
                    "(made by tests/data/make_reference_subset.py) is present")
    rows, ours = run_reference(9, extra_params=preset_from_namelist)
    report = compare(rows, ours, columns=("pressure", "sound_speed", "temperature"))
    assert set(report) == {"pressure", "sound_speed", "temperature"}
    tol = get_model(9).tolerance
    for name, (err, i, count) in report.items():
        print(f"ieos 9 {name}: worst rel err {err:.3g} over {count} rows")
        assert err <= tol, f"{name}: rel err {err:.3g} at {describe(rows, i)}"


def test_gamma_is_phantoms_internal_gamma():
    if not have_reference(9):
        pytest.skip("no Phantom reference grid: neither ../shared/reference nor the in-repo tests/data/reference "
                    "(made by tests/data/make_reference_subset.py) is present")
    rows, ours = run_reference(9, extra_params=preset_from_namelist)
    with np.errstate(invalid="ignore", divide="ignore"):
        g = rows["spsound"] ** 2 / rows["ponrho"]
    ok = np.isfinite(g)
    assert ok.sum() > 80
    np.testing.assert_allclose(ours["gamma"][ok], g[ok], rtol=1e-13)


@pytest.mark.parametrize("preset", [0, 1, 2, 3, 4])
def test_independent_formula(preset):
    rho_cgs = 10 ** np.linspace(0, 17, 341)
    rho = rho_cgs / NS.unit_density
    res = compute(9, rho, params={"EOSopt": preset, "mu": 2.381}, units=NS)
    if preset:
        lp, *g = READ2009[preset]
        vals = (10 ** lp, 5.0 / 3.0, *g)
    else:
        vals = DEFAULT
    exp = np.array([expected_ponrho(r, *vals) for r in rho_cgs])
    np.testing.assert_allclose(res["pressure"] / rho, exp, rtol=1e-13)
    gam = np.select([rho_cgs < RC_CGS[0], rho_cgs < RC_CGS[1], rho_cgs < RC_CGS[2]], vals[1:4], vals[4])
    np.testing.assert_allclose(res["sound_speed"] ** 2, gam * exp, rtol=1e-13)
    np.testing.assert_allclose(res["temperature"], NS.temperature_coef * 2.381 * exp, rtol=1e-13)


def test_preset_fills_only_defaults():
    p = resolve(get_model(9), overrides={"EOSopt": 3, "gamma3pwp": 2.5})
    s = piecewise_setup(p, NS)
    assert s.gamma == (5.0 / 3.0, 3.224, 3.033, 2.5)  # explicit gamma3pwp wins over MS1's 1.325
    assert s.p1 == 10 ** 34.858 / NS.unit_pressure
    infile = {"p1pwp": "3.0d34", "gamma1pwp": "3.0", "rhocrit2pwp": "2.0E+15"}
    p = resolve(get_model(9), infile=infile, overrides={"EOSopt": 2})
    s = piecewise_setup(p, NS)
    assert s.p1 == 3.0e34 / NS.unit_pressure and s.gamma[1:] == (3.0, 2.988, 2.851)
    assert s.rhocrit[2] == 2.0e15 / NS.unit_density
    with pytest.raises(ParameterError):
        compute(9, np.ones(1), params={"EOSopt": 5}, units=NS)


def _around(t):
    return np.array([np.nextafter(t, -np.inf), t, np.nextafter(t, np.inf)])


@pytest.mark.parametrize("preset", [0, 2, 3])
@pytest.mark.parametrize("k", [0, 1, 2])
def test_thresholds_strict_and_continuous(k, preset):
    s = piecewise_setup(resolve(get_model(9), overrides={"EOSopt": preset}), NS)
    t = RC_CGS[k] / NS.unit_density
    assert s.rhocrit[k] == t  # converted once, rhocritNpwpcgs/unit_density
    rho = _around(t)
    res = compute(9, rho, params={"EOSopt": preset}, units=NS)
    assert list(res["gamma"]) == [s.gamma[k], s.gamma[k + 1], s.gamma[k + 1]]  # rho == t: upper piece
    ponrho = res["pressure"] / rho
    assert ponrho[0] == pytest.approx(ponrho[1], rel=1e-14)
    assert ponrho[2] == pytest.approx(ponrho[1], rel=1e-14)


def test_rho_zero_nan_inf():
    res = compute(9, np.array([0.0, np.nan, np.inf, 1e-300]), units=NS)
    assert res["pressure"][0] == 0.0 and res["sound_speed"][0] == 0.0 and res["gamma"][0] == 5.0 / 3.0
    assert np.isnan(res["pressure"][1]) and np.isnan(res["sound_speed"][1]) and np.isnan(res["temperature"][1])
    assert np.isinf(res["pressure"][2]) and res["gamma"][2] == 3.281
    assert res["pressure"][3] == 0.0  # (1e-300)^(5/3) underflows
    assert res.flags == {"non-finite input (rho or u)": 2, FLAG_RHO_ZERO: 1}  # rho = 0 counted, value kept


def test_presets_match_read_2009():
    for opt, (lp, g1, g2, g3) in READ2009.items():
        s = piecewise_setup(resolve(get_model(9), overrides={"EOSopt": opt}), NS)
        assert s.gamma == (5.0 / 3.0, g1, g2, g3)
        assert s.p1 * NS.unit_pressure == pytest.approx(10 ** lp, rel=1e-15)
        assert math.isclose(s.p2, s.k[2] * s.rhocrit[2] ** g2, rel_tol=1e-15)
