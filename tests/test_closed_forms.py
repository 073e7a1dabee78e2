"""Closed-form EOS (ieos 1-6, 11, 13, 14) against formulas written out here, and their hard cases."""
import math

import numpy as np
import pytest

import phantomeos_cli as pe
from phantomeos_cli.constants import Rg
from phantomeos_cli.eos.registry import unsupported_ieos
from phantomeos_cli.errors import MissingInputError, ParameterError, StrictModeError, UnsupportedEOSError

AU, MSUN = 1.496e13, 1.9891e33
UNITS = {"udist": AU, "umass": MSUN, "utime": math.sqrt(AU ** 3 / (6.672041e-8 * MSUN))}
UV = UNITS["udist"] / UNITS["utime"]
TCOEF = UV * UV / Rg  # T = TCOEF mu P/rho
rng = np.random.default_rng(1)


def test_isothermal_formula():
    rho = 10 ** rng.uniform(-12, 2, 50)
    r = pe.compute(1, rho, params={"polyk": 2.5e-3, "mu": 2.0}, units=UNITS)
    np.testing.assert_allclose(r["pressure"], 2.5e-3 * rho, rtol=1e-15)
    np.testing.assert_allclose(r["sound_speed"], 0.05, rtol=1e-15)
    np.testing.assert_allclose(r["temperature"], TCOEF * 2.0 * 2.5e-3, rtol=1e-15)


@pytest.mark.parametrize("gamma", [5 / 3, 1.4, 1.0002])
def test_ideal_gas_with_u(gamma):
    rho = 10 ** rng.uniform(-5, 2, 50)
    u = 10 ** rng.uniform(-3, 3, 50)
    r = pe.compute(2, rho, u=u, params={"gamma": gamma, "mu": 0.6}, units=UNITS)
    P = (gamma - 1) * rho * u
    np.testing.assert_allclose(r["pressure"], P, rtol=1e-14)
    np.testing.assert_allclose(r["sound_speed"], np.sqrt(gamma * P / rho), rtol=1e-14)
    np.testing.assert_allclose(r["temperature"], TCOEF * 0.6 * P / rho, rtol=1e-14)


def test_ideal_gas_gamma_near_one_uses_two_thirds_u():
    """Phantom: gamma <= 1.0001 means 'isothermal gamma', P/rho = 2/3 u (not (gamma-1) u)."""
    r = pe.compute(2, [1.0, 1.0], u=[3.0, 3.0], params={"gamma": np.array([1.00005, 1.0002])})
    assert r["pressure"][0] == pytest.approx(2.0)
    assert r["pressure"][1] == pytest.approx(0.0002 * 3.0)


def test_ideal_gas_polytrope_without_u():
    rho = 10 ** rng.uniform(-5, 2, 20)
    r = pe.compute(2, rho, params={"gamma": 5 / 3, "polyk": 0.3})
    np.testing.assert_allclose(r["pressure"], 0.3 * rho ** (5 / 3), rtol=1e-14)


def test_ideal_gas_negative_u_is_nan_and_counted():
    r = pe.compute(2, np.ones(4), u=[1.0, -1.0, -0.0, -1e-300], params={"gamma": 1.4})
    assert np.isnan(r["pressure"][[1, 3]]).all()
    assert r["pressure"][2] == 0.0  # -0.0 passes, as in Phantom
    assert sum(r.flags.values()) == 2
    with pytest.raises(StrictModeError, match="utherm < 0"):
        pe.compute(2, np.ones(2), u=[1.0, -1.0], params={"gamma": 1.4}, strict=True)


def test_ideal_gas_zero_gamma_is_fatal_case():
    r = pe.compute(2, [1.0], u=[1.0], params={"gamma": 0.0})
    assert np.isnan(r["pressure"][0]) and r.n_flagged == 1


def test_ideal_gas_needs_gamma():
    with pytest.raises(ParameterError, match="gamma"):
        pe.compute(2, [1.0], u=[1.0])


def _r2(xyz, c=(0, 0, 0)):
    d = xyz - np.asarray(c)
    return (d ** 2).sum(axis=1)


def test_locally_isothermal_formula_and_floor():
    xyz = rng.normal(size=(100, 3)) * 10
    r = pe.compute(3, np.ones(100), xyz=xyz, params={"polyk": 1e-3, "qfacdisc": 0.25, "cs_min": 0.0})
    np.testing.assert_allclose(r["pressure"], 1e-3 * _r2(xyz) ** -0.25, rtol=1e-14)
    floor = 0.02
    r = pe.compute(3, np.ones(100), xyz=xyz, params={"polyk": 1e-3, "qfacdisc": 0.25, "cs_min": floor})
    np.testing.assert_allclose(r["pressure"], np.maximum(1e-3 * _r2(xyz) ** -0.25, floor ** 2), rtol=1e-14)


def test_locally_isothermal_origin_is_inf_as_phantom():
    r = pe.compute(3, [1.0, 1.0], xyz=[[0, 0, 0], [-0.0, 0, 0]], params={"polyk": 1e-3, "qfacdisc": 0.25,
                                                                       "cs_min": 0.1})
    assert np.isinf(r["pressure"]).all()  # the floor does not remove it
    assert r.n_flagged == 2


def test_locally_isothermal_needs_positions():
    with pytest.raises(MissingInputError, match="xyz"):
        pe.compute(3, [1.0], params={"polyk": 1e-3})


def test_sink_centred_disc():
    sinks = np.array([[1.0, 2.0, 0.0, 1.0], [-5.0, 0.0, 0.0, 0.5]])
    xyz = rng.normal(size=(50, 3)) * 5
    for isink, c in ((0, sinks[0, :3]), (1, sinks[0, :3]), (2, sinks[1, :3])):
        r = pe.compute(6, np.ones(50), xyz=xyz, sinks=sinks, params={"polyk": 1e-3, "qfacdisc": 0.5,
                                                                     "isink": isink})
        np.testing.assert_allclose(r["pressure"], 1e-3 / _r2(xyz, c) ** 0.5, rtol=1e-14)


def test_sink_centred_disc_bad_isink_and_particle_on_sink():
    sinks = np.array([[1.0, 2.0, 0.0, 1.0]])
    with pytest.raises(ParameterError, match="isink=3"):
        pe.compute(6, [1.0], xyz=[[0, 0, 0]], sinks=sinks, params={"polyk": 1e-3, "isink": 3})
    r = pe.compute(6, [1.0], xyz=[[1.0, 2.0, 0.0]], sinks=sinks, params={"polyk": 1e-3})
    assert np.isinf(r["pressure"][0]) and r.n_flagged == 1
    with pytest.raises(MissingInputError):
        pe.compute(6, [1.0], xyz=[[0, 0, 0]], params={"polyk": 1e-3})


def _farris(xyz, sinks, q):
    mr = sum(m / np.sqrt(_r2(xyz, s)) for *s, m in sinks)
    return (mr / sinks[:, 3].sum()) ** (2 * q)


def test_farris_binary_and_nsinks():
    sinks = np.array([[-1 / 3, 0, 0, 1.0], [2 / 3, 0, 0, 0.5], [20.0, 0, 0, 0.1]])
    xyz = rng.normal(size=(80, 3)) * 4
    r14 = pe.compute(14, np.ones(80), xyz=xyz, sinks=sinks, params={"polyk": 2e-3, "qfacdisc": 0.375})
    np.testing.assert_allclose(r14["pressure"], 2e-3 * _farris(xyz, sinks[:2], 0.375), rtol=1e-13)
    r13 = pe.compute(13, np.ones(80), xyz=xyz, sinks=sinks, params={"polyk": 2e-3, "qfacdisc": 0.375})
    np.testing.assert_allclose(r13["pressure"], 2e-3 * _farris(xyz, sinks, 0.375), rtol=1e-13)
    # two sinks: 13 and 14 agree
    r13b = pe.compute(13, np.ones(80), xyz=xyz, sinks=sinks[:2], params={"polyk": 2e-3, "qfacdisc": 0.375})
    np.testing.assert_allclose(r13b["pressure"], r14["pressure"], rtol=1e-15)


def test_farris_on_sink_and_no_sinks():
    sinks = np.array([[0.0, 0, 0, 1.0], [1.0, 0, 0, 0.5]])
    r = pe.compute(14, [1.0, 1.0], xyz=[[1.0, 0, 0], [3, 0, 0]], sinks=sinks, params={"polyk": 1e-3})
    assert np.isinf(r["pressure"][0]) and np.isfinite(r["pressure"][1]) and r.n_flagged == 1
    # ieos 13 with zero sinks: Phantom's 0/0 passes through gfortran's max(nan, cs_min^2) = cs_min^2
    r = pe.compute(13, [2.0], xyz=[[1.0, 0, 0]], sinks=np.zeros((0, 4)), params={"polyk": 1e-3, "cs_min": 0.1})
    assert r["pressure"][0] == pytest.approx(2.0 * 0.01)
    with pytest.raises(MissingInputError):
        pe.compute(14, [1.0], xyz=[[1.0, 0, 0]], sinks=np.zeros((0, 4)), params={"polyk": 1e-3})


def test_gr_isothermal_and_zero_pressure():
    r = pe.compute(4, [1.0, 2.0], params={"polyk": 0.5, "gamma": 5 / 3})
    np.testing.assert_allclose(r["pressure"], [(2 / 3) * 0.5, 2 * (2 / 3) * 0.5], rtol=1e-15)
    np.testing.assert_allclose(r["sound_speed"], math.sqrt((2 / 3) * 0.5 / 1.5), rtol=1e-15)
    r = pe.compute(11, [1.0, 2.0], params={"polyk": 0.25})
    assert (r["pressure"] == 0).all() and (r["temperature"] == 0).all()
    np.testing.assert_allclose(r["sound_speed"], 0.5)


def test_nan_input_gives_nan_and_is_counted():
    r = pe.compute(2, [np.nan, 1.0], u=[1.0, np.nan], params={"gamma": 1.4})
    assert np.isnan(r["pressure"]).all()
    assert r.flags["non-finite input (rho or u)"] == 2


def test_quantities_subset_and_unknown():
    r = pe.compute(1, [1.0], params={"polyk": 1.0}, quantities=["temperature"])
    assert list(r) == ["temperature"]
    with pytest.raises(UnsupportedEOSError, match="does not yield gamma"):
        pe.compute(1, [1.0], params={"polyk": 1.0}, quantities=["gamma"])
    with pytest.raises(UnsupportedEOSError, match="not a supported"):
        pe.compute(unsupported_ieos(), [1.0])


def test_parameter_of_another_ieos_is_ignored_and_listed_or_refused_with_strict():
    r = pe.compute(1, [1.0], params={"polyk": 1.0, "qfacdisc": 0.2})
    assert r.params.ignored == ["qfacdisc"] and "qfacdisc" not in r.params.values
    assert any("qfacdisc" in w and "ignored" in w for w in r.warnings)
    with pytest.raises(ParameterError, match="qfacdisc"):
        pe.compute(1, [1.0], params={"polyk": 1.0, "qfacdisc": 0.2}, strict=True)


def test_farris_binary_with_one_sink_warns_and_uses_zero_mass_second_sink():
    sinks = np.array([[1.0, 0, 0, 1.0]])
    xyz = np.array([[3.0, 0, 0], [0, 2.0, 0]])
    r = pe.compute(14, np.ones(2), xyz=xyz, sinks=sinks, params={"polyk": 1e-3, "qfacdisc": 0.5})
    np.testing.assert_allclose(r["pressure"], 1e-3 / np.sqrt(_r2(xyz, sinks[0, :3])), rtol=1e-14)
    assert any("one sink" in w for w in r.warnings)
