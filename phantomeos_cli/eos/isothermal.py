"""Globally isothermal EOS: ieos 1 (isothermal), 4 (GR isothermal), 11 (zero pressure).

Follows ``eos.f90: equationofstate`` cases 1, 4 and 11:

* 1: P/rho = polyk, cs = sqrt(polyk), T = (temperature_coef*mu)*polyk;
* 4: P/rho = (gamma-1) polyk, cs = sqrt(P/rho/(1 + polyk)) (u = polyk held constant; Phantom allows this
  in non-GR builds too and so do we), T = (temperature_coef*mu)*P/rho;
* 11: P = 0 (as 0*rho), T = 0, cs = sqrt(polyk).

cs is NaN for a negative argument, as in Phantom.  One compiled pass (:func:`_isothermal`) fills P, cs
and T per particle, forming rho from h when the state carries h (``from_h``); gamma and mu may be per
particle.  The numpy statement of the same formulas is the test oracle ``tests/oracles/closed_forms.py``
(the tests hold the two bit for bit equal).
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
    outputs,
    per_particle,
    scalar,
    unclean,
)
from .registry import EOSState, register


@kernel(inline=True)
def _point(kind, r, polyk, g, m, tcoef):
    """(P, cs, T) of one particle for case(kind)."""
    if kind == 1:
        ponrho = polyk
        return ponrho * r, np.sqrt(ponrho), (tcoef * m) * ponrho
    if kind == 4:
        ponrho = (g - 1.0) * polyk
        return ponrho * r, np.sqrt(ponrho / (1.0 + polyk)), (tcoef * m) * ponrho
    return 0.0 * r, np.sqrt(polyk), 0.0


@kernel(inline=True)
def _loop(kind, from_h, gs, ms, d, polyk, gamma, mu, tcoef, o):
    dens, pres, cs, temp = o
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
            P, c, T = _point(kind, r, polyk, g0 if gs == 0 else gamma[i * gs], mu0 if ms == 0 else mu[i * ms], tcoef)
            pres[i] = P
            cs[i] = c
            temp[i] = T
            nunclean += unclean(r, 0, P, c, T)
    return nbad_type, nunclean


@kernel
def _isothermal(kind, from_h, d, polyk, gamma, gs, mu, ms, tcoef, o):
    """Every particle of case(kind) in one pass (``d``: common.density_args' tuple; ``o``: density, P,
    cs, T); returns the particles of unknown type.  Each branch passes literals, so that each inlined
    loop is compiled for its case."""
    if kind == 1:
        if from_h:
            return _loop(1, True, 0, ms, d, polyk, gamma, mu, tcoef, o)
        return _loop(1, False, 0, ms, d, polyk, gamma, mu, tcoef, o)
    if kind == 4:
        if from_h:
            return _loop(4, True, gs, ms, d, polyk, gamma, mu, tcoef, o)
        return _loop(4, False, gs, ms, d, polyk, gamma, mu, tcoef, o)
    if from_h:
        return _loop(11, True, 0, 0, d, polyk, gamma, mu, tcoef, o)
    return _loop(11, False, 0, 0, d, polyk, gamma, mu, tcoef, o)


def _evaluate(kind: int, state: EOSState, p) -> dict:
    n, from_h, d, dens = density_args(state)
    gamma, gs = per_particle(p.gamma if kind == 4 else 1.0, n)
    mu, ms = per_particle(p.mu if kind != 11 else 1.0, n)
    pres, cs, temp = outputs(n, 3, state)
    nbad_type, nunclean = _isothermal(kind, from_h, d, scalar(p, "polyk", kind), gamma, gs, mu, ms,
                                      state.units.temperature_coef, (dens, pres, cs, temp))
    check_types(nbad_type, state)
    out = {"pressure": pres, "sound_speed": cs, "temperature": temp, "nothing_to_flag": nunclean == 0}
    if from_h:
        out["density"] = dens
    return out


@register(1, "isothermal", yields=("pressure", "sound_speed", "temperature"), parameters=(POLYK, MU), from_h=True,
          temperature_range=(2.7, 1e10), thread_split=False)
def isothermal(state: EOSState, p: Params) -> dict:
    """P/rho = polyk; cs = sqrt(polyk); T = temperature_coef mu polyk (case 1)."""
    return _evaluate(1, state, p)


@register(4, "GR isothermal", yields=("pressure", "sound_speed", "temperature"), parameters=(POLYK, GAMMA, MU),
          from_h=True, temperature_range=(2.7, 1e13), thread_split=False)
def gr_isothermal(state: EOSState, p: Params) -> dict:
    """u = polyk held constant: P/rho = (gamma-1) polyk; cs = sqrt(P/rho / (1 + polyk)) (case 4).

    Phantom allows this in non-GR builds too; we reproduce that formula as is."""
    return _evaluate(4, state, p)


@register(11, "isothermal with zero pressure", yields=("pressure", "sound_speed", "temperature"),
          parameters=(POLYK,), from_h=True, thread_split=False)
def zero_pressure(state: EOSState, p: Params) -> dict:
    """P = 0, T = 0, cs = sqrt(polyk) (case 11); negative polyk gives cs = nan as in Phantom."""
    return _evaluate(11, state, p)
