"""Ideal gas / polytrope: ieos 2 (and 5, which Phantom evaluates with the same code, case(2,5)).

With u: P/rho = (gamma-1) u, or 2/3 u when gamma <= 1.0001 (Phantom's isothermal-gamma branch);
without u (ISOTHERMAL builds): P/rho = polyk rho^(gamma-1).  cs = sqrt(gamma P/rho).
"""
from __future__ import annotations

import numpy as np

from .common import GAMMA, MU, POLYK, sqrt_nowarn, temperature_from_ponrho
from .registry import EOSState, ParamSpec, register

_TINY = np.finfo(np.float64).tiny
#: with u stored polyk plays no part, so it is optional (a default of 0 keeps resolution quiet)
_POLYK_OPT = ParamSpec(POLYK.name, 0.0, POLYK.doc + "; used only when u is absent", header_key="RK2", unused_with="u",
                       header_transform=POLYK.header_transform)

FLAG_U_NEGATIVE = "u < 0 (Phantom stops: 'utherm < 0'); set to NaN"
FLAG_GAMMA_UNSET = "gamma < tiny (Phantom stops: 'gamma not set for ideal gas eos'); set to NaN"


def _ideal(state: EOSState, p) -> dict:
    """eos.f90 case(2,5), non-GR branch."""
    rho = state.rho
    n = rho.shape[0]
    gamma = np.broadcast_to(np.asarray(p.gamma, dtype=float), (n,))
    bad_gamma = gamma < _TINY  # Phantom: fatal
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        if state.u is not None:
            u = state.u
            bad_u = u < 0.0  # -0.0 passes, as in Phantom
            ponrho = np.where(gamma > 1.0001, (gamma - 1.0) * u, (2.0 / 3.0) * u)
        else:
            bad_u = np.zeros(n, dtype=bool)
            ponrho = p.polyk * np.power(rho, gamma - 1.0)
        bad = bad_gamma | bad_u
        ponrho = np.where(bad, np.nan, ponrho)
        out = {"ponrho": ponrho, "sound_speed": sqrt_nowarn(gamma * ponrho)}
    if "temperature" in state.quantities:
        out["temperature"] = temperature_from_ponrho(ponrho, p.mu, state.units)
    out["flags"] = {FLAG_U_NEGATIVE: bad_u & ~bad_gamma, FLAG_GAMMA_UNSET: bad_gamma}
    return out


_KW = dict(optional=("u",), yields=("pressure", "sound_speed", "temperature"), parameters=(GAMMA, _POLYK_OPT, MU),
           temperature_range=(2.7, 1e10))
ideal_gas = register(2, "ideal gas (adiabatic) / polytrope", **_KW)(_ideal)


@register(5, "ideal gas, varying mu/gamma (Phantom evaluates it as ieos 2)", **_KW)
def ideal_gas_5(state: EOSState, p) -> dict:
    """Phantom's case(2,5): identical to ieos 2."""
    return _ideal(state, p)
