"""Audit of the finished closed-form EOS modules and of the dump-level parameter logic against
Phantom's source (commit f68ddd7).  Expected values are derived here from Phantom's formulas and
its reading rules, never from the code under test."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from phantomeos_cli.eos.registry import get_model
from phantomeos_cli.io.dump import Dump
from phantomeos_cli.params import resolve
from phantomeos_cli.pipeline import density_from_h
from phantomeos_cli.units import Units


def _dump(columns: dict, header: dict, sinks: dict | None = None) -> Dump:
    n = len(next(iter(columns.values())))
    return Dump(path=Path("synthetic_00000"), format="phantom", header=header, units=Units(),
                columns=columns, index=np.arange(1, n + 1), sinks=sinks or {})


# -- .in option names: Phantom's match_inopt_in_db compares tags exactly (case-sensitive) ----------

def test_infile_option_names_are_case_sensitive_as_in_phantom():
    # Phantom: trim(db(n)%tag) == trim(adjustl(tag)); 'MU' is not 'mu', so gmw keeps 2.381
    p = resolve(get_model(1), header={"RK2": 1.5e-3}, infile={"MU": "0.6"})
    assert p.mu == 2.381 and p.sources["mu"] == "default"
    p = resolve(get_model(1), header={"RK2": 1.5e-3}, infile={"mu": "0.6"})
    assert p.mu == 0.6 and p.sources["mu"] == ".in"
    # barotropic: 'Gamma1' is not read by read_options_eos_barotropic ('gamma1')
    p = resolve(get_model(8), header={"RK2": 1.5e-3}, infile={"Gamma1": "1.2"})
    assert p.gamma1 == 1.4


# -- one-fluid dust: cons2prim's gasfrac = 1 - sum(dustfrac(1:ndustsmall)) --------------------------

def test_one_fluid_gas_density_uses_only_the_small_grains():
    n = 4
    h = np.full(n, 0.1, dtype=np.float32)
    eps = [np.full(n, 0.01), np.full(n, 0.02), np.full(n, 0.3)]  # two small grains, one large
    cols = {"h": h, "dustfrac": eps[0], "dustfrac_2": eps[1], "dustfrac_3": eps[2]}
    hdr = {"hfact": 1.2, "massoftype": np.array([1e-3] + [0.0] * 7), "ndustsmall": 2, "ndustlarge": 1,
           "file_identifier": "FT:Phantom:2026.0.1: (hydro+1dust)"}
    d = _dump(cols, hdr)
    x = 1.2 / float(np.float32(0.1))
    rho = 1e-3 * (x * x * x)
    expected = rho * (1.0 - ((0.0 + 0.01) + 0.02))
    got = density_from_h(d, np.ones(n, bool))
    assert np.array_equal(got, np.full(n, expected))


def test_one_fluid_dustfrac_summed_in_file_order_with_ten_or_more_species():
    n = 3
    # round-off depends on the order: (0.1 + 0.3) + 0.7 != (0.1 + 0.7) + 0.3 in double
    fr = [np.full(n, 0.0) for _ in range(11)]
    fr[0][:], fr[1][:], fr[9][:] = 0.1, 0.3, 0.7
    cols = {"h": np.full(n, 0.1, dtype=np.float32), "dustfrac": fr[0]}
    for i in range(1, 11):
        cols[f"dustfrac_{i + 1}"] = fr[i]
    hdr = {"hfact": 1.2, "massoftype": np.array([1e-3] + [0.0] * 7), "ndustsmall": 11, "ndustlarge": 0,
           "file_identifier": "FT:Phantom:2026.0.1: (hydro+1dust)"}
    total = np.zeros(n)
    for f in fr:  # gfortran's sum(dustfrac(1:ndustsmall)): species 1, 2, ..., 11 in turn
        total = total + f
    x = 1.2 / float(np.float32(0.1))
    expected = 1e-3 * (x * x * x) * (1.0 - total)
    assert np.array_equal(density_from_h(_dump(cols, hdr), np.ones(n, bool)), expected)


# -- branches the sample dumps do not exercise, checked against Phantom's formulas -----------------

from phantomeos_cli import compute  # noqa: E402

_DISC = Units.from_dist_mass_G1(1.496e13, 1.9891e33)
_RG = 8.31446261815324e7


def _tcoef(units):
    v = units.unit_velocity
    return v * v / _RG


def test_ieos6_isink2_from_header_measures_r_from_the_second_sink():
    sinks = np.array([[0.0, 0.0, 0.0, 1.0], [3.0, -1.0, 0.5, 0.2], [10.0, 0.0, 0.0, 0.1]])
    xyz = np.array([[4.0, -1.0, 0.5], [3.0, 1.0, 0.5], [0.0, 0.0, 1.0]])
    hdr = {"RK2": 1.5 * 2.5e-3, "qfacdisc": 0.25, "cs_min": 0.0, "isink": np.int32(2)}
    r = compute(6, np.ones(3), xyz=xyz, sinks=sinks, header=hdr, units=_DISC)
    polyk = (2.0 / 3.0) * hdr["RK2"]
    r2 = np.array([1.0, 4.0, 9.0 + 1.0 + 0.25])
    expected = polyk * r2 ** -0.25
    np.testing.assert_allclose(r["pressure"], expected, rtol=1e-15)
    np.testing.assert_allclose(r["temperature"], _tcoef(_DISC) * 2.381 * expected, rtol=1e-15)


def test_ieos13_three_sinks_one_massless():
    sinks = np.array([[0.0, 0.0, 0.0, 1.0], [2.0, 0.0, 0.0, 0.0], [0.0, 5.0, 0.0, 0.5]])
    xyz = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [30.0, 40.0, 0.0]])
    q = 0.5
    hdr = {"RK2": 1.5e-2, "qfacdisc": q, "cs_min": 0.0}
    r = compute(13, np.ones(3), xyz=xyz, sinks=sinks, header=hdr, units=_DISC)
    polyk = 1e-2
    expected = []
    for p in xyz:
        s = sum(m / np.linalg.norm(p - c[:3]) for c, m in zip(sinks, sinks[:, 3]))
        expected.append(polyk * s ** (2 * q) / 1.5 ** (2 * q))
    np.testing.assert_allclose(r["pressure"], expected, rtol=1e-14)


@pytest.mark.parametrize("ieos", [3, 6, 7, 13, 14])
def test_cs_min_floor_applies_to_disc_eos(ieos):
    sinks = np.array([[0.0, 0.0, 0.0, 1.0], [100.0, 0.0, 0.0, 1e-3]])
    xyz = np.array([[1e4, 0.0, 1.0]])  # far out: the profile falls below the floor
    hdr = {"RK2": 1.5e-4, "polyk2": 1e-6, "qfacdisc": 0.75, "qfacdisc2": 0.75, "cs_min": 0.05, "isink": 1}
    r = compute(ieos, np.ones(1), xyz=xyz, sinks=sinks, header=hdr, units=_DISC)
    assert r["pressure"][0] == 0.05 * 0.05
    assert r["sound_speed"][0] == np.sqrt(0.05 * 0.05)


@pytest.mark.parametrize("ieos,kw", [(1, {}), (2, {"u": np.array([1e-8])}), (4, {}), (11, {}),
                                     (21, {"temperature": np.array([-1.0])}), (22, {"u": np.array([1e-8])})])
def test_cs_min_floor_absent_elsewhere(ieos, kw):
    # cs_min is in every header, but only cases 3, 6, 7, 13 and 14 apply it
    model = get_model(ieos)
    assert "cs_min" not in model.param_names()
    hdr = {"RK2": 1.5e-8, "gamma": 5.0 / 3.0, "cs_min": 1.0}
    r = compute(ieos, np.ones(1), header=hdr, units=_DISC, **kw)
    assert r["sound_speed"][0] < 1.0


def test_ieos2_without_u_is_polytropic_with_header_polyk():
    rho = np.array([1e-3, 1.0, 7.5])
    hdr = {"RK2": 0.3, "gamma": 1.4}
    r = compute(2, rho, header=hdr, units=_DISC)
    ponrho = (2.0 / 3.0 * 0.3) * rho ** 0.4
    np.testing.assert_allclose(r["pressure"], ponrho * rho, rtol=1e-15)
    np.testing.assert_allclose(r["sound_speed"], np.sqrt(1.4 * ponrho), rtol=1e-15)


@pytest.mark.parametrize("istrat", [0, 1])
def test_ieos7_stratification_parameters_come_from_the_header(istrat):
    import math
    hdr = {"RK2": 1.5e-3, "polyk2": 4e-3, "qfacdisc": 0.3, "qfacdisc2": 0.6, "cs_min": 0.0,
           "istrat": np.int32(istrat), "alpha_z": 2.0, "beta_z": 1.2, "z0": 0.1}
    x, y, z = 3.0, 4.0, 0.2
    r = compute(7, np.ones(1), xyz=np.array([[x, y, z]]), header=hdr, units=_DISC)
    R2 = x * x + y * y
    mid, atm = 1e-3 * R2 ** -0.3, 4e-3 * R2 ** -0.6
    zq = 0.1 * R2 ** 0.6
    if istrat == 1:
        cs2 = atm + (mid - atm) * math.cos(math.pi / 2 * z / zq) ** 2 if z < zq else atm
    else:
        cs2 = (mid ** 4 + 0.5 * (1 + math.tanh((abs(z) - 2.0 * zq) / zq)) * atm ** 4) ** 0.25
    np.testing.assert_allclose(r["pressure"][0], cs2, rtol=1e-14)


def test_ieos9_parameters_from_the_in_file_other_units():
    units = Units.from_dist_mass_G1(1.2e6, 2.0e33)
    infile = {"rhocrit0pwp": "1.0E+12", "rhocrit1pwp": "4.0E+14", "rhocrit2pwp": "9.0E+14",
              "gamma0pwp": "1.4", "gamma1pwp": "3.0", "gamma2pwp": "2.9", "gamma3pwp": "2.8",
              "p1pwp": "1.0E+34", "mu": "0.6"}
    ud, up = units.unit_density, units.unit_pressure
    rc = [1e12 / ud, 4e14 / ud, 9e14 / ud]
    p1 = 1e34 / up
    k1 = p1 / rc[1] ** 3.0
    k2 = p1 / rc[1] ** 2.9
    k3 = k2 * rc[2] ** 2.9 / rc[2] ** 2.8
    k0 = k1 / rc[0] ** (1.4 - 3.0)
    rho = np.array([0.5 * rc[0], 2 * rc[0], 0.5 * (rc[1] + rc[2]), 3 * rc[2]])
    k = np.array([k0, k1, k2, k3])
    g = np.array([1.4, 3.0, 2.9, 2.8])
    ponrho = k * rho ** (g - 1.0)
    r = compute(9, rho, infile=infile, units=units)
    np.testing.assert_allclose(r["pressure"], ponrho * rho, rtol=1e-13)
    np.testing.assert_allclose(r["sound_speed"], np.sqrt(g * ponrho), rtol=1e-13)
    np.testing.assert_allclose(r["temperature"], _tcoef(units) * 0.6 * ponrho, rtol=1e-13)


def test_ieos8_parameters_from_the_in_file_and_header():
    units = Units.from_dist_mass_G1(1e16, 1.9891e33)
    infile = {"drhocrit": "0.2", "rhocrit0": "2.0E-18", "rhocrit1": "1.0E-13", "rhocrit2": "1.0E-11",
              "rhocrit3": "1.0E-05", "rhocrit4": "1.0E-02", "gamma1": "1.3", "gamma2": "1.2",
              "gamma3": "1.5", "gamma4": "1.05", "mu": "2.3"}
    polyk, polyk2 = 0.04, 0.9
    hdr = {"RK2": 1.5 * polyk, "polyk2": polyk2}
    ud = units.unit_density
    rc0, rc1, rc2, rc3, rc4 = (c / ud for c in (2e-18, 1e-13, 1e-11, 1e-5, 1e-2))
    rcT = rc0 * (1 - 0.2)
    fac2 = polyk * (rc2 / rc1) ** 0.3
    fac3 = fac2 * (rc3 / rc2) ** 0.2
    fac4 = fac3 * (rc4 / rc3) ** 0.5
    slope = (np.log10(polyk) - np.log10(polyk2)) / (np.log10(rcT) - np.log10(rc0))
    rho = np.array([0.5 * rcT, 0.5 * (rcT + rc0), 2 * rc0, 2 * rc1, 2 * rc2, 2 * rc3, 2 * rc4])
    ponrho = np.array([polyk2,
                       10 ** (np.log10(polyk2) + slope * (np.log10(rcT) - np.log10(rho[1]))),
                       polyk, polyk * 2 ** 0.3, fac2 * 2 ** 0.2, fac3 * 2 ** 0.5, fac4 * 2 ** 0.05])
    g = np.array([1, 1, 1, 1.3, 1.2, 1.5, 1.05])
    r = compute(8, rho, header=hdr, infile=infile, units=units)
    np.testing.assert_allclose(r["pressure"], ponrho * rho, rtol=1e-13)
    np.testing.assert_allclose(r["sound_speed"], np.sqrt(g * ponrho), rtol=1e-13)
    np.testing.assert_allclose(r["temperature"], _tcoef(units) * 2.3 * ponrho, rtol=1e-13)


def test_ieos22_uion_from_header_gamma_other_units():
    units = Units.from_dist_mass_G1(3.086e18, 1.9891e33)  # pc, solar mass
    kb_on_mh = 1.38066e-16 / 1.67262158e-24
    v2 = units.unit_velocity * units.unit_velocity
    gamma = 1.4
    uion = (kb_on_mh * 1e4 / (0.5 * (gamma - 1.0))) / v2
    polykion = (kb_on_mh * 1e4 / 0.5) / v2
    u = np.array([uion, 0.5 * uion, 2.0 * uion])
    r = compute(22, np.ones(3), u=u, header={"gamma": gamma}, infile={"mu": "1.3"}, units=units)
    np.testing.assert_allclose(r["pressure"][0], polykion, rtol=1e-15)
    assert r["temperature"][0] == 1e4
    neutral = (gamma - 1.0) * u[1:]
    np.testing.assert_allclose(r["pressure"][1:], neutral, rtol=1e-15)
    np.testing.assert_allclose(r["temperature"][1:], _tcoef(units) * 1.3 * neutral, rtol=1e-15)
    np.testing.assert_allclose(r["sound_speed"][1:], np.sqrt(gamma * neutral), rtol=1e-15)


def test_pipeline_ieos13_without_sinks_gives_phantoms_floor():
    # Phantom's case(13) with nptmass = 0: polyk*0**(2q)/0**(2q) = 0/0 = NaN, then gfortran's
    # max(NaN, cs_min**2) returns cs_min**2 (eos13 rows with nptmass = 0)
    from phantomeos_cli.pipeline import recompute_dump

    n = 3
    cols = {"h": np.full(n, 0.2, dtype=np.float32), "x": np.array([1.0, 2.0, 3.0]), "y": np.zeros(n),
            "z": np.zeros(n)}
    hdr = {"hfact": 1.2, "massoftype": np.array([1e-6] + [0.0] * 7), "ieos": np.int32(13),
           "RK2": 1.5e-2, "qfacdisc": 0.5, "cs_min": 0.03}
    res = recompute_dump(_dump(cols, hdr), infile=False, compare_stored=False)
    assert np.all(res.result["sound_speed"] == np.sqrt(0.03 * 0.03))
    assert res.result.flags  # counted, not silent
