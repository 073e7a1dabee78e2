"""Globally isothermal EOS: ieos 1 (isothermal), 4 (GR isothermal), 11 (zero pressure).

Follows ``eos.f90: equationofstate`` cases 1, 4 and 11.
"""
from __future__ import annotations

import numpy as np

from .common import GAMMA, MU, POLYK, sqrt_nowarn, temperature_from_ponrho
from .registry import EOSState, register


@register(1, "isothermal", yields=("pressure", "sound_speed", "temperature"), parameters=(POLYK, MU), temperature_range=(2.7, 1e10))
def isothermal(state: EOSState, p) -> dict:
    """P/rho = polyk; cs = sqrt(polyk); T = temperature_coef mu polyk (case 1)."""
    n = state.rho.shape[0]
    ponrho = np.full(n, float(p.polyk))
    out = {"ponrho": ponrho, "sound_speed": sqrt_nowarn(ponrho)}
    if "temperature" in state.quantities:
        out["temperature"] = temperature_from_ponrho(ponrho, p.mu, state.units)
    return out


@register(4, "GR isothermal", yields=("pressure", "sound_speed", "temperature"), parameters=(POLYK, GAMMA, MU),
          temperature_range=(2.7, 1e13))
def gr_isothermal(state: EOSState, p) -> dict:
    """u = polyk held constant: P/rho = (gamma-1) polyk; cs = sqrt(P/rho / (1 + polyk)) (case 4).

    Phantom allows this in non-GR builds too; we reproduce that formula as is."""
    n = state.rho.shape[0]
    gamma = np.asarray(p.gamma, dtype=float)
    ponrho = np.broadcast_to((gamma - 1.0) * p.polyk, (n,)).astype(float)
    out = {"ponrho": ponrho, "sound_speed": sqrt_nowarn(ponrho / (1.0 + p.polyk))}
    if "temperature" in state.quantities:
        out["temperature"] = temperature_from_ponrho(ponrho, p.mu, state.units)
    return out


@register(11, "isothermal with zero pressure", yields=("pressure", "sound_speed", "temperature"),
          parameters=(POLYK,))
def zero_pressure(state: EOSState, p) -> dict:
    """P = 0, T = 0, cs = sqrt(polyk) (case 11); negative polyk gives cs = nan as in Phantom."""
    n = state.rho.shape[0]
    return {"ponrho": np.zeros(n), "sound_speed": np.full(n, float(sqrt_nowarn(float(p.polyk)))),
            "temperature": np.zeros(n)}
