"""ieos 7, vertically stratified disc: Phantom's numbers, an independent scalar evaluation, quirks."""
import math

import numpy as np
import pytest
from phantom_reference import compare, describe, have_reference, run_reference

from phantomeos_cli import compute
from phantomeos_cli.api import FLAG_RHO_ZERO
from phantomeos_cli.eos import get_model
from phantomeos_cli.eos.stratified import FLAG_ON_AXIS
from phantomeos_cli.units import Units

DISC = Units.from_dist_mass_G1(1.496e13, 1.9891e33)
BASE = dict(polyk=0.0025, polyk2=0.04, qfacdisc=0.5, qfacdisc2=0.25, alpha_z=3.01, beta_z=0.42, z0=0.1)


def scalar_cs2(x, y, z, istrat, polyk, polyk2, qfacdisc, qfacdisc2, alpha_z, beta_z, z0):
    """The published formulas, one point at a time with the math module."""
    R = math.hypot(x, y)
    mid = polyk * R ** (-2 * qfacdisc)
    atm = polyk2 * R ** (-2 * qfacdisc2)
    zq = z0 * R ** beta_z
    if istrat == 1:
        return atm + (mid - atm) * math.cos(math.pi * z / (2 * zq)) ** 2 if z < zq else atm
    return (mid ** 4 + 0.5 * (1 + math.tanh((abs(z) - alpha_z * zq) / zq)) * atm ** 4) ** 0.25


def test_matches_phantom():
    if not have_reference(7):
        pytest.skip("no Phantom reference grid: neither ../shared/reference nor the in-repo tests/data/reference "
                    "(made by tests/data/make_reference_subset.py) is present")
    rows, ours = run_reference(7)
    report = compare(rows, ours)
    assert set(report) == {"pressure", "sound_speed", "temperature"}
    tol = get_model(7).tolerance
    for name, (err, i, count) in report.items():
        print(f"ieos 7 {name}: worst rel err {err:.3g} over {count} rows")
        assert err <= tol, f"{name}: rel err {err:.3g} at {describe(rows, i)}"


@pytest.mark.parametrize("istrat", [0, 1])
def test_independent_formula(istrat):
    rng = np.random.default_rng(7)
    n = 400
    R = 10 ** rng.uniform(-1, 2, n)
    phi = rng.uniform(0, 2 * np.pi, n)
    z = rng.uniform(-1, 1, n) * 0.5 * R
    xyz = np.column_stack([R * np.cos(phi), R * np.sin(phi), z])
    par = dict(BASE, istrat=istrat, cs_min=0.0, mu=2.381)
    res = compute(7, np.full(n, 1e-10), xyz=xyz, params=par, units=DISC)
    cs2 = np.array([scalar_cs2(*xyz[i], **{k: v for k, v in par.items() if k not in ("cs_min", "mu")})
                    for i in range(n)])
    # istrat 1: cos near its zero (z -> -zq) is ill-conditioned in its argument, so allow 1e-12 there
    np.testing.assert_allclose(res["pressure"] / 1e-10, cs2, rtol=1e-13 if istrat == 0 else 1e-12)
    np.testing.assert_allclose(res["sound_speed"], np.sqrt(cs2), rtol=1e-13 if istrat == 0 else 1e-12)
    np.testing.assert_allclose(res["temperature"], DISC.unit_velocity ** 2 / 8.31446261815324e7 * 2.381 * cs2,
                               rtol=1e-13 if istrat == 0 else 1e-12)
    assert not res.flags


def test_istrat1_is_not_mirror_symmetric_but_istrat0_is():
    xyz = np.array([[3.0, 0.0, 0.2], [3.0, 0.0, -0.2], [3.0, 0.0, 5.0], [3.0, 0.0, -5.0]])
    r0 = compute(7, np.ones(4), xyz=xyz, params=dict(BASE, istrat=0), units=DISC)["pressure"]
    r1 = compute(7, np.ones(4), xyz=xyz, params=dict(BASE, istrat=1), units=DISC)["pressure"]
    assert r0[0] == r0[1] and r0[2] == r0[3]
    # far above the plane istrat=1 is the atmosphere; far below it keeps using cos^2 (Phantom's signed test)
    atm = BASE["polyk2"] * 9.0 ** (-BASE["qfacdisc2"])
    assert r1[2] == pytest.approx(atm, rel=1e-15)
    assert r1[3] != pytest.approx(atm, rel=1e-6)
    assert r1[0] != r1[1]


def test_cs_min_floor():
    xyz = np.array([[50.0, 0.0, 0.0], [0.5, 0.0, 0.0]])
    res = compute(7, np.ones(2), xyz=xyz, params=dict(BASE, polyk2=1e-5, istrat=0, cs_min=0.03), units=DISC)
    assert res["pressure"][0] == 0.03 * 0.03
    assert res["pressure"][1] > 0.03 * 0.03


def test_on_axis_inf_and_nan_are_flagged():
    # R = 0: Phantom gives inf, or NaN where 0/0 (istrat 0, z = 0) or cos(-inf) (istrat 1, z < 0) appears;
    # the cs_min floor does not remove the NaN (case(7) in the reference build)
    xyz = np.array([[0.0, 0.0, 0.3], [0.0, 0.0, 0.0], [0.0, 0.0, -0.3], [1.0, 0.0, 0.0]])
    r0 = compute(7, np.ones(4), xyz=xyz, params=dict(BASE, istrat=0, cs_min=0.03), units=DISC)
    assert np.isinf(r0["pressure"][0]) and np.isnan(r0["pressure"][1]) and np.isinf(r0["pressure"][2])
    r1 = compute(7, np.ones(4), xyz=xyz, params=dict(BASE, istrat=1, cs_min=0.03), units=DISC)
    assert np.isinf(r1["pressure"][0]) and np.isinf(r1["pressure"][1]) and np.isnan(r1["pressure"][2])
    for r in (r0, r1):
        assert r.flags == {FLAG_ON_AXIS: 3}
        assert np.isfinite(r["pressure"][3])


def test_parameters_from_header_and_defaults():
    hdr = {"RK2": 1.5 * 0.0025, "polyk2": 0.04, "qfacdisc": 0.5, "qfacdisc2": 0.25, "istrat": 1,
           "alpha_z": 2.0, "beta_z": 0.5, "z0": 0.2, "cs_min": 0.0}
    res = compute(7, np.ones(1), xyz=np.array([[2.0, 0.0, 0.1]]), header=hdr, units=DISC)
    p = res.params
    assert (p.istrat, p.alpha_z, p.beta_z, p.z0, p.polyk2, p.qfacdisc2) == (1, 2.0, 0.5, 0.2, 0.04, 0.25)
    assert p.polyk == pytest.approx(0.0025, rel=1e-15) and p.sources["istrat"] == "header"
    dflt = compute(7, np.ones(1), xyz=np.array([[2.0, 0.0, 0.1]]), params={"polyk": 0.0025}, units=DISC).params
    assert (dflt.istrat, dflt.alpha_z, dflt.beta_z, dflt.z0, dflt.qfacdisc, dflt.qfacdisc2, dflt.polyk2,
            dflt.cs_min, dflt.mu) == (0, 3.01, 0.42, 1.0, 0.75, 0.75, 0.0, 0.0, 2.381)


def test_nan_rho_does_not_matter_but_is_counted():
    # ieos 7 does not use rho for P/rho; pressure = ponrho*rho is NaN and the input is flagged
    res = compute(7, np.array([np.nan, 0.0]), xyz=np.array([[2.0, 0, 0], [2.0, 0, 0]]),
                  params=dict(BASE, istrat=0), units=DISC)
    assert np.isnan(res["pressure"][0]) and res["pressure"][1] == 0.0
    assert res["sound_speed"][0] == res["sound_speed"][1] > 0
    assert res.flags == {"non-finite input (rho or u)": 1, FLAG_RHO_ZERO: 1}  # rho = 0 counted, value kept
