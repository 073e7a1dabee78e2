"""Gas + radiation + recombination (HORMONE, Hirai et al. 2020): Phantom's ieos 20.

Phantom (eos.f90 case(20) -> eos_gasradrec.f90) works in cgs: d = rho*unit_density,
eint = (u*unit_ergg)*d, and finds T from

    eint = (a T^3 + Rg d cveff(d,T)) T + d erec(d,T)            (radiation included: do_radiation=F)

then P = (Rg d/mu + a T^3/3) T, cs^2 from get_cs2, gamma = cs^2 d/P, mu = 1/imurec(d,T); it returns
ponrho = P/(unit_pressure*rho) and cs/unit_velocity.  The fitted ionisation model is in
:mod:`._ionization`.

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
the ln T step is below ``eos_rtol`` (a phantom-eos option, not Phantom's).  It converges at Phantom's fatal points
too (returning the root, unflagged).  Decided behaviours:

* u <= 0 (Phantom: fatal, the d*erec >= eint floor shrinks T forever) -> NaN, flagged;
* rho <= 0 (Phantom: log10(0), fatal) -> NaN, flagged;
* non-finite rho or u -> NaN (counted by compute());
* eint below e(T) for all T >= 1e-300 K (the fit's saturated fractions are ~1e-15/|arg|, not 0,
  so erec has a tiny floor) -> NaN, flagged "no solution";
* no convergence within the iteration cap (not seen) -> NaN, flagged.
"""
from __future__ import annotations

import numpy as np

from ...constants import Rg, radconst
from . import ionization as ion
from .ionization import LN10
from ..common import MU, X_H, Z_METAL, compiled_backend, sqrt_nowarn
from ..registry import EOSState, ParamSpec, register

IRECOMB = ParamSpec("irecomb", 0, "recombination energy included: 0=H2+H+He, 1=H+He, 2=He, 3=none",
                    infile_key="irecomb", kind=int, minimum=0, maximum=3)
EOS_RTOL = ParamSpec("eos_rtol", 1e-12, "phantom-eos solver option, not a Phantom option: relative "
                     "tolerance on T of the ieos 20 temperature solve (|dlnT| of the last Newton step)",
                     kind=float, minimum=0.0, maximum=1e-3)
EOS_SOLVER = ParamSpec("eos_solver", "auto", "phantom-eos option, not a Phantom option: ieos 20 "
                       "temperature solver, 'numpy' (reference), 'numba' (compiled) or 'auto'", kind=str)

FLAG_U = "u <= 0 (Phantom stops: no temperature solution, 'Failed to converge'); set to NaN"
FLAG_RHO = "rho <= 0 (Phantom stops: log10(rho) undefined); set to NaN"
FLAG_NOSOL = "eint below the minimum energy of the fit, or overflowing in cgs: no temperature; set to NaN"
FLAG_NOCONV = ("temperature solve failed: NaN in the fit (X=1, Z=0 fully molecular gives 0/0 in cveff, "
               "where Phantom stops too) or no convergence; set to NaN")
FLAG_NEGX = "negative ionisation fraction (Phantom stops: 'negative ionization fraction'); set to NaN"

#: lower bound of cveff = Cv/(mu Rg) over all fractions and compositions (exactly 0.375), with margin
CVEFF_MIN = 0.37
T_MIN = 1e-300  # below this we declare "no solution"
DLNT_MAX = 4.6  # largest Newton step in ln T (a factor 100)
MAXITER = 200
STATUS_OK, STATUS_NOSOL, STATUS_NOCONV = 0, 1, 2


def initial_guess(d, eint_over_d, mu, temp_in):
    """Phantom's: temp_in if > 0, else min(0.67 u mu/Rg, (u d/a)^0.25) (cgs; mu = gmw)."""
    with np.errstate(invalid="ignore", over="ignore"):
        own = np.minimum(0.67 * eint_over_d * mu / Rg, np.power(eint_over_d * d / radconst, 0.25))
        if temp_in is None:
            return own
        return np.where(temp_in > 0.0, temp_in, own)


def upper_bound(d, eint):
    """T at which e(T) >= eint for certain: radiation alone or gas with cveff >= 0.375 suffices."""
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
        return np.minimum(np.power(eint / radconst, 0.25), eint / (Rg * d * CVEFF_MIN))


def solve_temperature_numpy(d, eint, T0, X, Y, eion, rtol=1e-12, maxiter=MAXITER):
    """Vectorised safeguarded Newton for T(d, eint); all arrays (N,) cgs, valid inputs only.

    Newton on g(ln T) = ln e(T) - ln eint with the exact slope; the bracket [lo, hi] comes from the
    signs of g seen so far (hi starts at :func:`upper_bound`).  As in Numerical Recipes' rtsafe, a
    step is replaced by bisection in ln T when it leaves the bracket or is not at most half the step
    before last.  Converged when the Newton step |d ln T| < rtol (that step is taken) or the
    bracket is narrower than rtol.  Returns (T, iterations, status): 0 ok, 1 no solution, 2 not
    converged."""
    n = d.shape[0]
    X = np.broadcast_to(np.asarray(X, dtype=float), (n,))
    Y = np.broadcast_to(np.asarray(Y, dtype=float), (n,))
    logd = np.log10(d)
    ek = ion.species_energy(eion, X, Y)
    lnE = np.log(eint)
    thi = upper_bound(d, eint)
    tlo = np.zeros(n)
    T = np.where((T0 > 0.0) & (T0 < thi), T0, thi)
    T = np.where(T > T_MIN, T, T_MIN)
    dy1 = np.full(n, np.inf)  # last step
    dy2 = np.full(n, np.inf)  # the step before
    its = np.zeros(n, dtype=np.int64)
    status = np.full(n, STATUS_NOCONV, dtype=np.int8)
    act = np.arange(n)
    for _ in range(maxiter):
        if act.size == 0:
            break
        Ta = T[act]
        e, s = ion.energy_and_slope(logd[act], d[act], Ta, X[act], Y[act], ek[:, act])
        its[act] += 1
        f = np.log(e) - lnE[act]
        broken = ~np.isfinite(f)  # NaN in the fit (e.g. X=1 fully molecular: 0/0 in cveff)
        lo = np.where(f < 0.0, Ta, tlo[act])
        hi = np.where(f > 0.0, Ta, thi[act])
        with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
            dy = -f / s
        dy = np.where(np.isfinite(dy), dy, -DLNT_MAX)
        small = np.abs(dy) < rtol
        dyc = np.clip(dy, -DLNT_MAX, DLNT_MAX)
        Tn = Ta * np.exp(dyc)
        two_sided = lo > 0.0
        with np.errstate(invalid="ignore", divide="ignore"):
            bis = ~((Tn > lo) & (Tn < hi)) | (two_sided & (np.abs(dyc) > 0.5 * np.abs(dy2[act])))
            Tb = np.where(two_sided, np.sqrt(lo * hi), hi * np.exp(-DLNT_MAX))
            narrow = two_sided & (np.log(hi / lo) < rtol)
        bis &= ~small  # a converged Newton step is always taken (|dy| < rtol, so dyc == dy)
        Tn = np.where(bis, Tb, Tn)
        done = (small | narrow) & ~broken
        nosol = ~done & (f > 0.0) & (Ta <= T_MIN)
        Tn = np.where(Tn < T_MIN, T_MIN, Tn)
        dy2[act] = dy1[act]
        dy1[act] = np.log(Tn / Ta)
        T[act], tlo[act], thi[act] = Tn, lo, hi
        status[act[done]] = STATUS_OK
        status[act[nosol]] = STATUS_NOSOL
        act = act[~(done | nosol | broken)]
    return T, its, status


def _backend(solver: str):
    """The compiled module for 'numba'/'auto' (None: use the numpy reference)."""
    return compiled_backend(solver, "gasradrec.kernels", "eos_solver")


def outputs_numpy(d, T, X, Y, eion):
    """(P, cs^2, 1/mu, smallest fraction) in cgs at the solved T (numpy reference)."""
    ek = ion.species_energy(eion, X, Y)
    return ion.pressure_cs2(d, T, X, Y, ek)


@register(20, "gas + radiation + recombination (HORMONE)", needs=("u",), optional=("temperature",),
          yields=("pressure", "sound_speed", "temperature", "gamma", "mu"),
          parameters=(X_H, Z_METAL, IRECOMB, MU, EOS_RTOL, EOS_SOLVER), iterative=True, tolerance=1e-10)
def gasradrec(state: EOSState, p) -> dict:
    """eos.f90 case(20): HORMONE's gas + radiation + recombination, non-GR, do_radiation false."""
    rho = state.rho
    n = rho.shape[0]
    un = state.units
    X = np.broadcast_to(np.asarray(p.X, dtype=float), (n,))
    Y = (1.0 - X) - np.asarray(p.Z, dtype=float)  # 1.-X_i-Z_i
    Y = np.broadcast_to(Y, (n,))
    mu = np.broadcast_to(np.asarray(p.mu, dtype=float), (n,))
    eion = ion.eion_for(int(p.irecomb))
    with np.errstate(over="ignore", invalid="ignore"):
        d = rho * un.unit_density
        ucgs = state.u * un.unit_ergg
        eint = ucgs * d
    nb = _backend(str(p.eos_solver))
    if nb is not None:
        return _gasradrec_numba(nb, state, p, X, Y, mu, eion)
    finite_in = np.isfinite(rho) & np.isfinite(state.u)
    bad_rho = finite_in & (rho <= 0.0)
    bad_u = finite_in & ~bad_rho & (state.u <= 0.0)
    overflow = finite_in & ~bad_rho & ~bad_u & ~(np.isfinite(eint) & (eint > 0.0) & np.isfinite(d) & (d > 0.0))
    ok = finite_in & ~bad_rho & ~bad_u & ~overflow
    idx = np.flatnonzero(ok)

    T = np.full(n, np.nan)
    its = np.zeros(n, dtype=np.int64)
    conv = np.zeros(n, dtype=bool)
    nosol = np.zeros(n, dtype=bool)
    noconv = np.zeros(n, dtype=bool)
    if idx.size:
        tin = None if state.temperature is None else state.temperature[idx]
        T0 = table_guess(d[idx], ucgs[idx], mu[idx], guess_table(X, Y, eion))
        if tin is not None:
            T0 = np.where(tin > 0.0, tin, T0)
        if nb is None:
            Ts, it, st = solve_temperature_numpy(d[idx], eint[idx], T0, X[idx], Y[idx], eion, float(p.eos_rtol))
        else:
            Ts, it, st = nb.solve_temperature(d[idx], eint[idx], T0, X[idx], Y[idx], eion, float(p.eos_rtol),
                                              MAXITER)
        its[idx] = it
        conv[idx] = st == STATUS_OK
        nosol[idx] = st == STATUS_NOSOL
        noconv[idx] = st == STATUS_NOCONV
        T[idx] = np.where(st == STATUS_OK, Ts, np.nan)

    good = np.flatnonzero(conv)
    ponrho = np.full(n, np.nan)
    cs = np.full(n, np.nan)
    gam = np.full(n, np.nan)
    mu_out = np.full(n, np.nan)
    negx = np.zeros(n, dtype=bool)
    if good.size:
        pc, cs2, imu, xmin = (outputs_numpy if nb is None else nb.pressure_cs2)(d[good], T[good], X[good],
                                                                                Y[good], eion)
        neg = xmin < 0.0
        with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
            ponrho[good] = np.where(neg, np.nan, pc / (un.unit_pressure * rho[good]))
            cs[good] = np.where(neg, np.nan, sqrt_nowarn(cs2) / un.unit_velocity)
            gam[good] = np.where(neg, np.nan, cs2 * d[good] / pc)
            mu_out[good] = np.where(neg, np.nan, 1.0 / imu)
        T[good] = np.where(neg, np.nan, T[good])
        negx[good] = neg
    return {"ponrho": ponrho, "sound_speed": cs, "temperature": T, "gamma": gam, "mu": mu_out,
            "iterations": its, "converged": conv & ~negx,
            "flags": {FLAG_U: bad_u, FLAG_RHO: bad_rho, FLAG_NOSOL: nosol | overflow, FLAG_NOCONV: noconv,
                      FLAG_NEGX: negx}}


def _gasradrec_numba(nb, state: EOSState, p, X, Y, mu, eion) -> dict:
    """The same as :func:`gasradrec` in one compiled pass (validity checks, guess, solve, outputs)."""
    table = None
    if state.temperature is None or not np.all(state.temperature > 0.0):
        table = guess_table(X, Y, eion, nb)
    ponrho, cs, T, gam, mu_out, its, st = nb.run(state.rho, state.u, state.temperature, X, Y, mu, eion,
                                                 state.units, float(p.eos_rtol), MAXITER, table)
    return {"ponrho": ponrho, "sound_speed": cs, "temperature": T, "gamma": gam, "mu": mu_out,
            "iterations": its, "converged": st == nb.ST_OK,
            "flags": {FLAG_U: st == nb.ST_BADU, FLAG_RHO: st == nb.ST_BADRHO,
                      FLAG_NOSOL: (st == nb.ST_NOSOL) | (st == nb.ST_OVERFLOW), FLAG_NOCONV: st == nb.ST_NOCONV,
                      FLAG_NEGX: st == nb.ST_NEGX}}


#: the cold-start guess table: rows log10 rho [g/cm^3], columns log10 u [erg/g], entries ln T [K]
TABLE_LGD = (-20.0, 0.25, 105)  # start, step, count: -20 .. 6
TABLE_LGU = (6.0, 0.025, 641)  # 6 .. 22
TABLE_LGT = (0.0, 0.01, 951)  # forward grid in log10 T: 1 K .. 3.2e9 K
_TABLES: dict = {}


def guess_table(X, Y, eion, backend=None):
    """(table, log10 rho0, dlog10 rho, log10 u0, dlog10 u) for a uniform composition, built once per
    process and composition; None where X or Y vary between particles (Phantom's guess is used then).

    Built from the forward fit alone: u(T) on a log T grid per density row, made monotonic, then
    inverted onto the log u columns by linear interpolation (NaN where u is outside the row's range).
    The guess only shortens the iteration; the root, and the result to round-off, do not depend on it."""
    X = np.asarray(X, dtype=float)
    Y = np.asarray(Y, dtype=float)
    if X.size == 0 or Y.size == 0:  # no particles: no table needed (X.flat[0] raised IndexError)
        return None
    x0, y0 = float(X.flat[0]), float(Y.flat[0])
    if (X.size > 1 and np.any(X != x0)) or (Y.size > 1 and np.any(Y != y0)) or not np.isfinite(x0 + y0):
        return None
    key = (x0, y0, tuple(float(e) for e in eion), backend is None)
    if key not in _TABLES:
        if len(_TABLES) >= 8:  # ~0.5 MB each: keep the cache bounded
            _TABLES.pop(next(iter(_TABLES)))
        lgd = TABLE_LGD[0] + TABLE_LGD[1] * np.arange(TABLE_LGD[2])
        lgu = TABLE_LGU[0] + TABLE_LGU[1] * np.arange(TABLE_LGU[2])
        lgT = TABLE_LGT[0] + TABLE_LGT[1] * np.arange(TABLE_LGT[2])
        d, T = 10.0 ** lgd, 10.0 ** lgT
        if backend is None:
            dd, TT = np.meshgrid(d, T, indexing="ij")
            e = ion.internal_energy(dd.ravel(), TT.ravel(), np.full(dd.size, x0), np.full(dd.size, y0),
                                    eion).reshape(dd.shape)
        else:
            e = backend.energy_grid(d, T, x0, y0, eion)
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


def table_guess(d, ucgs, mu, table):
    """The cold-start guess (numpy reference of the compiled one): bilinear interpolation of ln T in
    ``table`` at (log10 d, log10 u); Phantom's min(0.67 u mu/Rg, (u d/a)^0.25) outside it."""
    own = initial_guess(d, ucgs, mu, None)
    if table is None:
        return own
    tab, lgd0, dlgd, lgu0, dlgu = table
    nr, nc = tab.shape
    with np.errstate(invalid="ignore", divide="ignore"):
        fr = (np.log10(d) - lgd0) / dlgd
        fc = (np.log10(ucgs) - lgu0) / dlgu
    inside = (fr >= 0.0) & (fc >= 0.0) & (fr < nr - 1) & (fc < nc - 1)
    i = np.where(inside, fr, 0.0).astype(np.int64)
    j = np.where(inside, fc, 0.0).astype(np.int64)
    wr = fr - i
    wc = fc - j
    lt = (1.0 - wr) * ((1.0 - wc) * tab[i, j] + wc * tab[i, j + 1]) + wr * ((1.0 - wc) * tab[i + 1, j]
                                                                           + wc * tab[i + 1, j + 1])
    use = inside & np.isfinite(lt)
    with np.errstate(over="ignore"):
        return np.where(use, np.exp(np.where(use, lt, 0.0)), own)
