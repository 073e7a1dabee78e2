"""Ideal gas / polytrope: ieos 2 (and 5, which Phantom evaluates with the same code, case(2,5)).

With u: P/rho = (gamma-1) u, or 2/3 u when gamma <= 1.0001 (Phantom's isothermal-gamma branch);
without u (ISOTHERMAL builds): P/rho = polyk rho^(gamma-1).  cs = sqrt(gamma P/rho),
T = (temperature_coef*mu)*P/rho.  gamma < tiny (checked first) and u < 0 (-0.0 passes) are Phantom's
fatal stops: NaN outputs here, flagged.

One compiled pass (:func:`_ideal`) does everything per particle: rho from h when the state carries h
(``from_h``), P/rho, P = P/rho*rho, cs, T and a status code.  gamma and mu may be per particle.
``rho**(gamma-1)`` calls the C library's pow, as gfortran's code does (numpy's vectorised power, which
the numpy code before this kernel used, differs from it in the last bit for ~1% of arguments on
AVX-512 machines).  The numpy statement of the same formulas is the test oracle
``tests/oracles/closed_forms.py``; the tests hold the two bit for bit equal.
"""
from __future__ import annotations

import numpy as np

from ..params import Params
from .backend import kernel
from .common import (
    GAMMA,
    MU,
    POLYK,
    block_size,
    check_types,
    density_args,
    density_block,
    density_of,
    first,
    flags_from_status,
    outputs,
    per_particle,
    scalar,
    unclean,
)
from .registry import EOSState, ParamSpec, read_only, register

_TINY = np.finfo(np.float64).tiny
#: with u stored polyk plays no part, so it is optional (a default of 0 keeps resolution quiet)
_POLYK_OPT = ParamSpec(POLYK.name, 0.0, POLYK.doc + "; used only when u is absent", header_key="RK2", unused_with="u",
                       header_transform=POLYK.header_transform)

FLAG_U_NEGATIVE = "u < 0 (Phantom stops: 'utherm < 0'); set to NaN"
FLAG_GAMMA_UNSET = "gamma < tiny (Phantom stops: 'gamma not set for ideal gas eos'); set to NaN"

ST_U_NEGATIVE, ST_GAMMA_UNSET = 1, 2
_REASONS = {ST_U_NEGATIVE: FLAG_U_NEGATIVE, ST_GAMMA_UNSET: FLAG_GAMMA_UNSET}
_NO_U = read_only(np.empty(0, dtype=np.float64))  # as a given u is (EOSState.read_only): one specialisation


@kernel(inline=True)
def _point(r, u, g, m, polyk, tcoef, has_u):
    """(P, cs, T, status) of one particle: eos.f90 case(2,5), non-GR branch."""
    if has_u:
        ponrho = (g - 1.0) * u if g > 1.0001 else (2.0 / 3.0) * u
        st = 1 if u < 0.0 else 0
    else:
        ponrho = polyk * r ** (g - 1.0)
        st = 0
    st = 2 if g < _TINY else st
    ponrho = np.nan if st != 0 else ponrho
    return ponrho * r, np.sqrt(g * ponrho), (tcoef * m) * ponrho, st


@kernel(inline=True)
def _loop(from_h, has_u, gs, ms, d, u, gamma, mu, polyk, tcoef, o):
    dens, pres, cs, temp, status = o
    nflag = 0
    nbad_type = 0
    nunclean = 0
    g0 = first(gamma)  # see common.first
    mu0 = first(mu)
    n = pres.shape[0]
    step = block_size(from_h, n)
    for blk in range((n + step - 1) // step):  # blocks of particles, see common.density_block
        b0 = blk * step
        m = min(step, n - b0)
        nbad_type += density_block(from_h, d, dens, b0, m)
        for j in range(m):
            i = b0 + j
            r = density_of(i, from_h, d, dens)
            uu = u[i] if has_u else 0.0
            g = g0 if gs == 0 else gamma[i * gs]
            P, c, T, st = _point(r, uu, g, mu0 if ms == 0 else mu[i * ms], polyk, tcoef, has_u)
            pres[i] = P
            cs[i] = c
            temp[i] = T
            if st != 0:  # status is zeroed (calloc: untouched pages cost nothing)
                status[i] = st
            nflag += st != 0
            nunclean += unclean(r, st, P, c, T + (uu - uu))  # T + (u - u) is finite iff T and u are
    return nflag, nbad_type, nunclean


@kernel
def _ideal(from_h, d, has_u, u, gamma, gs, mu, ms, polyk, tcoef, o):
    """Every particle in one pass; ``d``: the density tuple of common.density_args; ``o``: the outputs
    (density, P, cs, T, status).  Returns (particles with a nonzero status, particles of unknown type).
    Each branch passes literals, so each inlined loop is compiled for its case (strides 0 hoisted)."""
    if gs == 0 and ms == 0:
        if from_h:
            if has_u:
                return _loop(True, True, 0, 0, d, u, gamma, mu, polyk, tcoef, o)
            return _loop(True, False, 0, 0, d, u, gamma, mu, polyk, tcoef, o)
        if has_u:
            return _loop(False, True, 0, 0, d, u, gamma, mu, polyk, tcoef, o)
        return _loop(False, False, 0, 0, d, u, gamma, mu, polyk, tcoef, o)
    if from_h:
        if has_u:
            return _loop(True, True, gs, ms, d, u, gamma, mu, polyk, tcoef, o)
        return _loop(True, False, gs, ms, d, u, gamma, mu, polyk, tcoef, o)
    if has_u:
        return _loop(False, True, gs, ms, d, u, gamma, mu, polyk, tcoef, o)
    return _loop(False, False, gs, ms, d, u, gamma, mu, polyk, tcoef, o)


def _ideal_model(state: EOSState, p: Params) -> dict:
    """eos.f90 case(2,5), non-GR branch, fused with rho from h."""
    n, from_h, d, dens = density_args(state)
    gamma, gs = per_particle(p.gamma, n)
    mu, ms = per_particle(p.mu, n)
    has_u = state.u is not None
    u = np.ascontiguousarray(state.u, dtype=np.float64) if has_u else _NO_U
    pres, cs, temp = outputs(n, 3, state)
    status = np.zeros(n, dtype=np.uint8)
    nflag, nbad_type, nunclean = _ideal(from_h, d, has_u, u, gamma, gs, mu, ms, scalar(p, "polyk", 2),
                                        state.units.temperature_coef, (dens, pres, cs, temp, status))
    check_types(nbad_type, state)
    out = {"pressure": pres, "sound_speed": cs, "temperature": temp,
           "flags": flags_from_status(status, nflag, _REASONS), "nothing_to_flag": nunclean == 0}
    if from_h:
        out["density"] = dens
    return out


_KW = dict(optional=("u",), yields=("pressure", "sound_speed", "temperature"), parameters=(GAMMA, _POLYK_OPT, MU),
           from_h=True, temperature_range=(2.7, 1e10), thread_split=False)
ideal_gas = register(2, "ideal gas (adiabatic) / polytrope", **_KW)(_ideal_model)


@register(5, "ideal gas, varying mu/gamma (Phantom evaluates it as ieos 2)", **_KW)
def ideal_gas_5(state: EOSState, p: Params) -> dict:
    """Phantom's case(2,5): identical to ieos 2."""
    return _ideal_model(state, p)
