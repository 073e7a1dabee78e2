"""Oracle for the closed-form EOS (ieos 1-9, 11, 13, 14, 21, 22, 23): the numpy implementations that
were phantom-eos's run-time code before the fused compiled kernels replaced them, moved here
unchanged in their operations and order.

The one deliberate change: every transcendental function (``pow``, ``exp``, ``log``, ``log10``,
``cos``, ``tanh``) goes through the namespace :data:`M`.  By default that is the C library's own function
(called through ctypes, one element at a time), which is what the kernels call (numba lowers
``x ** y``, ``np.exp``, ``math.log10``, ``np.cos``, ``np.tanh`` on scalars to libm) and what Phantom's
gfortran code calls; with it the tests hold kernel == oracle bit for bit.  ``with numpy_math():``
switches to numpy's vectorised ufuncs (``np.power`` etc.), exactly the code as it ran before: on
machines where numpy uses its own SIMD implementations (AVX-512 SVML) those differ from libm in the
last bit for a few percent of the arguments (see tests/test_closed_form_kernels.py for which of the
two reproduces Phantom's reference numbers).

Every function here has the model signature ``func(state, p) -> dict`` (``state.rho`` given) and
returns ``ponrho`` (P/rho) as the models used to; :func:`run` evaluates one through
:func:`phantomeos_cli.api.evaluate` (``from_h`` states first go through ``pipeline.rho_from_h``).
"""
from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
from types import SimpleNamespace

import numpy as np

from phantomeos_cli.eos import barotropic as baro_mod
from phantomeos_cli.eos import disc as disc_mod
from phantomeos_cli.eos import hiir as hiir_mod
from phantomeos_cli.eos import ideal as ideal_mod
from phantomeos_cli.eos import stratified as strat_mod
from phantomeos_cli.eos import tillotson as till_mod
from phantomeos_cli.eos.barotropic import barotropic_setup
from phantomeos_cli.eos.hiir import EPSILON, TION, polykion_from, uion_from
from phantomeos_cli.eos.piecewise import piecewise_setup
from phantomeos_cli.eos.registry import EOSState
from phantomeos_cli.errors import MissingInputError

# ------------------------------------------------------------------ transcendental functions --------
_LIBM = ctypes.CDLL(ctypes.util.find_library("m") or "libm.so.6")


def _libm_ufunc(name: str, nargs: int):
    fn = getattr(_LIBM, name)
    fn.restype = ctypes.c_double
    fn.argtypes = [ctypes.c_double] * nargs
    uf = np.frompyfunc(fn, nargs, 1)

    def call(*args):
        out = uf(*(np.asarray(a, dtype=np.float64) for a in args))
        return np.asarray(out, dtype=np.float64) if isinstance(out, np.ndarray) else np.float64(out)

    call.__name__ = f"libm_{name}"
    return call


LIBM = SimpleNamespace(pow=_libm_ufunc("pow", 2), exp=_libm_ufunc("exp", 1), log=_libm_ufunc("log", 1),
                       log10=_libm_ufunc("log10", 1), cos=_libm_ufunc("cos", 1), tanh=_libm_ufunc("tanh", 1),
                       name="libm")
NUMPY = SimpleNamespace(pow=np.power, exp=np.exp, log=np.log, log10=np.log10, cos=np.cos, tanh=np.tanh,
                        name="numpy")
#: the functions the oracle uses (libm unless inside :func:`numpy_math`)
M = SimpleNamespace(**vars(LIBM))


@contextlib.contextmanager
def numpy_math():
    """Inside the block the oracle uses numpy's ufuncs (the code exactly as it ran before)."""
    old = dict(vars(M))
    vars(M).update(vars(NUMPY))
    try:
        yield
    finally:
        vars(M).update(old)


# ------------------------------------------------------------------------------ small helpers --------
def temperature_from_ponrho(ponrho, mu, units):
    """T = (temperature_coef*mu)*ponrho, Phantom's order."""
    return (units.temperature_coef * np.asarray(mu, dtype=float)) * ponrho


def fortran_max(a, b):
    """gfortran's max(a, b): b unless a > b (max(nan, b) = b)."""
    a = np.asarray(a, dtype=float)
    return np.where(a > b, a, b)


def sqrt_nowarn(x):
    with np.errstate(invalid="ignore"):
        return np.sqrt(x)


_TINY = np.finfo(np.float64).tiny


# ------------------------------------------------------------------------- ieos 1, 4, 11 -------------
def isothermal(state, p):
    n = state.rho.shape[0]
    ponrho = np.full(n, float(p.polyk))
    out = {"ponrho": ponrho, "sound_speed": sqrt_nowarn(ponrho)}
    if "temperature" in state.quantities:
        out["temperature"] = temperature_from_ponrho(ponrho, p.mu, state.units)
    return out


def gr_isothermal(state, p):
    n = state.rho.shape[0]
    gamma = np.asarray(p.gamma, dtype=float)
    ponrho = np.broadcast_to((gamma - 1.0) * p.polyk, (n,)).astype(float)
    out = {"ponrho": ponrho, "sound_speed": sqrt_nowarn(ponrho / (1.0 + p.polyk))}
    if "temperature" in state.quantities:
        out["temperature"] = temperature_from_ponrho(ponrho, p.mu, state.units)
    return out


def zero_pressure(state, p):
    n = state.rho.shape[0]
    return {"ponrho": np.zeros(n), "sound_speed": np.full(n, float(sqrt_nowarn(float(p.polyk)))),
            "temperature": np.zeros(n)}


# ----------------------------------------------------------------------------- ieos 2, 5 -------------
def ideal(state, p):
    rho = state.rho
    n = rho.shape[0]
    gamma = np.broadcast_to(np.asarray(p.gamma, dtype=float), (n,))
    bad_gamma = gamma < _TINY
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        if state.u is not None:
            u = state.u
            bad_u = u < 0.0
            ponrho = np.where(gamma > 1.0001, (gamma - 1.0) * u, (2.0 / 3.0) * u)
        else:
            bad_u = np.zeros(n, dtype=bool)
            ponrho = p.polyk * M.pow(rho, gamma - 1.0)
        bad = bad_gamma | bad_u
        ponrho = np.where(bad, np.nan, ponrho)
        out = {"ponrho": ponrho, "sound_speed": sqrt_nowarn(gamma * ponrho)}
    if "temperature" in state.quantities:
        out["temperature"] = temperature_from_ponrho(ponrho, p.mu, state.units)
    out["flags"] = {ideal_mod.FLAG_U_NEGATIVE: bad_u & ~bad_gamma, ideal_mod.FLAG_GAMMA_UNSET: bad_gamma}
    return out


# ------------------------------------------------------------------------ ieos 3, 6, 13, 14 ----------
def _disc_finish(ponrho, state, p, flags):
    ponrho = fortran_max(ponrho, p.cs_min * p.cs_min)
    out = {"ponrho": ponrho, "sound_speed": np.sqrt(ponrho), "flags": flags}
    if "temperature" in state.quantities:
        out["temperature"] = temperature_from_ponrho(ponrho, p.mu, state.units)
    return out


def _r2_from(xyz, cx=0.0, cy=0.0, cz=0.0):
    dx = xyz[:, 0] - cx
    dy = xyz[:, 1] - cy
    dz = xyz[:, 2] - cz
    return dx * dx + dy * dy + dz * dz


def locally_isothermal(state, p):
    r2 = _r2_from(state.xyz)
    with np.errstate(divide="ignore", over="ignore"):
        ponrho = p.polyk * M.pow(r2, -p.qfacdisc)
    flags = {disc_mod.FLAG_ON_CENTRE: (r2 == 0.0) & (p.qfacdisc > 0)}
    return _disc_finish(ponrho, state, p, flags)


def locally_isothermal_sink(state, p):
    sinks = state.sinks
    if sinks.shape[0] == 0:
        raise MissingInputError("ieos=6 needs sink particles but there are none")
    i = disc_mod.effective_isink(p.isink, sinks.shape[0])
    r2 = _r2_from(state.xyz, *sinks[i - 1, :3])
    with np.errstate(divide="ignore", over="ignore"):
        ponrho = p.polyk * M.pow(r2, -p.qfacdisc)
    flags = {disc_mod.FLAG_ON_SINK: (r2 == 0.0) & (p.qfacdisc > 0)}
    return _disc_finish(ponrho, state, p, flags)


def _farris(state, p, sinks):
    n = state.rho.shape[0]
    mass_r = np.zeros(n)
    mass = 0.0
    on_sink = np.zeros(n, dtype=bool)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for x, y, z, m in sinks[:, :4]:
            r = np.sqrt(_r2_from(state.xyz, x, y, z))
            on_sink |= r == 0.0
            mass_r = mass_r + m / r
            mass = mass + m
        q2 = 2 * p.qfacdisc
        ponrho = p.polyk * M.pow(mass_r, q2) / M.pow(mass, q2)
    flags = {disc_mod.FLAG_ON_SINK: on_sink}
    if sinks.shape[0] == 0:
        flags[disc_mod.FLAG_NO_SINKS] = np.ones(n, dtype=bool)
    return _disc_finish(ponrho, state, p, flags)


def farris_nsinks(state, p):
    return _farris(state, p, state.sinks)


def farris_binary(state, p):
    sinks = state.sinks
    if sinks.shape[0] == 0:
        raise MissingInputError("ieos=14 needs sink particles (a binary) but there are none")
    two = np.zeros((2, 4))
    k = min(2, sinks.shape[0])
    two[:k] = sinks[:k, :4]
    out = _farris(state, p, two)
    if k == 1:
        out["warnings"] = ["ieos=14 with one sink: Phantom uses a zero-mass second sink at the origin; so do we"]
    return out


# --------------------------------------------------------------------------------- ieos 7 ------------
def stratified_cs2(x, y, z, *, istrat, polyk, polyk2, qfacdisc, qfacdisc2, alpha_z, beta_z, z0):
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        r2 = x * x + y * y
        cs2mid = polyk * M.pow(r2, -qfacdisc)
        cs2atm = polyk2 * M.pow(r2, -qfacdisc2)
        zq = z0 * M.pow(r2, 0.5 * beta_z)
        if int(istrat) == 1:
            c = M.cos((strat_mod._PI / 2.0) * (z / zq))
            cs2 = np.where(z < zq, cs2atm + (cs2mid - cs2atm) * (c * c), cs2atm)
        else:
            m2 = cs2mid * cs2mid
            a2 = cs2atm * cs2atm
            switch = 0.5 * (1.0 + M.tanh((np.abs(z) - alpha_z * zq) / zq))
            cs2 = M.pow(m2 * m2 + switch * (a2 * a2), 0.25)
    return cs2, r2


def stratified(state, p):
    xyz = state.xyz
    cs2, r2 = stratified_cs2(xyz[:, 0], xyz[:, 1], xyz[:, 2], istrat=p.istrat, polyk=p.polyk, polyk2=p.polyk2,
                             qfacdisc=p.qfacdisc, qfacdisc2=p.qfacdisc2, alpha_z=p.alpha_z, beta_z=p.beta_z,
                             z0=p.z0)
    b = p.cs_min * p.cs_min
    ponrho = np.where(b > cs2, b, cs2)  # case(7)'s NaN-propagating max
    out = {"ponrho": ponrho, "sound_speed": np.sqrt(ponrho), "flags": {strat_mod.FLAG_ON_AXIS: r2 == 0.0}}
    if "temperature" in state.quantities:
        out["temperature"] = temperature_from_ponrho(ponrho, p.mu, state.units)
    return out


# --------------------------------------------------------------------------------- ieos 8 ------------
def branch_index(rho, thresholds):
    """First threshold t_i with rho < t_i (len if none), by searchsorted on the running maximum."""
    return np.searchsorted(np.maximum.accumulate(thresholds), rho, side="right")


def barotropic(state, p):
    s = barotropic_setup(p, state.units.unit_density)
    if s.warm_medium_reset and baro_mod.WARN_NO_WARM not in p.warnings:
        p.warnings.append(baro_mod.WARN_NO_WARM)
    rho = state.rho
    b = branch_index(rho, s.thresholds())
    polyk, polyk2 = float(p.polyk), float(p.polyk2)
    fac2, fac3, fac4 = s.fac
    rc = s.rhocrit
    coef = np.array((polyk2, 0.0, polyk, polyk, fac2, fac3, fac4))
    ref = np.array((1.0, 1.0, 1.0, rc[1], rc[2], rc[3], rc[4]))
    gam = np.array((1.0, 1.0, 1.0, float(p.gamma1), float(p.gamma2), float(p.gamma3), float(p.gamma4)))
    g = gam[b]
    with np.errstate(all="ignore"):
        ponrho = coef[b] * M.pow(rho / ref[b], g - 1.0)
        trans = b == 1
        flags = {}
        if np.any(trans):
            ponrho[trans] = M.pow(10.0, s.log10polyk2 + s.slope * (s.log10rhocritT - M.log10(rho[trans])))
            flags[baro_mod.FLAG_TRANSITION_NAN] = trans & np.isnan(ponrho)
        cs = np.sqrt(g * ponrho)
    out = {"ponrho": ponrho, "sound_speed": cs, "gamma": g, "flags": flags}
    if "temperature" in state.quantities:
        out["temperature"] = temperature_from_ponrho(ponrho, p.mu, state.units)
    return out


# --------------------------------------------------------------------------------- ieos 9 ------------
def piecewise(state, p):
    s = piecewise_setup(p, state.units)
    rho = state.rho
    b = branch_index(rho, np.array(s.rhocrit))
    g = np.array(s.gamma)[b]
    with np.errstate(all="ignore"):
        ponrho = np.array(s.k)[b] * M.pow(rho, g - 1.0)
        cs = np.sqrt(g * ponrho)
    out = {"ponrho": ponrho, "sound_speed": cs, "gamma": g, "flags": {}}
    if "temperature" in state.quantities:
        out["temperature"] = temperature_from_ponrho(ponrho, p.mu, state.units)
    return out


# ----------------------------------------------------------------------------- ieos 21, 22 -----------
def hiir_isothermal(state, p):
    n = state.rho.shape[0]
    out_warnings = []
    if int(p.get("hii_stored_T", 1)) == 0:
        if state.temperature is not None:
            n_ion = int(np.count_nonzero(np.abs(state.temperature - TION) < EPSILON))
            if n_ion:
                out_warnings.append(
                    f"ieos=21: {n_ion} particle(s) have stored T = 1e4 K (ionised in the run); evaluated as "
                    f"neutral (T = -1), as Phantom's analysis tools do, because hii_stored_T=0")
        t_in = np.full(n, -1.0)
    elif state.temperature is None:
        raise MissingInputError("ieos=21 (HII region) needs each particle's stored temperature")
    else:
        t_in = state.temperature
    ionised = np.abs(t_in - TION) < EPSILON
    polykion = polykion_from(state.units)
    polyk = float(p.polyk)
    ponrho = np.where(ionised, polykion, polyk)
    mu = np.broadcast_to(np.asarray(p.mu, dtype=float), (n,))
    out = {"ponrho": ponrho, "sound_speed": sqrt_nowarn(ponrho)}
    if "temperature" in state.quantities:
        out["temperature"] = np.where(ionised, TION, (state.units.temperature_coef * mu) * ponrho)
    out["flags"] = {hiir_mod.FLAG_POLYK_NEGATIVE: ~ionised & (polyk < 0.0)}
    out["warnings"] = out_warnings
    return out


def hiir_adiabatic(state, p):
    if state.u is None:
        raise MissingInputError("ieos=22 (HII region, adiabatic) needs u")
    rho, u = state.rho, state.u
    n = rho.shape[0]
    gamma = np.broadcast_to(np.asarray(p.gamma, dtype=float), (n,))
    mu = np.broadcast_to(np.asarray(p.mu, dtype=float), (n,))
    uion = float(p.uIon) if np.ndim(p.uIon) == 0 and float(p.uIon) >= 0.0 else None
    if uion is None:
        uion = uion_from(gamma if np.ndim(p.gamma) else float(p.gamma), state.units)
    polykion = polykion_from(state.units)
    bad_gamma = gamma < _TINY
    with np.errstate(invalid="ignore", over="ignore"):
        ionised = np.abs(u - uion) < EPSILON
        bad_u = ~ionised & (u < 0.0)
        neutral = np.where(gamma > 1.0001, (gamma - 1.0) * u, (2.0 / 3.0) * u)
        ponrho = np.where(ionised, polykion, neutral)
        cs = np.where(ionised, np.sqrt(polykion), sqrt_nowarn(gamma * ponrho))
        bad = bad_gamma | bad_u
        ponrho = np.where(bad, np.nan, ponrho)
        cs = np.where(bad, np.nan, cs)
        out = {"ponrho": ponrho, "sound_speed": cs}
        if "temperature" in state.quantities:
            temp = np.where(ionised, TION, (state.units.temperature_coef * mu) * ponrho)
            out["temperature"] = np.where(bad, np.nan, temp)
    out["flags"] = {hiir_mod.FLAG_GAMMA_UNSET: bad_gamma, hiir_mod.FLAG_U_NEGATIVE: bad_u & ~bad_gamma}
    return out


# -------------------------------------------------------------------------------- ieos 23 ------------
def _compressed(rho, u, mu, omega, eta, a, b, A, B):
    pr = (a + b / omega) * rho * u + A * mu + B * (mu * mu)
    pr_rho = pr / rho
    cs2 = (pr_rho * (1.0 + a + b / omega)
           + b * (omega - 1.0) / (omega * omega) * (2.0 * u - pr_rho)
           + 1.0 / rho * (A + B * (eta * eta - 1.0)))
    return pr, cs2


def _expanded(rho, u, mu, omega, eta, nu, a, b, A, alpha, beta, rho_0, u_0):
    exp_alpha = M.exp(-alpha * (nu * nu))
    exp_beta = M.exp(-beta * nu)
    pr = a * rho * u + (b * rho * u / omega + A * mu * exp_beta) * exp_alpha
    pr_rho = pr / rho
    eta2 = eta * eta
    cs2 = (pr_rho * (1.0 + a + b / omega * exp_alpha)
           + (b * rho * u / ((omega * omega) * eta2)
              * (1.0 / (u_0 * rho) * (2.0 * u - pr_rho) + 2.0 * alpha * nu * omega / rho_0)
              + A / rho_0 * (1.0 + mu / eta2 * (beta + 2.0 * alpha * nu - eta)) * exp_beta) * exp_alpha)
    return pr, cs2


def tillotson_cgs(rho, u, *, rho_0=2.7, aparam=0.5, bparam=1.5, A=2.67e11, B=2.67e11, alpha_t=5.0, beta_t=5.0,
                  u_0=4.87e12, u_iv=4.72e10, u_cv=1.82e11):
    """Pressure [erg/cm^3] and sound speed [cm/s] from cgs rho [g/cm^3] and u [erg/g], masked per branch."""
    rho = np.asarray(rho, dtype=np.float64)
    u = np.asarray(u, dtype=np.float64)
    rho, u = np.broadcast_arrays(rho, u)
    n = rho.shape
    with np.errstate(divide="ignore", invalid="ignore", over="ignore", under="ignore"):
        eta = rho / rho_0
        mu = eta - 1.0
        nu = 1.0 / eta - 1.0
        omega = u / (u_0 * (eta * eta)) + 1.0
        cs2_min = A / rho_0
        compressed = (rho >= rho_0) | (u < u_iv)
        hybrid = ~compressed & (rho < rho_0) & (u < u_cv)
        expanded_only = ~compressed & ~hybrid
        need_c = compressed | hybrid
        need_e = ~compressed

        pres = np.empty(n)
        cs2 = np.empty(n)
        if need_c.all():
            pc, cc2 = _compressed(rho, u, mu, omega, eta, aparam, bparam, A, B)
        else:
            pc = np.full(n, np.nan)
            cc2 = np.full(n, np.nan)
            c = need_c
            pc[c], cc2[c] = _compressed(rho[c], u[c], mu[c], omega[c], eta[c], aparam, bparam, A, B)
        pres[compressed] = pc[compressed]
        cs2[compressed] = cc2[compressed]
        if need_e.any():
            pe = np.full(n, np.nan)
            ce2 = np.full(n, np.nan)
            pe[need_e], ce2[need_e] = _expanded(rho[need_e], u[need_e], mu[need_e], omega[need_e], eta[need_e],
                                                nu[need_e], aparam, bparam, A, alpha_t, beta_t, rho_0, u_0)
            pres[expanded_only] = pe[expanded_only]
            cs2[expanded_only] = ce2[expanded_only]
            if hybrid.any():
                h = hybrid
                denom = 1.0 / (u_cv - u_iv)
                wu = u[h] - u_iv
                wc = u_cv - u[h]
                pres[h] = (wu * pe[h] + wc * pc[h]) * denom
                cs2[h] = (wu * ce2[h] + wc * cc2[h]) * denom
        cs = np.sqrt(np.where(cs2 < cs2_min, cs2_min, cs2))
    return pres, cs


def tillotson(state, p):
    rho = state.rho
    units = state.units
    pres_cgs, cs_cgs = tillotson_cgs(rho * units.unit_density, state.u * units.unit_ergg, rho_0=p.rho_0,
                                     aparam=p.aparam, bparam=p.bparam, A=p.A, B=p.B, alpha_t=p.alpha_t,
                                     beta_t=p.beta_t, u_0=p.u_0, u_iv=p.u_iv, u_cv=p.u_cv)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        ponrho = pres_cgs / (units.unit_pressure * rho)
        cs = cs_cgs / units.unit_velocity
    return {"ponrho": ponrho, "sound_speed": cs, "flags": {till_mod.FLAG_RHO_ZERO: rho == 0.0}}


# ------------------------------------------------------------------------------- the table ----------
#: ieos -> oracle model function
ORACLES = {1: isothermal, 2: ideal, 3: locally_isothermal, 4: gr_isothermal, 5: ideal, 6: locally_isothermal_sink,
           7: stratified, 8: barotropic, 9: piecewise, 11: zero_pressure, 13: farris_nsinks, 14: farris_binary,
           21: hiir_isothermal, 22: hiir_adiabatic, 23: tillotson}


def with_rho(func):
    """``func`` accepting a from_h state too: rho from pipeline.rho_from_h, positions stacked to xyz,
    the density returned as ``density`` (what a from_h model does)."""
    from phantomeos_cli.pipeline import rho_from_h

    def wrapped(state, p):
        if state.rho is not None and state.xyz is not None:
            return func(state, p)
        st = EOSState(rho=state.rho, units=state.units, quantities=state.quantities, u=state.u, xyz=state.xyz,
                      sinks=state.sinks, temperature=state.temperature, extra=state.extra)
        pos = state.positions()
        if pos is not None:
            st.xyz = np.column_stack(pos).astype(np.float64)
        if st.rho is None:
            mot = np.asarray(state.massoftype, dtype=np.float64)
            pmass = mot[np.asarray(state.itype, dtype=np.int64) - 1] if state.itype is not None else mot[0]
            st.rho = rho_from_h(pmass, float(state.hfact), state.h)
            out = dict(func(st, p))
            out["density"] = st.rho
            return out
        return func(st, p)

    wrapped.__name__ = f"oracle_{func.__name__}"
    return wrapped
