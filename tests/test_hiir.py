"""ieos 21/22 (HII region two-temperature EOS): Phantom's reference numbers, init constants, and the
ionisation switch evaluated independently here."""
import numpy as np
import pytest
from phantom_reference import compare, config_units, describe, fatal_rows, have_reference, load, run_reference

from phantomeos_cli import compute
from phantomeos_cli.eos import get_model
from phantomeos_cli.eos.hiir import FLAG_GAMMA_UNSET, FLAG_POLYK_NEGATIVE, FLAG_U_NEGATIVE, hiir_constants
from phantomeos_cli.errors import MissingInputError
from phantomeos_cli.units import Units

# -- independent constants (cgs, Phantom's physcon values typed in again) --------------------------
KBOLTZ, MPROTON, RG, GG = 1.38066e-16, 1.67262158e-24, 8.31446261815324e7, 6.672041e-8
AU, MSUN = 1.496e13, 1.9891e33
DISC = Units.from_dist_mass_G1(AU, MSUN)
EPS = 2.220446049250313e-16


def _v2(units):
    return (units.udist / units.utime) ** 2


def polykion_indep(units):
    return KBOLTZ / MPROTON * 1e4 / 0.5 / _v2(units)


def uion_indep(gamma, units):
    if gamma > 1:
        return KBOLTZ / MPROTON * 1e4 / (0.5 * (gamma - 1)) / _v2(units)
    return 1.5 * polykion_indep(units)


def tcoef_indep(units):
    return _v2(units) / RG


# -- (a) against Phantom --------------------------------------------------------------------------
def _uion_for_config(meta, config):
    """uIon comes from the module gamma at init (not gamma_local): pin it from the config's gamma."""
    nl = meta["configs"][config]["namelist_parameters_set_before_init_eos"]
    gamma = nl.get("gamma", 5.0 / 3.0)
    return {"uIon": uion_indep(gamma, config_units(meta, config))}


@pytest.mark.parametrize("ieos", [21, 22])
def test_matches_phantom(ieos):
    if not have_reference(ieos):
        pytest.skip("no Phantom reference grid: neither ../shared/reference nor the in-repo tests/data/reference "
                    "(made by tests/data/make_reference_subset.py) is present")
    if ieos == 21:
        rows, ours = run_reference(21)
    else:  # mode 2 (no u) crashes Phantom; tested separately below
        rows, ours = run_reference(22, modes=(0, 1, 3), extra_params=_uion_for_config)
    report = compare(rows, ours)
    assert set(report) == {"pressure", "sound_speed", "temperature"}
    tol = get_model(ieos).tolerance
    for name, (err, i, count) in report.items():
        print(f"ieos {ieos} {name}: worst rel err {err:.3g} over {count} rows")
        assert err <= tol, f"ieos {ieos} {name}: rel err {err:.3g} at {describe(rows, i)}"


@pytest.mark.parametrize("ieos", [21, 22])
def test_init_constants_match_phantom(ieos):
    """uIon, polykion, csion, Tcold as Phantom's init_eos left them (the JSON's post-init header)."""
    if not have_reference(ieos):
        pytest.skip("no Phantom reference grid: neither ../shared/reference nor the in-repo tests/data/reference "
                    "(made by tests/data/make_reference_subset.py) is present")
    _rows, meta = load(ieos)
    for config, cfg in meta["configs"].items():
        nl = cfg["namelist_parameters_set_before_init_eos"]
        hdr = cfg["driver_header_after_init_eos"]
        ours = hiir_constants(nl.get("gamma", 5.0 / 3.0), nl.get("polyk", 0.0), nl.get("gmw", 2.381),
                              config_units(meta, config))
        for name in ("uIon", "polykion", "csion", "Tcold"):
            assert ours[name] == pytest.approx(hdr[name], rel=1e-15, abs=0), (config, name)


def test_phantom_fatal_and_crash_rows():
    if not have_reference(22):
        pytest.skip("no Phantom reference grid: neither ../shared/reference nor the in-repo tests/data/reference "
                    "(made by tests/data/make_reference_subset.py) is present")
    rows, ours = run_reference(22, modes=(0, 1, 3), extra_params=_uion_for_config)
    fatal = fatal_rows(rows)
    assert np.all(np.isnan(ours["pressure"][fatal]))
    crash = np.char.startswith(np.array(rows["status"]).astype(str), "crash")
    assert np.all(np.array(rows["mode"])[crash] == 2)
    if crash.any():
        with pytest.raises(MissingInputError):
            run_reference(22, modes=(2,))


# -- (b) without ../shared ------------------------------------------------------------------------
def test_init_constants_independent():
    c = hiir_constants(5.0 / 3.0, 0.01, 2.381, DISC)
    assert c["polykion"] == pytest.approx(polykion_indep(DISC), rel=2e-16)
    assert c["csion"] == pytest.approx(np.sqrt(polykion_indep(DISC)), rel=2e-16)
    assert c["uIon"] == pytest.approx(uion_indep(5.0 / 3.0, DISC), rel=4e-16)
    assert c["Tcold"] == pytest.approx(0.01 * 2.381 * tcoef_indep(DISC), rel=4e-16)
    # physics: ionised isothermal sound speed sqrt(k 1e4 K/(0.5 m_H)) = 12.85 km/s, uIon = 1.5 csion^2
    assert c["csion"] * DISC.unit_velocity == pytest.approx(1.28487e6, rel=1e-5)
    assert c["uIon"] == pytest.approx(1.5 * c["polykion"], rel=1e-15)
    assert hiir_constants(1.0, 0.01, 2.381, DISC)["uIon"] == 1.5 * c["polykion"]
    assert hiir_constants(1.4, 0.01, 2.381, DISC)["uIon"] == pytest.approx(2.5 * c["polykion"], rel=1e-15)


def test_21_switch_exactly_at_1e4_only():
    polyk, mu = 4.5e-5, 2.381
    t_in = np.array([1e4, np.nextafter(1e4, 0), np.nextafter(1e4, np.inf), 1e4 + 1e-8, 9999.0, -1.0, 0.0,
                     np.nan, 1e6])
    res = compute(21, np.ones(t_in.size), temperature=t_in, params={"polyk": polyk, "mu": mu}, units=DISC)
    pki = polykion_indep(DISC)
    tneutral = tcoef_indep(DISC) * mu * polyk
    assert res["pressure"][0] == pytest.approx(pki, rel=2e-16)
    assert res["temperature"][0] == 1e4
    assert res["sound_speed"][0] == pytest.approx(np.sqrt(pki), rel=2e-16)
    assert np.all(res["pressure"][1:] == polyk)
    assert np.allclose(res["temperature"][1:], tneutral, rtol=1e-15, atol=0)
    assert np.all(res["sound_speed"][1:] == np.sqrt(polyk))
    assert not res.flags


def test_21_per_particle_mu_and_density_scaling():
    rho = np.array([1e-10, 1.0, 1e10])
    res = compute(21, rho, temperature=-1.0, params={"polyk": 1e-3, "mu": np.array([0.5, 1.0, 2.0])},
                  units=DISC)
    assert np.allclose(res["pressure"], 1e-3 * rho, rtol=1e-15)
    assert np.allclose(res["temperature"], tcoef_indep(DISC) * np.array([0.5, 1.0, 2.0]) * 1e-3, rtol=1e-15)


def test_21_without_temperature_is_a_clear_error():
    with pytest.raises(MissingInputError, match="temperature"):
        compute(21, np.ones(3), params={"polyk": 1e-3}, units=DISC)


def test_21_negative_polyk_gives_flagged_nan_cs():
    res = compute(21, np.ones(2), temperature=np.array([1e4, 50.0]), params={"polyk": -1.0}, units=DISC)
    assert np.isfinite(res["sound_speed"][0]) and np.isnan(res["sound_speed"][1])
    assert res.flags == {FLAG_POLYK_NEGATIVE: 1}


def _ulps(x, k):
    out = x
    for _ in range(abs(k)):
        out = np.nextafter(out, np.inf if k > 0 else -np.inf)
    return out


@pytest.mark.parametrize("gamma", [5.0 / 3.0, 1.4, 1.0])
def test_22_switch_absolute_epsilon(gamma):
    uion = uion_indep(gamma, DISC)
    ks = np.arange(-6, 7)
    u = np.array([_ulps(uion, int(k)) for k in ks])
    res = compute(22, np.ones(u.size), u=u, params={"gamma": gamma, "mu": 2.381}, units=DISC)
    ionised = np.abs(u - uion) < EPS  # exact differences (Sterbenz), absolute tolerance
    assert ionised[ks == 0] and ionised.sum() >= 3 and not ionised.all()
    pki = polykion_indep(DISC)
    tc = tcoef_indep(DISC)
    assert np.all(res["temperature"][ionised] == 1e4)
    assert np.allclose(res["pressure"][ionised], pki, rtol=2e-16)
    assert np.allclose(res["sound_speed"][ionised], np.sqrt(pki), rtol=2e-16)
    g_eff = (gamma - 1) if gamma > 1.0001 else 2.0 / 3.0
    neutral = ~ionised
    assert np.allclose(res["pressure"][neutral], g_eff * u[neutral], rtol=2e-16, atol=0)
    assert np.allclose(res["sound_speed"][neutral], np.sqrt(gamma * g_eff * u[neutral]), rtol=2e-16, atol=0)
    assert np.allclose(res["temperature"][neutral], tc * 2.381 * g_eff * u[neutral], rtol=4e-16, atol=0)
    # the discontinuity Phantom has: P/rho continuous across the switch, T jumps from 1e4 to ~4.7e4
    first_neutral = np.flatnonzero(neutral & (ks > 0))[0]
    assert res["pressure"][first_neutral] == pytest.approx(pki, rel=1e-14)
    assert res["temperature"][first_neutral] == pytest.approx(tc * 2.381 * pki, rel=1e-14)
    assert res["temperature"][first_neutral] > 4.7e4
    assert not res.flags


def test_22_negative_u_and_zero_gamma_are_flagged_nan():
    uion = uion_indep(5.0 / 3.0, DISC)
    u = np.array([-1.0, -1e-300, -0.0, 0.0, uion, uion, 0.5])
    gamma = np.array([5 / 3, 5 / 3, 5 / 3, 5 / 3, 5 / 3, 0.0, 1e-320])
    res = compute(22, np.ones(u.size), u=u, params={"gamma": gamma, "uIon": uion}, units=DISC)
    nan = np.isnan(res["pressure"])
    assert nan.tolist() == [True, True, False, False, False, True, True]
    assert np.all(np.isnan(res["sound_speed"][nan])) and np.all(np.isnan(res["temperature"][nan]))
    assert res["pressure"][2] == 0.0 and res["temperature"][3] == 0.0
    assert res["temperature"][4] == 1e4
    assert res.flags == {FLAG_U_NEGATIVE: 2, FLAG_GAMMA_UNSET: 2}


def test_22_gamma_local_keeps_pinned_uion():
    """uIon stays the module value when gamma_local differs (pinned via the uIon parameter)."""
    uion = uion_indep(5.0 / 3.0, DISC)
    res = compute(22, np.ones(2), u=np.array([uion, uion]), params={"gamma": np.array([5 / 3, 1.4]),
                                                                   "uIon": uion}, units=DISC)
    assert np.all(res["temperature"] == 1e4)


def test_22_without_u_is_a_clear_error_and_nan_u_is_flagged():
    with pytest.raises(MissingInputError, match="u"):
        compute(22, np.ones(2), params={"gamma": 5 / 3}, units=DISC)
    res = compute(22, np.ones(2), u=np.array([np.nan, 1.0]), params={"gamma": 5 / 3}, units=DISC)
    assert np.isnan(res["pressure"][0]) and np.isfinite(res["pressure"][1])
    assert sum(res.flags.values()) == 1


def test_22_parameters_from_header_and_infile():
    res = compute(22, np.ones(1), u=np.ones(1), header={"gamma": 1.4}, infile={"mu": "1.3"}, units=DISC)
    assert res.params.sources["gamma"] == "header" and res.params.sources["mu"] == ".in"
    assert res["temperature"][0] == pytest.approx(tcoef_indep(DISC) * 1.3 * 0.4, rel=4e-16)


def test_hii_stored_T_switch_reproduces_the_analysis_path():
    """Default: the stored T marks ionised particles (as in the run); hii_stored_T=0: all neutral
    (T = -1 as Phantom's analysis wrappers pass), whatever temperature is given."""
    from phantomeos_cli import compute

    T = np.array([1e4, 20.0, 1e4])
    run = compute(21, np.ones(3), temperature=T, params={"polyk": 1e-4, "mu": 2.381})
    ana = compute(21, np.ones(3), temperature=T, params={"polyk": 1e-4, "mu": 2.381, "hii_stored_T": 0})
    assert run["temperature"][0] == 1e4 and run["pressure"][0] != run["pressure"][1]
    np.testing.assert_array_equal(ana["pressure"], np.full(3, 1e-4))
    ana2 = compute(21, np.ones(3), params={"polyk": 1e-4, "hii_stored_T": 0})  # no temperature needed
    np.testing.assert_array_equal(ana2["pressure"], ana["pressure"])
    assert any("2 particle(s) have stored T = 1e4 K" in w for w in ana.warnings) and not run.warnings
