"""Helmholtz free-energy EOS (Timmes & Swesty 2000): Phantom's ieos 15.

Phantom (``eos.f90`` case 15 -> ``eos_helmholtz_pres_sound``) evolves u and keeps a temperature
per particle; each call starts from that temperature (``tempi``, in/out) and finds T from u by
Newton-Raphson on e(rho, T) = u with the table's de/dT:

* a first step from the guess T0, then up to 30 more, each limited to a factor 2 up or down of
  the previous T; after the first step and after each later one T is clamped to the table's range
  [1e3, 1e13] K, and reaching either limit ends the iteration (Phantom's "too cold or too hot");
* convergence is ``|T_new - T_prev| < 1e-4 * T0`` -- relative to the *initial guess* T0, since
  Phantom compares with ``tempi``, which it only updates after the loop;
* after 30 iterations Phantom warns ('Helmholtz eos fail to converge') and keeps the last values;
* the pressure and sound speed returned are those of the last table evaluation, i.e. at the T
  *before* the final Newton update, while the temperature returned is the updated one.

Phantom stops the whole run (Fortran ``stop``) for rho <= 0 or T <= 0; here those particles are
NaN and flagged.  A guess T0 <= 0 or NaN is such a case: Phantom's setup check refuses to start
without a temperature guess on every particle.  Outside the table in density (ye*rho outside
[1e-12, 1e15] g/cm^3) Phantom only warns and extrapolates the interpolating polynomials (and
uses the edge values below the lowest node); we do the same and count those particles in a flag.

Validation: Phantom's eos_helmholtz.f90 built with gfortran (Phantom's flags) and run on a table
written by phantomeos_cli.testing.helmholtz_tables gives bit-identical T, P/rho, cs and iteration
counts over ~90000 points (5 compositions, cgs and solar units, ideal, degenerate, radiation,
strong-Coulomb, off-table T and rho, cold/warm/poor guesses, u = +-inf/nan).  This needs the grid
nodes and the three non-integer powers taken with the C library's pow (see .table.make_grid; the
kernel calls libm as gfortran does): numpy's SIMD pow differs by 1 ulp often enough to move T by up
to 1e-7 in table and by factors off the table, where e(T) is extrapolated and the iteration chaotic.
Phantom's 'fail to converge' warning also fires when the 30th iteration converges or hits a limit;
our flag counts only particles that did not.

Composition: module mass fractions xh, xhe, xc, xo, xne, xmg (.in options; default 50/50 C/O);
init_eos fails unless they sum to 1 within 1e-6 (here: a ParameterError).  mu, gamma, X and Z play
no part; gamma is not returned by Phantom for ieos 15 (Gamma_1 is in the result's ``extra``).

One path: the numba kernels of :mod:`.kernels` (the iteration and the table evaluation, one
particle at a time).  The numpy re-statement the tests hold them equal to, bit for bit, is
tests/oracles/helmholtz.py.
"""
from __future__ import annotations

import os
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ...errors import MissingInputError, ParameterError
from ...params import Params
from .. import tables
from ..registry import EOSState, ParamSpec, register
from . import kernels
from .physics import SPECIES_OPTIONS, abar_zbar, mass_fraction_sum
from .table import HelmTable, load_phantom_table

FILENAME = "helm_data.tab"
SUBDIR = "helmholtz"
MAXITER = 30
TOL = 1.0e-4

_DEFAULTS = {"xh": 0.0, "xhe": 0.0, "xc": 0.5, "xo": 0.5, "xne": 0.0, "xmg": 0.0}
_DOCS = {"xh": "Hydrogen", "xhe": "Helium", "xc": "Carbon", "xo": "Oxygen", "xne": "Neon", "xmg": "Magnesium"}
PARAMS = tuple(ParamSpec(k, _DEFAULTS[k], f"{_DOCS[k]} mass fraction (Helmholtz EOS composition)",
                         infile_key=k, minimum=0.0, maximum=1.0) for k in SPECIES_OPTIONS)

FLAG_RHO = "rho <= 0 (Phantom stops: 'den less than 0 in helmeos'); set to NaN"
FLAG_NO_GUESS = ("no temperature guess (T <= 0 or NaN; Phantom stops: 'temp less than 0 in helmeos', and "
                 "its setup check requires a guess); set to NaN")
FLAG_T_LIMIT = ("T reached the table limit 1e3 or 1e13 K (Phantom clamps T there and stops iterating); "
                "values kept")
FLAG_MAXITER = "not converged in 30 iterations (Phantom warns 'Helmholtz eos fail to converge'); values kept"
FLAG_RHO_RANGE = ("ye*rho outside the table 1e-12..1e15 g/cm^3 (Phantom warns and extrapolates); values kept")


def composition(p: Params | Mapping[str, Any]) -> tuple[float, float]:
    """(abar, zbar) from the run's mass fractions, with Phantom's init_eos check on their sum."""
    xmass = []
    for k in SPECIES_OPTIONS:
        v = p.get(k, _DEFAULTS[k]) if hasattr(p, "get") else p[k]
        arr = np.asarray(v, dtype=float)
        if arr.ndim != 0:
            raise ParameterError(f"ieos=15: {k} must be a single number (Phantom's composition is global), "
                                 f"got an array")
        xmass.append(float(arr))
    total = mass_fraction_sum(xmass)
    if total > 1.0 + 1e-6 or total < 1.0 - 1e-6:
        given = ", ".join(f"{k}={x:g}" for k, x in zip(SPECIES_OPTIONS, xmass))
        raise ParameterError(f"ieos=15: mass fractions sum to {total:.8g}, not 1 ({given}); Phantom's init_eos "
                             f"fails ('mass fractions total != 1'); fix them with --set xc=... xo=...")
    return abar_zbar(xmass)


def load_table(tables_dir: str | os.PathLike | None = None) -> HelmTable:
    """Phantom's helm_data.tab found the usual way, loaded once per process."""
    d = tables.find_tables(15, [FILENAME], SUBDIR, tables_dir=tables_dir)
    return tables.cached(d / FILENAME, load_phantom_table)


def energy_from_rhoT(table: HelmTable, rho_cgs: ArrayLike, temp: ArrayLike, abar: float, zbar: float) -> np.ndarray:
    """Specific internal energy [erg/g] at (rho, T), cgs (Phantom's eos_helmholtz_energy_from_rhoT)."""
    rho_cgs = np.atleast_1d(np.asarray(rho_cgs, dtype=float))
    temp = np.broadcast_to(np.asarray(temp, dtype=float), rho_cgs.shape)
    return kernels.pres_sound(table, temp, rho_cgs, abar, zbar)["ener"]


def solve_temperature(table: HelmTable, rho_cgs: ArrayLike, u_cgs: ArrayLike, t_guess: ArrayLike, abar: float,
                      zbar: float, maxiter: int = MAXITER, tol: float = TOL) -> dict:
    """Phantom's eos_helmholtz_pres_sound iteration on 1-D arrays (all inputs valid: rho > 0, T0 > 0),
    in the compiled kernel (:func:`.kernels.solve`).

    Returns T [K] and P [erg/cm^3], cs [cm/s], gam1 from the last table call, iterations, converged
    (tolerance met), hit_limit (ended on a table limit), maxed (ran out of iterations)."""
    return kernels.solve(table, rho_cgs, u_cgs, t_guess, abar, zbar, maxiter, tol)


# tolerance: bit-identical to Phantom's gfortran build on this machine (kernel and numpy oracle);
# 1e-12 leaves room for another C library's pow/log10 at well-conditioned points (where e(T) is
# flat -- strong coupling, off-table density -- 1 ulp in de/dT can move T far more)
@register(15, "Helmholtz free energy (Timmes & Swesty 2000)", needs=("u", "temperature", "tables"),
          yields=("pressure", "sound_speed", "temperature"), parameters=PARAMS, iterative=True,
          tolerance=1e-12, temperature_range=(1e3, 1e13), temperature_input="guess")
def helmholtz(state: EOSState, p: Params) -> dict:
    """ieos 15: T from u by Phantom's Newton iteration, starting from the particle's temperature."""
    if state.u is None:
        raise MissingInputError("ieos=15 (Helmholtz) needs u (specific internal energy); Phantom's "
                                "eos_helmholtz_pres_sound uses it to find T")
    if state.temperature is None:
        raise MissingInputError("ieos=15 (Helmholtz) needs a temperature per particle as the starting guess "
                                "(Phantom stores it in eos_vars and refuses to start without it); pass "
                                "temperature=... or use a dump that holds the temperature")
    abar, zbar = composition(p)
    table = load_table(state.extra.get("tables"))
    units = state.units
    rho = state.rho
    n = rho.shape[0]
    with np.errstate(over="ignore", under="ignore", invalid="ignore"):
        rho_cgs = rho * units.unit_density
        u_cgs = state.u * units.unit_ergg
    t0 = np.asarray(state.temperature, dtype=float)
    bad_rho = rho_cgs <= 0.0
    no_guess = ~(t0 > 0.0) & ~bad_rho
    # everything else goes through Phantom's iteration as it is, non-finite values included: an
    # infinite u drives T to a table limit by factor-2 steps and gives finite P and cs there (as
    # in Phantom); a nan u or rho, or T0 = inf, runs the 30 iterations to nan (Phantom warns)
    good = ~bad_rho & ~no_guess
    idx = np.flatnonzero(good)

    temperature = np.full(n, np.nan)
    ponrho = np.full(n, np.nan)
    cs = np.full(n, np.nan)
    gam1 = np.full(n, np.nan)
    iters = np.zeros(n, dtype=np.int64)
    conv = np.zeros(n, dtype=bool)
    hit = np.zeros(n, dtype=bool)
    maxed = np.zeros(n, dtype=bool)
    if idx.size:
        res = solve_temperature(table, rho_cgs[idx], u_cgs[idx], t0[idx], abar, zbar)
        temperature[idx] = res["temperature"]
        with np.errstate(all="ignore"):
            ponrho[idx] = res["pres"] / (units.unit_pressure * rho[idx])
            cs[idx] = res["sound"] / units.unit_velocity
        gam1[idx] = res["gam1"]
        iters[idx] = res["iterations"]
        conv[idx] = res["converged"]
        hit[idx] = res["hit_limit"]
        maxed[idx] = res["maxed"]
    ye = max(1.0e-16, zbar / abar)
    with np.errstate(invalid="ignore", over="ignore"):
        din = ye * rho_cgs
        off_rho = good & ((din < table.grid.rhomin) | (din > table.grid.rhomax))
    return {"ponrho": ponrho, "sound_speed": cs, "temperature": temperature, "gamma1": gam1,
            "iterations": iters, "converged": conv,
            "flags": {FLAG_RHO: bad_rho, FLAG_NO_GUESS: no_guess, FLAG_T_LIMIT: hit,
                      FLAG_MAXITER: maxed, FLAG_RHO_RANGE: off_rho}}
