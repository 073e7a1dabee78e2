"""Gas + radiation + recombination (HORMONE, Hirai et al. 2020): Phantom's ieos 20.

Phantom (eos.f90 case(20) -> eos_gasradrec.f90) works in cgs: d = rho*unit_density,
eint = (u*unit_ergg)*d, and finds T from

    eint = (a T^3 + Rg d cveff(d,T)) T + d erec(d,T)            (radiation included: do_radiation=F)

then P = (Rg d/mu + a T^3/3) T, cs^2 from get_cs2, gamma = cs^2 d/P, mu = 1/imurec(d,T); it returns
ponrho = P/(unit_pressure*rho) and cs/unit_velocity.  The fitted ionisation model's constants are in
:mod:`.ionization`; everything per particle (checks, guess, solve, outputs) is one compiled pass in
:mod:`.kernels`, the only run-time path.  The numpy statement of the same algorithm is the test
oracle ``tests/oracles/gasradrec.py``.

The root is the same as Phantom's; the way to it is not.  Phantom runs a damped Newton iteration
(a "velocity" Tdot, step factor 0.9 -> 1 -> 0.5 after 50 -> 0.25 after 100 iterations, x10 clipping,
W4err = 1e-2) with an approximate Jacobian (its dx/dT lacks 1/ln10 and d cveff/dx), from the guess
T0 = temp_in if temp_in > 0, else min(0.67 u mu/Rg, (u d/a)^(1/4)) with the *input* mu (gmw), stops
at |corr| < max(1e-15 T, 1e-15), and calls fatal after 500 iterations.  That stalls at round-off
for isolated points of the H-ionisation zone and always fails for u <= 3e8 erg/g and u = 0.

Here (deliberate deviation, same answer): from temp_in if > 0, else (cold start) a guess
interpolated in a coarse table T(log10 rho, log10 u) built once per composition from the forward
fit (:func:`guess_table`; Phantom's own guess outside the table and for per-particle X, Z),
safeguarded Newton on ln e(ln T) - ln eint with the exact derivative, inside a bracket [Tlo, Thi]
kept from the signs of the residual (Thi starts at min((eint/a)^(1/4), eint/(Rg d cveff_min)), a
guaranteed upper bound), with bisection in ln T whenever a step leaves the bracket.  It stops when
the ln T step is below ``eos_rtol`` (a phantom-eos option, not Phantom's; 1e-14 to 1e-3) *and* the
energy is met, |ln e(T) - ln eint| <= 1e-8 (``kernels.FTOL``): a tiny step alone is not a root where
the fit is flat or its floor jumps (a guess of 1e-30 K returned the guess; u < 3e-9 erg/g stopped at
a quarter of the energy), so such a step is replaced by bisection, and a bracket that closes on a
jump of the fit gives "no solution".  It converges at Phantom's fatal points
too (returning the root, unflagged).  Decided behaviours:

* u <= 0 (Phantom: fatal, the d*erec >= eint floor shrinks T forever) -> NaN, flagged;
* rho <= 0 (Phantom: log10(0), fatal) -> NaN, flagged;
* non-finite rho or u -> NaN (counted by compute());
* eint below e(T) for all T >= 1e-300 K (the fit's saturated fractions are ~1e-15/|arg|, not 0,
  so erec has a tiny floor) -> NaN, flagged "no solution";
* no convergence within the iteration cap (not seen) -> NaN, flagged.
"""
from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike

from ...params import Params
from ..common import MU, X_H, Z_METAL
from ..registry import EOSState, ParamSpec, register
from . import ionization as ion
from . import kernels as K
from .ionization import LN10
from .kernels import MAXITER

IRECOMB = ParamSpec("irecomb", 0, "recombination energy included: 0=H2+H+He, 1=H+He, 2=He, 3=none",
                    infile_key="irecomb", kind=int, minimum=0, maximum=3)
EOS_RTOL = ParamSpec("eos_rtol", 1e-12, "phantom-eos solver option, not a Phantom option: relative "
                     "tolerance on T of the ieos 20 temperature solve (|dlnT| of the last Newton step; 1e-14 .. 1e-3: "
                     "below ~1e-15 round-off in ln e cannot meet it)",
                     kind=float, minimum=1e-14, maximum=1e-3)

FLAG_U = "u <= 0 (Phantom stops: no temperature solution, 'Failed to converge'); set to NaN"
FLAG_RHO = "rho <= 0 (Phantom stops: log10(rho) undefined); set to NaN"
FLAG_NOSOL = "eint below the minimum energy of the fit, or overflowing in cgs: no temperature; set to NaN"
FLAG_NOCONV = ("temperature solve failed: NaN in the fit (X=1, Z=0 fully molecular gives 0/0 in cveff, "
               "where Phantom stops too) or no convergence; set to NaN")
FLAG_NEGX = "negative ionisation fraction (Phantom stops: 'negative ionization fraction'); set to NaN"


@register(20, "gas + radiation + recombination (HORMONE)", needs=("u",), optional=("temperature",),
          yields=("pressure", "sound_speed", "temperature", "gamma", "mu"),
          parameters=(X_H, Z_METAL, IRECOMB, MU, EOS_RTOL), iterative=True, tolerance=1e-10,
          temperature_range=(2.7, 1e10), temperature_input="guess")
def gasradrec(state: EOSState, p: Params) -> dict:
    """eos.f90 case(20): HORMONE's gas + radiation + recombination, non-GR, do_radiation false."""
    n = state.rho.shape[0]
    X = np.broadcast_to(np.asarray(p.X, dtype=float), (n,))
    Y = (1.0 - X) - np.asarray(p.Z, dtype=float)  # 1.-X_i-Z_i
    Y = np.broadcast_to(Y, (n,))
    mu = np.broadcast_to(np.asarray(p.mu, dtype=float), (n,))
    eion = ion.eion_for(int(p.irecomb))
    table = None
    if state.temperature is None or not np.all(state.temperature > 0.0):
        table = guess_table(X, Y, eion)
    ponrho, cs, T, gam, mu_out, its, st = K.run(state.rho, state.u, state.temperature, X, Y, mu, eion,
                                                state.units, float(p.eos_rtol), MAXITER, table)
    return {"ponrho": ponrho, "sound_speed": cs, "temperature": T, "gamma": gam, "mu": mu_out,
            "iterations": its, "converged": st == K.ST_OK,
            "flags": {FLAG_U: st == K.ST_BADU, FLAG_RHO: st == K.ST_BADRHO,
                      FLAG_NOSOL: (st == K.ST_NOSOL) | (st == K.ST_OVERFLOW), FLAG_NOCONV: st == K.ST_NOCONV,
                      FLAG_NEGX: st == K.ST_NEGX}}


#: the cold-start guess table: rows log10 rho [g/cm^3], columns log10 u [erg/g], entries ln T [K]
TABLE_LGD = (-20.0, 0.25, 105)  # start, step, count: -20 .. 6
TABLE_LGU = (6.0, 0.025, 641)  # 6 .. 22
TABLE_LGT = (0.0, 0.01, 951)  # forward grid in log10 T: 1 K .. 3.2e9 K
_TABLES: dict = {}


def guess_table(X: ArrayLike, Y: ArrayLike, eion: Sequence[float]) -> tuple | None:
    """(table, log10 rho0, dlog10 rho, log10 u0, dlog10 u) for a uniform composition, built once per
    process and composition; None where X or Y vary between particles (Phantom's guess is used then).

    Built from the forward fit alone: u(T) on a log T grid per density row (the energy kernel
    :func:`.kernels.energy_grid`), made monotonic, then inverted onto the log u columns by linear
    interpolation (NaN where u is outside the row's range).  The guess only shortens the iteration;
    the root, and the result to round-off, do not depend on it."""
    X = np.asarray(X, dtype=float)
    Y = np.asarray(Y, dtype=float)
    if X.size == 0 or Y.size == 0:  # no particles: no table needed (X.flat[0] raised IndexError)
        return None
    x0, y0 = float(X.flat[0]), float(Y.flat[0])
    if (X.size > 1 and np.any(X != x0)) or (Y.size > 1 and np.any(Y != y0)) or not np.isfinite(x0 + y0):
        return None
    key = (x0, y0, tuple(float(e) for e in eion))
    if key not in _TABLES:
        if len(_TABLES) >= 8:  # ~0.5 MB each: keep the cache bounded
            _TABLES.pop(next(iter(_TABLES)))
        lgd = TABLE_LGD[0] + TABLE_LGD[1] * np.arange(TABLE_LGD[2])
        lgu = TABLE_LGU[0] + TABLE_LGU[1] * np.arange(TABLE_LGU[2])
        lgT = TABLE_LGT[0] + TABLE_LGT[1] * np.arange(TABLE_LGT[2])
        d, T = 10.0 ** lgd, 10.0 ** lgT
        e = K.energy_grid(d, T, x0, y0, eion)
        with np.errstate(invalid="ignore", divide="ignore"):
            lu = np.log10(e / d[:, None])
        table = np.full((lgd.size, lgu.size), np.nan)
        for i in range(lgd.size):  # a loop over table rows
            row = lu[i]
            good = np.isfinite(row)
            if good.sum() < 2:
                continue
            mono = np.maximum.accumulate(row[good])
            table[i] = np.interp(lgu, mono, lgT[good] * LN10, left=np.nan, right=np.nan)
        _TABLES[key] = (table, TABLE_LGD[0], TABLE_LGD[1], TABLE_LGU[0], TABLE_LGU[1])
    return _TABLES[key]
