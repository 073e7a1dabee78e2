"""Piecewise polytrope for neutron stars: ieos 9 (Phantom's ``eos_piecewise``, Read et al. 2009).

P/rho = K_i rho^(gamma_i - 1) on four density pieces split at rhocrit0pwp < rhocrit1pwp < rhocrit2pwp
(strict ``<`` tests in code units, so a density exactly at a threshold takes the upper piece).
Phantom's ``init_eos_piecewise`` fixes the constants once, in code units:

    rhocritN = rhocritNpwpcgs/unit_density,  p1 = p1pwpcgs/unit_pressure
    K1 = p1/rhocrit1^gamma1,  K2 = p1/rhocrit1^gamma2,  p2 = K2 rhocrit2^gamma2,
    K3 = p2/rhocrit2^gamma3,  K0 = K1/rhocrit0^(gamma0 - gamma1)

so P is continuous at every threshold (to round-off).  cs = sqrt(gamma_i P/rho), T = temperature_coef mu P/rho.

Presets (Read et al. 2009 table, Phantom's ``init_eos_piecewise_preset``): 1 = APR3, 2 = SLy, 3 = MS1, 4 = ENG.
A preset sets p1pwpcgs and gamma1..3pwp only (the thresholds and gamma0pwp stay).  In Phantom the preset is
chosen at setup time (``EOSopt`` in the star .setup file, set_star.f90), and the resulting values are then
written to the .in file as p1pwp, gamma1pwp, ...; so here ``EOSopt`` = 1..4 supplies those four values only
where they were not given explicitly (their source is Phantom's default), and 0 (our default) means no preset.

Outputs: pressure, sound speed, temperature as Phantom returns them.  ``gamma`` is phantom-eos's own
addition: Phantom's equationofstate computes gamma_i but does not return it (the reference gamma_out echoes
gamma_local); ours equals Phantom's ``gamma_pwp(rho)``.

The setup is plain Python, once per call.  Then one compiled pass (:func:`_piecewise`) does everything per
particle: rho from h when the state carries h (``from_h``), the piece (strict ``<`` tests in order; NaN
takes the last piece), P/rho = K_i rho**(gamma_i - 1) with the C library's pow (as gfortran's code calls
it; numpy's vectorised power, which the numpy code before this kernel used, differs from it in the last bit
for ~1% of arguments on AVX-512 machines), P, cs, gamma, T and a status code (always 0: no flags); mu may be
per particle.  The numpy statement is the test oracle ``tests/oracles/closed_forms.py``; the tests hold the
two bit for bit equal.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from ..params import Params
from ..units import Units
from .backend import kernel
from .barotropic import branch, cpow
from .common import (
    BLOCK,
    MU,
    check_types,
    density_args,
    density_block,
    density_of,
    first,
    outputs,
    per_particle,
    unclean,
)
from .registry import EOSState, ParamSpec, register

# module defaults of eos_piecewise; .in option names as write_options_eos_piecewise writes them
RHOCRIT0PWP = ParamSpec("rhocrit0pwpcgs", 2.62780e12, "critical density 0 [g/cm^3] (.in 'rhocrit0pwp')",
                        infile_key="rhocrit0pwp", minimum=0.0)
RHOCRIT1PWP = ParamSpec("rhocrit1pwpcgs", 5.01187e14, "critical density 1 [g/cm^3] (.in 'rhocrit1pwp')",
                        infile_key="rhocrit1pwp", minimum=0.0)
RHOCRIT2PWP = ParamSpec("rhocrit2pwpcgs", 1.0e15, "critical density 2 [g/cm^3] (.in 'rhocrit2pwp')",
                        infile_key="rhocrit2pwp", minimum=0.0)
P1PWP = ParamSpec("p1pwpcgs", 2.46604e34, "pressure at rhocrit1pwp [dyn/cm^2] (.in 'p1pwp')", infile_key="p1pwp",
                  minimum=0.0)
GAMMA0PWP = ParamSpec("gamma0pwp", 5.0 / 3.0, "adiabatic index below rhocrit0pwp", infile_key="gamma0pwp",
                      minimum=1.0)
GAMMA1PWP = ParamSpec("gamma1pwp", 3.166, "adiabatic index between rhocrit0pwp and rhocrit1pwp",
                      infile_key="gamma1pwp", minimum=1.0)
GAMMA2PWP = ParamSpec("gamma2pwp", 3.573, "adiabatic index between rhocrit1pwp and rhocrit2pwp",
                      infile_key="gamma2pwp", minimum=1.0)
GAMMA3PWP = ParamSpec("gamma3pwp", 3.281, "adiabatic index above rhocrit2pwp", infile_key="gamma3pwp", minimum=1.0)
EOSOPT = ParamSpec("EOSopt", 0, "preset of Read et al. (2009): 1=APR3, 2=SLy, 3=MS1, 4=ENG; 0 = none (Phantom's "
                   "setup option EOSopt; fills p1pwpcgs, gamma1..3pwp unless given)", infile_key="EOSopt", kind=int,
                   minimum=0, maximum=4)

#: init_eos_piecewise_preset: (p1pwpcgs, gamma1pwp, gamma2pwp, gamma3pwp)
PRESETS = {
    1: (10 ** 34.392, 3.166, 3.573, 3.281),  # APR3
    2: (10 ** 34.384, 3.005, 2.988, 2.851),  # SLy
    3: (10 ** 34.858, 3.224, 3.033, 1.325),  # MS1
    4: (10 ** 34.437, 3.514, 3.130, 3.168),  # ENG
}
_PRESET_NAMES = ("p1pwpcgs", "gamma1pwp", "gamma2pwp", "gamma3pwp")


@dataclass(frozen=True)
class PiecewiseSetup:
    """Module state after init_eos_piecewise, code units."""

    rhocrit: tuple  # rhocrit0pwp, rhocrit1pwp, rhocrit2pwp
    k: tuple  # k0..k3
    gamma: tuple  # gamma0..3
    p0: float
    p1: float
    p2: float


def effective_values(p: Params) -> dict:
    """p1pwpcgs and gamma0..3pwp after the preset (if any) for values left at Phantom's default."""
    vals = {n: float(p[n]) for n in ("p1pwpcgs", "gamma0pwp", "gamma1pwp", "gamma2pwp", "gamma3pwp")}
    opt = int(p.EOSopt)
    if opt:
        if opt not in PRESETS:
            raise ParameterError(f"ieos=9: EOSopt={opt}; choose 0 (none) or 1-4 (APR3, SLy, MS1, ENG)")
        for name, v in zip(_PRESET_NAMES, PRESETS[opt]):
            if p.sources.get(name, "default") == "default":
                vals[name] = v
    return vals


def piecewise_setup(p: Params, units: Units) -> PiecewiseSetup:
    """Phantom's init_eos_piecewise, evaluated in its operation order."""
    if not (units.unit_density > 0.0 and units.unit_pressure > 0.0):
        raise ParameterError("ieos=9: unit_density and unit_pressure must be > 0 (Phantom's init_eos ierr=3)")
    v = effective_values(p)
    g0, g1, g2, g3 = v["gamma0pwp"], v["gamma1pwp"], v["gamma2pwp"], v["gamma3pwp"]
    rc0 = float(p.rhocrit0pwpcgs) / units.unit_density
    rc1 = float(p.rhocrit1pwpcgs) / units.unit_density
    rc2 = float(p.rhocrit2pwpcgs) / units.unit_density
    p1 = v["p1pwpcgs"] / units.unit_pressure
    def pw(a, b):  # C pow, as gfortran's real**real; numpy scalars so that x/0 gives inf, not an exception
        return np.float64(cpow(a, b))

    with np.errstate(all="ignore"):
        k1 = p1 / pw(rc1, g1)
        k2 = p1 / pw(rc1, g2)
        p2 = k2 * pw(rc2, g2)
        k3 = p2 / pw(rc2, g3)
        k0 = k1 / pw(rc0, g0 - g1)
        p0 = k0 * pw(rc0, g0)
    return PiecewiseSetup((rc0, rc1, rc2), tuple(float(k) for k in (k0, k1, k2, k3)), (g0, g1, g2, g3),
                          float(p0), float(p1), float(p2))


@kernel(inline=True)
def _loop(from_h, ms, d, bounds, k, gam, mu, tcoef, o):
    """Blocks of particles in phases, so that the pow calls run in a tight loop of their own and the rest
    vectorises: (1) the piece and gamma_i - 1; (2) rho**(gamma_i - 1); (3) P/rho = K_i*that, P, cs,
    gamma, T.  ``o`` ends with the block's scratch arrays (BLOCK elements each), made by the
    caller: an allocation inside a kernel makes loading it from numba's cache import numba's array module."""
    dens, pres, cs, gamma, temp, bi, pb = o
    want_gamma = gamma.shape[0] > 0
    nbad_type = 0
    nunclean = 0
    mu0 = first(mu)  # see common.first
    n = pres.shape[0]
    for blk in range((n + BLOCK - 1) // BLOCK):
        b0 = blk * BLOCK
        m = min(BLOCK, n - b0)
        nbad_type += density_block(from_h, d, dens, b0, m)
        for j in range(m):
            b = branch(density_of(b0 + j, from_h, d, dens), bounds)
            bi[j] = b
            pb[j] = gam[b] - 1.0
        for j in range(m):
            pb[j] = density_of(b0 + j, from_h, d, dens) ** pb[j]
        for j in range(m):
            i = b0 + j
            r = density_of(i, from_h, d, dens)
            b = bi[j]
            g = gam[b]
            ponrho = k[b] * pb[j]
            P = ponrho * r
            c = np.sqrt(g * ponrho)
            T = (tcoef * (mu0 if ms == 0 else mu[i * ms])) * ponrho
            pres[i] = P
            cs[i] = c
            if want_gamma:  # loop-invariant: gamma is written only when asked for
                gamma[i] = g
            temp[i] = T
            nunclean += unclean(r, 0, P, c, T + (g - g))  # T + (g - g) is finite iff T and gamma are
    return nbad_type, nunclean


@kernel
def _piecewise(from_h, d, bounds, k, gam, mu, ms, tcoef, o):
    """Every particle in one pass (``d``: common.density_args' tuple; ``bounds``: the thresholds' running
    maximum, see barotropic.branch; ``o``: density, P, cs, gamma, T); returns the particles of unknown type."""
    if ms == 0:
        if from_h:
            return _loop(True, 0, d, bounds, k, gam, mu, tcoef, o)
        return _loop(False, 0, d, bounds, k, gam, mu, tcoef, o)
    if from_h:
        return _loop(True, ms, d, bounds, k, gam, mu, tcoef, o)
    return _loop(False, ms, d, bounds, k, gam, mu, tcoef, o)


@register(9, "piecewise polytrope (neutron stars)", yields=("pressure", "sound_speed", "temperature", "gamma"),
          parameters=(RHOCRIT0PWP, RHOCRIT1PWP, RHOCRIT2PWP, P1PWP, GAMMA0PWP, GAMMA1PWP, GAMMA2PWP, GAMMA3PWP,
                      EOSOPT, MU), from_h=True)
def piecewise(state: EOSState, p: Params) -> dict:
    """eos.f90 case(9): get_eos_piecewise after init_eos_piecewise."""
    s = piecewise_setup(p, state.units)
    n, from_h, d, dens = density_args(state)
    mu, ms = per_particle(p.mu, n)
    pres, cs, temp = outputs(n, 3, state)
    gamma = np.empty(n if "gamma" in state.quantities else 0)  # (gamma is phantom-eos's own extra output)
    # Phantom does not check the order of the thresholds; the if/elseif chain (first strict match) is
    # what the kernel's branch() gives for any order, from the thresholds' running maximum.
    bounds = np.maximum.accumulate(np.array(s.rhocrit, dtype=np.float64))
    nbad_type, nunclean = _piecewise(from_h, d, bounds, np.array(s.k, dtype=np.float64),
                                     np.array(s.gamma, dtype=np.float64), mu, ms, state.units.temperature_coef,
                                     (dens, pres, cs, gamma, temp, np.empty(BLOCK, dtype=np.int64), np.empty(BLOCK)))
    check_types(nbad_type, state)
    out = {"pressure": pres, "sound_speed": cs, "temperature": temp, "flags": {},
           "nothing_to_flag": nunclean == 0}
    if "gamma" in state.quantities:
        out["gamma"] = gamma
    if from_h:
        out["density"] = dens
    return out
