"""Zero-temperature degenerate electron gas: ieos 25 (Phantom's ``eos_zerotemp``, e.g. white dwarfs).

Chandrasekhar's fully degenerate electron pressure (Kippenhahn & Weigert section 15.2), in cgs:

* ``mu_e = 1 / sum_i X_i Z_i / A_i`` over H, He, C, O, Ne, Mg (``xh, xhe, xc, xo, xne, xmg``; Phantom's
  default is C/O 50/50, mu_e = 2).  The fractions must sum to 1 within 1e-6, else Phantom's init fails:
  we raise ParameterError.
* ``n_e = rho/(mu_e m_u)``, ``x = (3 n_e h^3 / (8 pi m_e^3 c^3))^(1/3)`` (p_F/(m_e c)),
* ``P = pi m_e^4 c^5/(3 h^3) f(x)``, ``f(x) = x(2x^2-3) sqrt(1+x^2) + 3 ln(x + sqrt(1+x^2))``,
* ``cs = sqrt(m_e c^2 x^2 / (3 m_u mu_e sqrt(1+x^2)))`` (0 for rho <= 0),

then ``P/rho = (P_cgs/unit_pressure)/rho`` and ``cs/unit_velocity`` in code units.  Ion pressure is not
included.  Phantom sets the temperature to 0 (tempi = 0.): we yield T = 0 K for every particle.
u is not used.  Constants are Phantom's physcon values, including its truncated pi = 3.1415926536;
constant sub-expressions are folded as gfortran folds them (integer powers correctly rounded).

Quirks reproduced on purpose:

* **Cancellation at low density.** For x << 1 (rho_cgs below ~1e2 g/cm^3) f(x) ~ 8/5 x^5 is the tiny
  difference of two O(x) terms, so Phantom's P is dominated by round-off and can even be negative (e.g.
  P/rho < 0 near 3e-4 g/cm^3). Such particles keep Phantom's negative P and are flagged (``P < 0: round-off
  ...``; ``--strict`` refuses them). We reproduce Phantom's numbers bit for bit there, which needs the same libm
  ``pow``/``log`` as gfortran: the compiled kernel (numba, calling the C library; ~50 ns/particle), the
  only run-time path, does that. It is one pass per particle (:func:`_zerotemp`): rho from h when the
  state carries h (``from_h``), the cgs formulas, code units, P, cs, T and a status code. numpy's own
  vectorised ``power``/``log`` differ from libm in the last bit now and then: the numpy statement of the
  formula, kept as a test oracle in ``tests/oracles/zerotemp.py``, agrees to round-off where the formula
  is well conditioned but gives different round-off noise in that regime (up to 4e-12 relative from
  Phantom at 1e4-1e6 g/cm^3, and arbitrarily far below).
* **rho = 0**: P = 0, so P/rho = 0/0 = NaN; cs = 0 (Phantom's rho <= 0 guard).  Flagged.
* **rho < 0**: x = (negative)^(1/3) = NaN, so P/rho = NaN; cs = 0.  Flagged.
* **huge rho** (x^2 overflows, e.g. rho = 1e300 code): P/rho = inf and cs = inf/inf = NaN.  Flagged.
"""
from __future__ import annotations

import math
from collections.abc import Iterable
from fractions import Fraction

import numpy as np

from .. import constants as k
from ..errors import ParameterError
from ..params import Params
from .backend import kernel
from .common import (
    block_size,
    check_types,
    density_args,
    density_block,
    density_of,
    flags_from_status,
    outputs,
    unclean,
)
from .registry import EOSState, ParamSpec, register


def _fold_pow(x: float, n: int) -> float:
    """x**n as gfortran folds it for a parameter: the correctly rounded exact power."""
    return float(Fraction(x) ** n)


# gfortran folds these all-constant sub-expressions at compile time, one rounding per operation
_H3 = _fold_pow(k.planckh, 3)
_X_DENOM = 8.0 * k.pi * _fold_pow(k.mass_electron_cgs, 3) * _fold_pow(k.c, 3)
_P_PREF = k.pi * _fold_pow(k.mass_electron_cgs, 4) * _fold_pow(k.c, 5) / (3.0 * _H3)
_MEC2 = k.mass_electron_cgs * _fold_pow(k.c, 2)
_THREE_AMU = 3.0 * k.atomic_mass_unit
_AMU = k.atomic_mass_unit
_THIRD = 1.0 / 3.0

#: species in Phantom's order: (parameter name, A, Z, default mass fraction, description)
SPECIES = (("xh", 1.0, 1.0, 0.0, "Hydrogen"), ("xhe", 4.0, 2.0, 0.0, "Helium"),
           ("xc", 12.0, 6.0, 0.5, "Carbon"), ("xo", 16.0, 8.0, 0.5, "Oxygen"),
           ("xne", 20.0, 10.0, 0.0, "Neon"), ("xmg", 24.0, 12.0, 0.0, "Magnesium"))
PARAMS = tuple(ParamSpec(name, default, f"{what} mass fraction (eos_zerotemp; .in option '{name}')",
                         infile_key=name, minimum=0.0, maximum=1.0)
               for name, _a, _z, default, what in SPECIES)

FLAG_RHO_ZERO = "rho = 0: P/rho = 0/0 is NaN in Phantom too (cs = 0)"
FLAG_RHO_NEGATIVE = "rho < 0: (negative)^(1/3) is NaN in Phantom too (cs = 0)"
FLAG_OVERFLOW = "rho so large that x^2 overflows: P/rho = inf, cs = inf/inf = NaN, as in Phantom"


def mu_e_from(fractions: Iterable[float]) -> float:
    """eos_zerotemp_init + calc_mu_e: check sum(X) = 1 within 1e-6, then 1/sum(X Z/A) summed in order."""
    fractions = [float(f) for f in fractions]
    total = 0.0
    for f in fractions:
        total = total + f
    if abs(total - 1.0) > 1e-6:
        names = ", ".join(f"{s[0]}={f:g}" for s, f in zip(SPECIES, fractions))
        raise ParameterError(f"ieos=25: mass fractions {names} sum to {total:.9g}, not 1 (Phantom's "
                             f"eos_zerotemp_init fails); fix xh, xhe, xc, xo, xne, xmg in the .in file or --set")
    s = 0.0
    for (_n, a, z, _d, _w), f in zip(SPECIES, fractions):
        s = s + f * z / a
    return 1.0 / s


ST_RHO_ZERO, ST_RHO_NEGATIVE, ST_OVERFLOW, ST_P_NEGATIVE = 1, 2, 3, 4
FLAG_P_NEGATIVE = ("P < 0: round-off of Phantom's formula at low density (f(x) ~ 8/5 x^5 is the difference of "
                   "two O(x) terms below ~1e2 g/cm^3); Phantom's value kept, as Phantom computes it")


@kernel(inline=True)
def _point_cgs(r, mu_e):
    """(P, cs) in cgs of one particle: get_zerotemp_pressure and get_zerotemp_spsoundi, calling the C
    library's pow/log/sqrt as gfortran's code does; Phantom's operation order."""
    nan = math.nan
    ne = r / (mu_e * _AMU)
    y = (3.0 * ne * _H3) / _X_DENOM
    x = y ** _THIRD if y >= 0.0 else nan  # Fortran/libm: pow(negative, 1/3) = NaN
    x2 = x * x
    sq = math.sqrt(1.0 + x2)
    arg = x + sq
    lg = math.log(arg) if arg > 0.0 else (-math.inf if arg == 0.0 else nan)
    pres = _P_PREF * (x * (2.0 * x2 - 3.0) * sq + 3.0 * lg)
    if r <= 0.0:
        cs = 0.0
    else:
        q = (_MEC2 * x2) / (_THREE_AMU * mu_e * sq)
        cs = math.sqrt(q) if q >= 0.0 else nan
    return pres, cs


@kernel
def _zerotemp_cgs(rho_cgs, mu_e, pres, cs):
    """:func:`_point_cgs` over an array of cgs densities."""
    for i in range(rho_cgs.shape[0]):
        pres[i], cs[i] = _point_cgs(rho_cgs[i], mu_e)


def zerotemp_cgs(rho_cgs: np.ndarray, mu_e: float) -> tuple[np.ndarray, np.ndarray]:
    """(P [dyn/cm^2], cs [cm/s]) from the compiled kernel: bit-identical to Phantom's gfortran build."""
    rho_cgs = np.ascontiguousarray(rho_cgs, dtype=np.float64)
    pres = np.empty_like(rho_cgs)
    cs = np.empty_like(rho_cgs)
    _zerotemp_cgs(rho_cgs, float(mu_e), pres, cs)
    return pres, cs


@kernel(inline=True)
def _loop(from_h, d, mu_e, udens, upres, uvel, o):
    dens, pres, cs, temp, status = o
    nflag = 0
    nbad_type = 0
    nunclean = 0
    n = pres.shape[0]
    step = block_size(from_h, n)
    for blk in range((n + step - 1) // step):  # blocks of particles, see common.density_block
        b0 = blk * step
        m = min(step, n - b0)
        nbad_type += density_block(from_h, d, dens, b0, m)
        for j in range(m):
            i = b0 + j
            r = density_of(i, from_h, d, dens)
            p_cgs, c_cgs = _point_cgs(r * udens, mu_e)
            ponrho = (p_cgs / upres) / r
            P = ponrho * r
            c = c_cgs / uvel
            pres[i] = P
            cs[i] = c
            temp[i] = 0.0  # Phantom: tempi = 0.
            overflow = (abs(p_cgs) == math.inf) & (r > 0.0)
            st = ST_RHO_ZERO if r == 0.0 else (ST_RHO_NEGATIVE if r < 0.0 else (ST_OVERFLOW if overflow else (
                ST_P_NEGATIVE if P < 0.0 else 0)))
            if st != 0:  # status is zeroed (calloc: untouched pages cost nothing)
                status[i] = st
            nflag += st != 0
            nunclean += unclean(r, st, P, c, 0.0)
    return nflag, nbad_type, nunclean


@kernel
def _zerotemp(from_h, d, mu_e, udens, upres, uvel, o):
    """Every particle in one pass (``d``: common.density_args' tuple; ``o``: density, P, cs, T, status):
    rho from h, the cgs formulas, code units; returns (flagged particles, particles of unknown type)."""
    if from_h:
        return _loop(True, d, mu_e, udens, upres, uvel, o)
    return _loop(False, d, mu_e, udens, upres, uvel, o)


@register(25, "zero-temperature degenerate electron gas (white dwarfs)",
          yields=("pressure", "sound_speed", "temperature"), parameters=PARAMS, from_h=True)
def zerotemp(state: EOSState, p: Params) -> dict:
    """eos.f90 case(25): get_zerotemp_pressure and get_zerotemp_spsoundi in cgs, back to code units."""
    units = state.units
    mu_e = mu_e_from([p[s[0]] for s in SPECIES])
    n, from_h, d, dens = density_args(state)
    pres, cs, temp = outputs(n, 3, state)
    status = np.zeros(n, dtype=np.uint8)
    nflag, nbad_type, nunclean = _zerotemp(from_h, d, float(mu_e), units.unit_density, units.unit_pressure,
                                           units.unit_velocity, (dens, pres, cs, temp, status))
    check_types(nbad_type, state)
    out = {"pressure": pres, "sound_speed": cs, "temperature": temp,
           "flags": flags_from_status(status, nflag, {ST_RHO_ZERO: FLAG_RHO_ZERO, ST_RHO_NEGATIVE: FLAG_RHO_NEGATIVE,
                                                      ST_OVERFLOW: FLAG_OVERFLOW, ST_P_NEGATIVE: FLAG_P_NEGATIVE}),
           "mu_e": mu_e, "nothing_to_flag": nunclean == 0}
    if from_h:
        out["density"] = dens
    return out
