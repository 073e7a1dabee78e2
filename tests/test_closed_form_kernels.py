"""The fused compiled kernels of the closed-form EOS (ieos 1-9, 11, 13, 14, 21-23, 25) against their numpy
oracle (tests/oracles/closed_forms.py, and tests/oracles/zerotemp.py for ieos 25), bit for bit.

Every case goes through the whole front door twice: the registered model (the kernel) and the oracle
in its place, both through :func:`phantomeos_cli.api.evaluate`, so pressure, sound speed, temperature,
gamma, the density (formed from h), every flag and every warning are compared.  Inputs mix random
values with the hard ones: rho = 0, -0, < 0, tiny, huge, inf, NaN; thresholds exactly and one ulp
either side; r = 0 on the centre and on sinks; negative and NaN u; ionisation marks; per-particle mu
and gamma.  Density is given (compute()) or formed from float32/float64 h with and without itype
(two types), as the pipeline hands it over; N = 0 and 1 too.  Then threads: 1 and 2 threads give
identical bits on 300 000 particles.  Last, the choice of libm over numpy's vectorised functions:
the kernels reproduce Phantom's reference tables exactly.
"""
from __future__ import annotations

import dataclasses
import platform

import numpy as np
import pytest
from kernel_warmup import VARIANT_IEOS
from oracles import closed_forms as oracle
from oracles import model_replaced
from oracles.zerotemp import zerotemp_cgs_numpy
from phantom_reference import OUTPUT_COLUMNS, have_reference, run_reference

from phantomeos_cli import compute
from phantomeos_cli.api import evaluate, normalise_quantities
from phantomeos_cli.eos import get_model
from phantomeos_cli.eos import zerotemp as zt
from phantomeos_cli.eos.barotropic import barotropic_setup
from phantomeos_cli.eos.hiir import EPSILON, TION, uion_from
from phantomeos_cli.eos.piecewise import piecewise_setup
from phantomeos_cli.eos.registry import EOSState
from phantomeos_cli.errors import ParameterError
from phantomeos_cli.params import resolve
from phantomeos_cli.units import Units

#: the hard inputs overflow on purpose (in the oracle's numpy too)
pytestmark = pytest.mark.filterwarnings("ignore::RuntimeWarning")

DISC = Units.from_dist_mass_G1(1.496e13, 1.9891e33)
CLOUD = Units.from_dist_mass_G1(1e16, 1.9891e33)
NS = Units.from_dist_mass_G1(1e6, 1.9891e33)
IMPACT = Units.from_dist_mass_G1(6.371315e8, 5.979e27)
STAR = Units.from_dist_mass_G1(6.9595e10, 1.9891e33)

CLOSED_FORMS = (1, 2, 3, 4, 5, 6, 7, 8, 9, 11, 13, 14, 21, 22, 23, 25)
HARD_RHO = [0.0, -0.0, -1.0, 5e-324, 1e-300, 1e300, np.inf, -np.inf, np.nan]
SINKS3 = np.array([[-1 / 3, 0.0, 0.0, 1.0], [2 / 3, 0.0, 0.0, 0.5], [5.0, 1.0, 0.0, 0.0]])


def zerotemp_oracle(state, p):
    """ieos 25 in numpy (tests/oracles/zerotemp.py, with the oracle's pow/log) and the model's code-unit tail."""
    units = state.units
    rho = state.rho
    mu_e = zt.mu_e_from([p[s[0]] for s in zt.SPECIES])
    pres_cgs, cs_cgs = zerotemp_cgs_numpy(rho * units.unit_density, mu_e, oracle.M.pow, oracle.M.log)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        ponrho = (pres_cgs / units.unit_pressure) / rho
        out = {"ponrho": ponrho, "sound_speed": cs_cgs / units.unit_velocity, "temperature": np.zeros(rho.shape[0])}
    out["flags"] = {zt.FLAG_RHO_ZERO: rho == 0.0, zt.FLAG_RHO_NEGATIVE: rho < 0.0,
                    zt.FLAG_OVERFLOW: np.isinf(pres_cgs) & (rho > 0.0),
                    zt.FLAG_P_NEGATIVE: (rho > 0.0) & ~np.isinf(pres_cgs) & (ponrho * rho < 0.0)}
    out["mu_e"] = mu_e
    return out


ORACLES = {**oracle.ORACLES, 25: zerotemp_oracle}


# --------------------------------------------------------------------------- inputs per ieos ----------
def _ulps(values):
    """Each value and its neighbours one ulp down and up."""
    v = np.asarray(values, dtype=float)
    return np.concatenate([v, np.nextafter(v, -np.inf), np.nextafter(v, np.inf)])


def _put(arr, specials, rng):
    """``arr`` with ``specials`` written at random distinct positions (rows for 2-D arrays)."""
    arr = np.array(arr, dtype=float)
    specials = np.asarray(specials, dtype=float)
    k = min(len(specials), arr.shape[0])
    arr[rng.permutation(arr.shape[0])[:k]] = specials[:k]
    return arr


def _positions(n, rng, scale, sinks=None):
    special = [[0.0, 0.0, 0.0], [-0.0, 0.0, 0.0], [0.0, 0.0, 0.3], [0.0, 0.0, -0.3], [1.0, 2.0, 0.0],
               [np.nan, 0.0, 0.0], [np.inf, 0.0, 0.0], [1e-160, 0.0, 0.0], [1e160, 1e160, 0.0]]
    if sinks is not None:
        special += [list(s[:3]) for s in sinks]
    return _put(rng.normal(size=(n, 3)) * scale, special, rng)


def case(ieos: int, variant: int, n: int, rng) -> dict:
    """compute() keyword arguments for ieos: n random particles, some of them replaced by the hard
    values (n >= 40 holds them all).  ``variant`` picks the parameter set."""
    kw: dict = {}
    rho = _put(10 ** rng.uniform(-14, 4, n), HARD_RHO, rng)
    if ieos in (1, 4, 11):
        kw["units"] = DISC
        kw["params"] = [{"polyk": 2.5e-3, "mu": 2.0, "gamma": 5 / 3}, {"polyk": -1e-3, "gamma": 1.4},
                        {"polyk": 0.5, "gamma": 0.0}][variant]
        if ieos == 11:
            kw["params"] = {"polyk": kw["params"]["polyk"]}
        elif ieos == 1:
            kw["params"].pop("gamma")
    elif ieos in (2, 5):
        kw["units"] = DISC
        kw["u"] = _put(10 ** rng.uniform(-5, 3, n), [1.0, -0.0, -1.0, -1e-300, 0.0, np.nan, np.inf, 1e300, 5e-324],
                       rng)
        kw["params"] = [{"gamma": 5 / 3, "mu": 0.6}, {"gamma": 1.00005, "mu": 2.381},
                        {"gamma": 1.4, "polyk": 0.3, "no_u": True}][variant]
    elif ieos in (3, 6, 13, 14):
        kw["units"] = DISC
        kw["xyz"] = _positions(n, rng, 10.0, SINKS3 if ieos != 3 else None)
        kw["params"] = [{"polyk": 1e-3, "qfacdisc": 0.25, "cs_min": 0.0},
                        {"polyk": 2e-3, "qfacdisc": 0.375, "cs_min": 0.02, "mu": 1.5},
                        {"polyk": 1e-3, "qfacdisc": -0.5, "cs_min": 1e-3}][variant]
        if ieos in (6, 13, 14):
            kw["sinks"] = [SINKS3, SINKS3[:2], SINKS3[:1] if ieos == 14 else np.zeros((0, 4))][variant]
        if ieos == 6:
            kw["params"] = dict(kw["params"], isink=[2, 1, 0][variant])
            kw["sinks"] = SINKS3 if variant != 1 else SINKS3[:2]
    elif ieos == 7:
        kw["units"] = DISC
        xyz = _positions(n, rng, 5.0)
        R = np.hypot(xyz[:, 0], xyz[:, 1])
        with np.errstate(invalid="ignore"):
            xyz[: n // 4, 2] = 0.1 * R[: n // 4] ** 0.42 * rng.choice([-1.0, 1.0], n // 4)  # z = +-zq
        kw["xyz"] = xyz
        kw["params"] = [{"polyk": 0.0025, "polyk2": 0.04, "qfacdisc": 0.5, "qfacdisc2": 0.25, "z0": 0.1, "istrat": 0},
                        {"polyk": 0.0025, "polyk2": 0.04, "qfacdisc": 0.5, "qfacdisc2": 0.25, "z0": 0.1, "istrat": 1,
                         "cs_min": 0.01},
                        {"polyk": 0.0025, "polyk2": 0.01, "istrat": 0, "cs_min": 0.3}][variant]
    elif ieos == 8:
        kw["units"] = CLOUD
        kw["params"] = [{"polyk": 0.05, "polyk2": 0.3, "drhocrit0": 0.5}, {"polyk": 0.05},
                        {"polyk": 0.05, "polyk2": 0.3, "drhocrit0": 1.0}][variant]
        s = barotropic_setup(resolve(get_model(8), overrides=kw["params"]), CLOUD.unit_density)
        rho = _put(10 ** rng.uniform(-6, 22, n) / CLOUD.unit_density * 1e-20,
                   np.concatenate([_ulps(s.thresholds()), HARD_RHO]), rng)
    elif ieos == 9:
        kw["units"] = NS
        kw["params"] = [{}, {"EOSopt": 2}, {"EOSopt": 3, "mu": 1.0}][variant]
        s = piecewise_setup(resolve(get_model(9), overrides=kw["params"]), NS)
        rho = _put(10 ** rng.uniform(-8, -1, n), np.concatenate([_ulps(s.rhocrit), HARD_RHO]), rng)
    elif ieos == 21:
        kw["units"] = DISC
        kw["temperature"] = _put(10 ** rng.uniform(0, 5, n),
                                 np.concatenate([_ulps([TION]), [TION, TION, TION + EPSILON, -1.0, np.nan, np.inf]]),
                                 rng)
        kw["params"] = [{"polyk": 1e-3, "mu": 2.381}, {"polyk": -1e-3}, {"polyk": 1e-3, "hii_stored_T": 0}][variant]
    elif ieos == 22:
        kw["units"] = DISC
        gamma = [5 / 3, 1.0, 5 / 3][variant]
        uion = uion_from(gamma, DISC)
        kw["u"] = _put(10 ** rng.uniform(-3, 1, n),
                       np.concatenate([_ulps([uion]), uion + np.arange(-4, 5) * 2e-16, [-1.0, -0.0, 0.0, np.nan,
                                                                                        np.inf]]), rng)
        kw["params"] = [{"gamma": gamma}, {"gamma": gamma, "mu": 1.2}, {"gamma": gamma, "uIon": float(uion)}][variant]
    elif ieos == 23:
        kw["units"] = IMPACT
        mats = [{}, dict(rho_0=2.68, aparam=0.5, bparam=1.3, A=1.8e11, B=1.8e11, alpha_t=5.0, beta_t=5.0,
                         u_0=1.6e11, u_iv=3.5e10, u_cv=1.8e11),
                dict(rho_0=0.917, aparam=0.3, bparam=0.1, A=9.47e10, B=9.47e10, alpha_t=10.0, beta_t=5.0,
                     u_0=1e11, u_iv=7.73e9, u_cv=3.04e10)]
        kw["params"] = mats[variant]
        rho0, uiv, ucv = [(2.7, 4.72e10, 1.82e11), (2.68, 3.5e10, 1.8e11), (0.917, 7.73e9, 3.04e10)][variant]
        rho_cgs = _put(10 ** rng.uniform(-7, 1, n) * rho0, np.concatenate([_ulps([rho0]), [1.0]]), rng)
        u_cgs = _put(10 ** rng.uniform(6, 15, n) * rng.choice([1.0, -1.0], n, p=[0.9, 0.1]),
                     np.concatenate([_ulps([uiv, ucv]), [0.0]]), rng)
        rho = _put(rho_cgs / IMPACT.unit_density, HARD_RHO, rng)
        kw["u"] = _put(u_cgs / IMPACT.unit_ergg, [np.nan, -np.inf, np.inf], rng)
    elif ieos == 25:
        kw["units"] = STAR
        rho = _put(10 ** rng.uniform(-12, 8, n), HARD_RHO, rng)
        kw["params"] = [{}, {"xc": 0.0, "xo": 0.0, "xh": 1.0}, {"xc": 0.3, "xo": 0.7}][variant]
    kw["params"] = dict(kw["params"])
    if kw["params"].pop("no_u", False):
        kw.pop("u", None)
    kw["rho"] = rho
    return kw


def per_particle(kw: dict, rng) -> dict:
    """The same case with mu and (where the model reads it) gamma per particle, including gamma = 0,
    gamma <= 1.0001 and gamma > 1.0001."""
    model = get_model(kw["ieos"])
    n = kw["rho"].shape[0]
    params = dict(kw["params"])
    if "mu" in model.param_names():
        params["mu"] = rng.uniform(0.5, 2.5, n)
    if "gamma" in model.param_names():
        g = rng.choice([5 / 3, 1.4, 1.00005, 1.0001, 1.0, 0.0, 1e-320], n)
        params["gamma"] = g
    return dict(kw, params=params)


def _inputs(ieos, variant, n, seed=0, per=False):
    rng = np.random.default_rng(1000 * ieos + 10 * variant + seed)
    kw = case(ieos, variant, n, rng)
    kw["ieos"] = ieos
    if per:
        kw = per_particle(kw, rng)
    return kw


# ------------------------------------------------------------------------------- comparison ----------
def assert_same_bits(a, b, what=""):
    """Equal arrays bit for bit (-0.0 is not 0.0); any NaN equals any NaN."""
    a = np.asarray(a, dtype=np.float64)
    b = np.asarray(b, dtype=np.float64)
    assert a.shape == b.shape, f"{what}: shapes {a.shape} vs {b.shape}"
    same = (a.view(np.int64) == b.view(np.int64)) | (np.isnan(a) & np.isnan(b))
    if not same.all():
        i = np.flatnonzero(~same)
        raise AssertionError(f"{what}: {i.size} of {a.size} differ, e.g. [{i[0]}] {a[i[0]]!r} vs {b[i[0]]!r}")


def assert_same_result(res, ref, what="", flag_order=True):
    """Same outputs, density, flags (in the same order unless ``flag_order`` is False: merging the
    ranges of a threaded run lists reasons in order of first appearance), masks and warnings."""
    assert list(res) == list(ref), what
    for q in res:
        assert_same_bits(res[q], ref[q], f"{what} {q}")
    assert_same_bits(res.density, ref.density, f"{what} density")
    assert res.flags == ref.flags, f"{what}: {res.flags} vs {ref.flags}"
    if flag_order:
        assert list(res.flags) == list(ref.flags), f"{what}: {res.flags} vs {ref.flags}"
    for k in res.flag_masks:
        assert np.array_equal(res.flag_masks[k], ref.flag_masks[k]), f"{what} flag {k}"
    assert res.warnings == ref.warnings, what
    assert set(res.extra) == set(ref.extra), what


def via_compute(kw, **extra):
    kw = dict(kw)
    ieos = kw.pop("ieos")
    return compute(ieos, kw.pop("rho"), **kw, **extra)


def both_via_compute(kw):
    res = via_compute(kw)
    with model_replaced(kw["ieos"], ORACLES[kw["ieos"]]):
        ref = via_compute(kw)
    return res, ref


HFACT = 1.2
MASSOFTYPE = np.array([1e-3, 2.5e-4, 0.0, 0.0])


def h_state(kw, h, itype, mot=MASSOFTYPE):
    """(model, state, params, quantities) as Plan.evaluate hands a from_h model its chunk."""
    model = get_model(kw["ieos"])
    qs = normalise_quantities(model, None)
    units = kw.get("units")
    units = units if isinstance(units, Units) else Units.from_mapping(units)
    state = EOSState(rho=None, units=units, quantities=frozenset(qs), h=h, itype=itype, massoftype=mot, hfact=HFACT)
    state.u = None if kw.get("u") is None else np.ascontiguousarray(kw["u"], dtype=np.float64)
    if kw.get("xyz") is not None:
        xyz = np.asarray(kw["xyz"], dtype=np.float64)
        state.x, state.y, state.z = (np.ascontiguousarray(xyz[:, k]) for k in range(3))
    state.sinks = None if kw.get("sinks") is None else np.atleast_2d(np.asarray(kw["sinks"], dtype=float))
    state.temperature = kw.get("temperature")
    return model, state, qs


def both_via_h(kw, h, itype, mot=MASSOFTYPE):
    model, state, qs = h_state(kw, h, itype, mot)
    res = evaluate(model, state, resolve(model, overrides=kw["params"]), qs)
    omodel = dataclasses.replace(model, func=oracle.with_rho(ORACLES[kw["ieos"]]))
    _, ostate, _ = h_state(kw, h, itype, mot)
    ref = evaluate(omodel, ostate, resolve(model, overrides=kw["params"]), qs)
    return res, ref


def h_for(kw, rng, dtype):
    """h (dtype) giving densities spread like the case's (through massoftype 1e-3), with hard values."""
    n = kw["rho"].shape[0]
    with np.errstate(all="ignore"):
        h = HFACT * (1e-3 / np.abs(kw["rho"])) ** (1 / 3)
    h = np.where(np.isfinite(h) & (h > 0), h, 1.0).astype(dtype)
    hard = np.array([np.inf, np.nan, 0.0, -0.5, 1e-45, 3e38, 1e-30], dtype=dtype)
    k = min(hard.size, n)
    h[rng.permutation(n)[:k]] = hard[:k]
    return h


# ----------------------------------------------------------------------------------- tests ----------
@pytest.mark.parametrize("variant", [0, 1, 2])
@pytest.mark.parametrize("ieos", CLOSED_FORMS)
def test_kernel_equals_oracle_rho_given(ieos, variant):
    kw = _inputs(ieos, variant, 3000)
    res, ref = both_via_compute(kw)
    assert_same_result(res, ref, f"ieos {ieos} variant {variant}")
    assert res["sound_speed"].shape == kw["rho"].shape


def _variant_tier(ieos):
    """The other argument types (per-particle mu/gamma, float64 h, int64 itype) of ieos 1 and 2 are in the
    default tier (tests/kernel_warmup.py compiles them first); the other closed forms' are the slow tier:
    each is a compilation of its own (about 7 s of CPU), together more than a minute of the suite."""
    return pytest.param(ieos, marks=() if ieos in VARIANT_IEOS else pytest.mark.slow)


@pytest.mark.parametrize("ieos", [_variant_tier(i) for i in CLOSED_FORMS
                                  if {"mu", "gamma"} & set(get_model(i).param_names())])
def test_kernel_equals_oracle_per_particle_mu_gamma(ieos):
    kw = _inputs(ieos, 0, 3000, per=True)
    res, ref = both_via_compute(kw)
    assert_same_result(res, ref, f"ieos {ieos} per-particle")


@pytest.mark.parametrize("how", ["float32 h, no itype", "float32 h, itype 1 and 2"])
@pytest.mark.parametrize("ieos", CLOSED_FORMS)
def test_kernel_equals_oracle_from_h(ieos, how):
    _from_h_case(ieos, how)


@pytest.mark.parametrize("how", ["float64 h, int64 itype", "per-particle mu/gamma"])
@pytest.mark.parametrize("ieos", [_variant_tier(i) for i in CLOSED_FORMS])
def test_kernel_equals_oracle_from_h_other_types(ieos, how):
    _from_h_case(ieos, how)


def _from_h_case(ieos, how):
    rng = np.random.default_rng(ieos)
    kw = _inputs(ieos, 0, 3000, per=how.startswith("per"))
    n = kw["rho"].shape[0]
    dtype = np.float64 if how.startswith("float64") else np.float32
    h = h_for(kw, rng, dtype)
    itype = None
    if "itype" in how or how.startswith("per"):
        itype = rng.choice([1, 2], n).astype(np.int64 if "int64" in how else np.int8)
    res, ref = both_via_h(kw, h, itype)
    assert_same_result(res, ref, f"ieos {ieos} {how}")
    # the density is pipeline.rho_from_h's, bit for bit, and comes back as the result's density
    from phantomeos_cli.pipeline import rho_from_h
    pmass = MASSOFTYPE[np.asarray(itype, dtype=np.int64) - 1] if itype is not None else MASSOFTYPE[0]
    assert_same_bits(res.density, rho_from_h(pmass, HFACT, h), "density")


@pytest.mark.parametrize("ieos", CLOSED_FORMS)
def test_from_h_equals_rho_given(ieos):
    """The fused pass gives what compute() gives on the density it formed."""
    rng = np.random.default_rng(7 + ieos)
    kw = _inputs(ieos, 1, 2000)
    n = kw["rho"].shape[0]
    h = h_for(kw, rng, np.float32)
    itype = rng.choice([1, 2], n).astype(np.int8)
    model, state, qs = h_state(kw, h, itype)
    res = evaluate(model, state, resolve(model, overrides=kw["params"]), qs)
    again = via_compute(dict(kw, rho=res.density))
    assert_same_result(res, again, f"ieos {ieos}")


@pytest.mark.parametrize("n", [0, 1])
@pytest.mark.parametrize("ieos", CLOSED_FORMS)
def test_zero_and_one_particle(ieos, n):
    kw = _inputs(ieos, 0, 60)
    for key in ("rho", "u", "temperature", "xyz"):
        if kw.get(key) is not None:
            kw[key] = kw[key][:n]
    res, ref = both_via_compute(kw)
    assert_same_result(res, ref, f"ieos {ieos} n={n}")
    assert all(v.shape == (n,) for v in res.values())
    h = np.full(n, 0.3, dtype=np.float32)
    res, ref = both_via_h(kw, h, None)
    assert_same_result(res, ref, f"ieos {ieos} n={n} from h")
    assert res.density.shape == (n,)


@pytest.mark.parametrize("mode", ["rho", "h"])
@pytest.mark.parametrize("ieos", CLOSED_FORMS)
def test_kernel_clean_verdict_is_the_generic_rules_verdict(ieos, mode):
    """The kernels' ``nothing_to_flag`` (api.evaluate then skips its own passes) is True exactly when the
    generic rules would find nothing, on clean chunks and on chunks with one hard particle."""
    from phantomeos_cli.api import _nothing_to_flag

    rng = np.random.default_rng(50 + ieos)
    base = _inputs(ieos, 0, 400)
    model = get_model(ieos)
    good = np.isfinite(base["rho"]) & (base["rho"] > 0)
    for key in ("u", "temperature"):
        if base.get(key) is not None:
            good &= np.isfinite(base[key])
    clean = {k: (v[good] if isinstance(v, np.ndarray) and v.shape[:1] == good.shape else v) for k, v in base.items()}
    cases = [clean, base] + [{k: (v[[i]] if isinstance(v, np.ndarray) and v.shape[:1] == good.shape else v)
                              for k, v in base.items()} for i in rng.permutation(good.size)[:60]]
    verdicts = set()
    for kw in cases:
        n = kw["rho"].shape[0]
        if mode == "rho":
            state = EOSState(rho=kw["rho"], units=kw["units"], quantities=frozenset(normalise_quantities(model, None)),
                             u=kw.get("u"), xyz=kw.get("xyz"), temperature=kw.get("temperature"),
                             sinks=None if kw.get("sinks") is None else np.atleast_2d(np.asarray(kw["sinks"], float)))
        else:
            _, state, _ = h_state(kw, h_for(kw, rng, np.float32) if n > 10 else np.full(n, 0.5, np.float32), None)
        # read-only inputs, as api.evaluate hands them to the model (registry.EOSState.read_only)
        raw = model.func(state.read_only(), resolve(model, overrides=kw["params"]))
        rho = state.rho if state.rho is not None else raw["density"]
        outs = {q: np.asarray(raw[q] if q in raw else raw["ponrho"] * rho, dtype=float) for q in model.yields}
        u = state.u if "u" in (model.needs | model.optional) else None
        want = _nothing_to_flag(raw.get("flags") or {}, rho, u, outs)
        assert raw["nothing_to_flag"] is want, (ieos, mode, n)
        verdicts.add(want)
    assert verdicts == {True, False}


@pytest.mark.parametrize("ieos", [8, 9])
def test_gamma_not_asked_for_is_not_written_and_changes_nothing_else(ieos):
    kw = _inputs(ieos, 0, 500)
    full = via_compute(kw)
    part = via_compute(dict(kw, quantities=("pressure", "sound_speed", "temperature")))
    assert "gamma" in full and "gamma" not in part
    assert list(part) == ["pressure", "sound_speed", "temperature"]
    for q in part:
        assert_same_bits(part[q], full[q], q)
    assert part.flags == full.flags and part.warnings == full.warnings


def test_unknown_particle_type_is_a_clear_error():
    kw = _inputs(2, 0, 10)
    n = kw["rho"].shape[0]
    model, state, qs = h_state(kw, np.full(n, 0.3, dtype=np.float32), np.full(n, 5, dtype=np.int8))
    with pytest.raises(ParameterError, match="type outside 1..4"):
        evaluate(model, state, resolve(model, overrides=kw["params"]), qs)


def test_parameters_held_once_by_phantom_refuse_arrays():
    with pytest.raises(ParameterError, match="polyk is a single value"):
        compute(3, np.ones(3), xyz=np.ones((3, 3)), params={"polyk": np.ones(3), "qfacdisc": 0.25})


def test_comparison_can_fail():
    """The bit comparison notices one ulp and a changed flag."""
    kw = _inputs(3, 0, 200)
    res, ref = both_via_compute(kw)
    i = int(np.flatnonzero(np.isfinite(ref["pressure"]) & (ref["pressure"] > 0))[0])
    ref["pressure"][i] = np.nextafter(ref["pressure"][i], np.inf)
    with pytest.raises(AssertionError, match="pressure"):
        assert_same_result(res, ref)
    with pytest.raises(AssertionError):
        assert_same_bits(np.array([0.0]), np.array([-0.0]))
    res, ref = both_via_compute(kw)
    ref.flags = {**ref.flags, "x": 1}
    with pytest.raises(AssertionError):
        assert_same_result(res, ref)


# --------------------------------------------------------------------------------- threads ----------
@pytest.mark.parametrize("ieos", CLOSED_FORMS)
def test_two_threads_give_the_same_bits(ieos):
    from phantomeos_cli import parallel

    n = 300_000
    assert n >= 2 * parallel.MIN_SPLIT
    kw = _inputs(ieos, 0, n, per=ieos in (2, 22))
    one = via_compute(kw, threads=1)
    two = via_compute(kw, threads=2)
    assert_same_result(two, one, f"ieos {ieos}", flag_order=False)


def test_from_h_chunks_on_threads_give_the_same_bits():
    """As the pipeline runs chunks: a from_h state split in two and evaluated on two threads."""
    from phantomeos_cli import parallel
    from phantomeos_cli.api import merge_results, state_slice

    rng = np.random.default_rng(3)
    for ieos in CLOSED_FORMS:
        kw = _inputs(ieos, 0, 20_000)
        n = kw["rho"].shape[0]
        model, state, qs = h_state(kw, h_for(kw, rng, np.float32), rng.choice([1, 2], n).astype(np.int8))
        p = resolve(model, overrides=kw["params"])
        whole = evaluate(model, state, p, qs)
        def run(r, model=model, state=state, p=p, qs=qs):
            return evaluate(model, state_slice(state, *r), p, qs)

        parts = parallel.map_ordered(run, parallel.split_range(n, 2), 2)
        assert_same_result(merge_results(parts, model, state.units, p), whole, f"ieos {ieos}", flag_order=False)


# ------------------------------------------------------------------ libm, not numpy's power ----------
def _reference_kwargs(ieos):
    import test_piecewise
    import test_tillotson
    return {9: {"extra_params": test_piecewise.preset_from_namelist},
            23: {"extra_params": test_tillotson._materials}}.get(ieos, {})


def _exact_rows(rows, ours):
    status = np.array(rows["status"]).astype(str)
    ok = np.char.startswith(status, "ok")
    out = {}
    for col, name in OUTPUT_COLUMNS.items():
        if name not in ("pressure", "sound_speed", "temperature") or name not in ours or np.all(np.isnan(ours[name])):
            continue
        have = ok & ~rows[col + "__blank"]
        a, b = ours[name][have], rows[col][have]
        out[name] = (int(np.count_nonzero((a == b) | (np.isnan(a) & np.isnan(b)))), int(a.size))
    return out


@pytest.mark.skipif(platform.libc_ver()[0] != "glibc", reason="Phantom's reference was made against glibc's libm")
@pytest.mark.parametrize("ieos", [2, 3, 5, 6, 7, 8, 9, 13, 14, 23])
def test_kernels_reproduce_phantoms_reference_exactly(ieos):
    """Why the kernels call libm's pow/exp/tanh/log10 (as gfortran's code does) rather than mimic numpy's
    vectorised versions: every row of Phantom's reference Phantom answered comes out bit for bit equal.
    With numpy's ufuncs (the numpy code as it ran before) some rows differ in the last bit on machines
    where numpy uses its own SIMD implementations; that is printed, not asserted (it is machine-dependent)."""
    if not have_reference(ieos):
        pytest.skip("no Phantom reference grid: neither ../shared/reference nor the in-repo tests/data/reference "
                    "(made by tests/data/make_reference_subset.py) is present")
    rows, ours = run_reference(ieos, **_reference_kwargs(ieos))
    exact = _exact_rows(rows, ours)
    assert exact and all(k == m for k, m in exact.values()), exact
    with oracle.numpy_math(), model_replaced(ieos, ORACLES[ieos]):
        _, numpy_way = run_reference(ieos, **_reference_kwargs(ieos))
    print(f"ieos {ieos}: kernel exact rows {exact}; numpy ufuncs {_exact_rows(rows, numpy_way)}")
