"""Compiled kernels of ieos 20, the only run-time path: checks, guess, temperature solve and outputs
in one pass per particle.

The algorithm is described in :mod:`.model`, the fit in :mod:`.ionization`.  Its readable numpy
statement is the test oracle ``tests/oracles/gasradrec.py`` (whole arrays, the four species stacked,
the solve under a mask), with the same expressions in the same order except where noted below; the
tests hold the two equal (T, P, mu to 1e-13; cs and gamma, which hold Phantom's dlog = 1e-4 forward
differences, to 1e-10).  numpy evaluates every array expression for all four species and both
branches, with a temporary per operation; this per-particle loop does only what each particle
needs.  Where the time goes and what was done (1e5 particles, one core, cold start; see
benchmarks/bench_gasradrec.py):

* an evaluation of e(T) and its slope costs ~65 ns, ~95 ns with the outputs; the rest of an
  iteration (log e, exp, bracket) ~15 ns; setup (log10 rho, log eint, bound, guess) ~30 ns;
* the four species are unrolled into scalars (no scratch arrays); per-particle constants (species
  energies, the fit's transition-temperature offsets) are computed once per particle;
* the saturated/unsaturated branches of the rational tanh and sigmoid are selects between values
  computed unconditionally: particles come in random order and mispredicted branches cost more
  than the arithmetic (this alone took an evaluation from ~145 ns to ~65 ns);
* one evaluation at T gives the energy, its exact ln-slope *and*, when asked, everything the
  outputs need (Phantom's dxion, the forward differences in ln T and log10 rho, P, cs^2, 1/mu),
  sharing log T, logQ, the widths and the rational tanh of each species;
* the outputs are asked for together with the energy whenever the iteration is expected to stop
  there (warm start, or the last Newton step was below ``PREDICT``).  If the final Newton step
  |dy| is then at most ``DY_REUSE`` (1e-14), the outputs of that evaluation are used: T is
  returned as T exp(dy), as in the oracle, P and 1/mu are moved to it by their exact first
  derivative (error O(dy^2)), cs^2 and gamma are left at the evaluated T (relative error at most
  |d ln cs^2/d ln T| * 1e-14, a few 1e-13 in the ionisation zones, against the ~1e-11 of Phantom's
  own forward differences).  Otherwise the outputs are evaluated afresh at the final T, as the
  oracle does (~27% of cold starts, none of the warm ones);
* log10 T is taken as log(T)/ln 10 and ln T as log(T) (the oracle, like Phantom, calls log10 and
  log): one libm call less per evaluation, an ulp of difference;
* the cold-start guess comes from the table T(log10 rho, log10 u) of :func:`.model.guess_table`
  (median error ~3e-4 in ln T against ~0.4 for Phantom's guess): 3.2 iterations instead of 5.9;
* helpers take scalars and tuples only: numba increfs/decrefs every array passed to a call.

Tried and dropped (slower, measured): one reciprocal per rational function instead of two
divisions (longer dependency chains), computing cvmol unconditionally, advancing two or 32
particles in lockstep to overlap their dependency chains (bookkeeping cost more than the overlap
gained).  fastmath is not used.

Every kernel is a module-level :func:`~phantomeos_cli.eos.backend.kernel`, compiled once and cached
on disk; the fit's constants are module globals, frozen into the kernels at compile time.  This
module holds the solver's constants too (the model imports them from here).
"""
from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from ...constants import Rg, radconst
from ..backend import kernel
from ..registry import read_only
from . import ionization as ion

if TYPE_CHECKING:
    from ...units import Units

_TE = ion.TANH_EDGE
_TC = ion.TANH_C
_DTC = ion.DTANH_C
_SE = ion.SIGM_EDGE
_LE0, _LE1, _LE2, _LE3 = ion.LOGEION
_A0LO, _A1, _A2, _A3 = ion.AREC
_A0HI = ion.AREC1_HI
_B0LO = ion.BREC[0]
_B0HI = ion.BREC1_HI
_BR = ion.BREC[1]  # the same 0.055 for species 2..4
assert ion.BREC[1] == ion.BREC[2] == ion.BREC[3]
_C0, _C1, _C2, _C3 = ion.CREC
_D0, _D1, _D2, _D3 = ion.DREC
_EDGE = ion.EDGE
_FREC = ion.FREC
_TROT, _TVIB, _SR, _SV = ion.TROT, ion.TVIB, ion.SIGROT, ion.SIGVIB
_LN10 = ion.LN10
_DLOG = ion.DLOG
_HALF_LN10 = 0.5 / _LN10

#: lower bound of cveff = Cv/(mu Rg) over all fractions and compositions (exactly 0.375), with margin
CVEFF_MIN = 0.37
T_MIN = 1e-300  # below this we declare "no solution"
DLNT_MAX = 4.6  # largest Newton step in ln T (a factor 100)
MAXITER = 200
#: a root must also meet the energy: |ln e(T) - ln eint| <= FTOL (a Newton step below eos_rtol is not
#: enough: where the fit is flat or its floor jumps, e.g. a guess of 1e-30 K or u < 3e-9 erg/g, the step
#: is tiny far from any root); a true root has |ln e - ln eint| ~ slope * eos_rtol, far below this
FTOL = 1e-8
#: largest final Newton step |d ln T| for which the outputs of the evaluation before it are used
DY_REUSE = 1e-14
#: evaluate the outputs together with the energy when the last Newton step was below this
PREDICT = 1e-6

# status codes of the fused kernel (model.py maps them to flags)
ST_OK, ST_NOSOL, ST_NOCONV, ST_BADU, ST_BADRHO, ST_OVERFLOW, ST_NEGX, ST_NONFINITE = range(8)


# The branches below (saturated or not) are written as selects between two values computed
# unconditionally: particles come in random order, and mispredicted branches cost more than the
# extra arithmetic.
@kernel
def _sigm(x):
    x2 = x * x
    a = 1.01892853 + (0.61598944 + 0.12291505 * x2) * x2
    b = 1.0 + (0.481799 + 0.480846 * x2) * x2
    r = x * a / b
    return math.copysign(1.0, x) if abs(x) >= _SE else r


@kernel
def _dsigm(x):
    x2 = x * x
    a = 1.01892853 + (0.61598944 + 0.12291505 * x2) * x2
    b = 1.0 + (0.481799 + 0.480846 * x2) * x2
    da = (2.0 * 0.61598944 + 4.0 * 0.12291505 * x2) * x
    db = (2.0 * 0.481799 + 4.0 * 0.480846 * x2) * x
    r = (a + x * da) / b - x * a * db / (b * b)
    return 0.0 if abs(x) >= _SE else r


@kernel
def _cvmol(lnT):
    return 0.5 * (_sigm((lnT - _TROT) / _SR) + _sigm((lnT - _TVIB) / _SV) + 5.0)


@kernel
def _dcvmol(lnT):
    return 0.5 * (_dsigm((lnT - _TROT) / _SR) / _SR + _dsigm((lnT - _TVIB) / _SV) / _SV)


@kernel
def _species(T, logT, logQ, base, b, c, dr, want):
    """(x, exact dx/dlnT, Phantom's dxion if want) of one species at (T, logQ)."""
    ttra = base + b * logQ
    onedq = 1.0 + dr * logQ
    width = ttra * c * onedq
    dlt = logT - ttra
    arg = dlt / width
    x2 = arg * arg
    bb = (x2 + 28.0) * x2 + 63.0
    tp = (((x2 + 105.0) * x2 + 945.0) * arg) / (bb * 15.0)
    te = math.copysign(1.0, arg) - _TC / arg
    dtpade = ((((x2 - 21.0) * x2 + 420.0) * x2 - 6615.0) * x2 + 59535.0) / (15.0 * (bb * bb))
    edge = abs(arg) >= _TE
    x = 0.5 * ((te if edge else tp) + 1.0)
    dte = _TC / x2 if edge else dtpade
    dtp = _DTC / x2 if edge else dtpade
    num = width * (1.0 + 2.0 * b) + 2.0 * c * dlt * (b * onedq + dr * ttra)
    dxe = num / (width * width) * dte * _HALF_LN10
    dxp = num / (2.0 * T * width * width) * dtp if want else 0.0
    return x, dxe, dxp


@kernel
def _xonly(logT, logQ, base, b, c, dr):
    ttra = base + b * logQ
    width = ttra * c * (1.0 + dr * logQ)
    arg = (logT - ttra) / width
    x2 = arg * arg
    tp = (((x2 + 105.0) * x2 + 945.0) * arg) / (((x2 + 28.0) * x2 + 63.0) * 15.0)
    te = math.copysign(1.0, arg) - _TC / arg
    return 0.5 * ((te if abs(arg) >= _TE else tp) + 1.0)


@kernel
def _cveff(x1, x2, x3, x4, cvm, X, Y):
    if x1 < 1.0:
        xmol = (1.0 - x1) * X
        xbar = x1 * X / (1.0 - xmol)
        ybar = Y / (1.0 - xmol)
        imup = 0.5 * (1.0 + 2.0 * x2) * xbar + 0.25 * (x3 + x4 - 1.0) * ybar + 0.5
        return cvm / 2.0 * xmol + 1.5 * imup * (1.0 - xmol)
    imup = 0.5 * (x1 + 2.0 * x2) * X + 0.25 * (x3 + x4 - 1.0) * Y + 0.5
    return 1.5 * imup


@kernel
def _evaluate(T, d, X, Y, lq, lqs, e0, e1, e2, e3, b0, bb0, bs0, bbs0, b1, b2, b3, want):
    """e(T), d ln e/d ln T (exact); with ``want`` also P, cs^2, 1/mu, min fraction (Phantom's
    formulas) and the exact dP/dlnT, d(1/mu)/dlnT.  lq = max(-14, log10 d), lqs the same at
    log10 d + dlog; b0/bb0 (bs0/bbs0 at log10 d + dlog) the H2 offset arec*logeion and brec, b1..b3
    the other species' (1 - frec Y) arec logeion."""
    lnT = math.log(T)
    logT = lnT * (1.0 / _LN10)
    logQ = lq - 2.0 * logT + 12.0
    x1, dx1, dp1 = _species(T, logT, logQ, b0, bb0, _C0, _D0, want)
    x2, dx2, dp2 = _species(T, logT, logQ, b1, _BR, _C1, _D1, want)
    x3, dx3, dp3 = _species(T, logT, logQ, b2, _BR, _C2, _D2, want)
    x4, dx4, dp4 = _species(T, logT, logQ, b3, _BR, _C3, _D3, want)
    erec = ((e0 * x1 + e1 * x2) + e2 * x3) + e3 * x4
    mol = x1 < 1.0
    cvm = _cvmol(lnT) if mol else 0.0
    cveff = _cveff(x1, x2, x3, x4, cvm, X, Y)
    T3 = T * T * T
    e = (radconst * T3 + Rg * d * cveff) * T + d * erec
    if mol:
        c1 = -0.5 * cvm * X + 0.75 * (1.0 + 2.0 * x2) * X + 0.75 * X
        c2 = 1.5 * x1 * X
    else:
        c1 = 0.75 * X
        c2 = 1.5 * X
    c34 = 0.375 * Y
    dcv = c1 * dx1 + c2 * dx2 + c34 * (dx3 + dx4)
    if mol:
        dcv = dcv + 0.5 * _dcvmol(lnT) * (1.0 - x1) * X
    derec = ((e0 * dx1 + e1 * dx2) + e2 * dx3) + e3 * dx4
    slope = (4.0 * radconst * T3 * T + Rg * d * T * (cveff + dcv) + d * derec) / e
    if not want:
        return e, slope, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    # outputs (ionization.pressure_cs2): Phantom's derivatives and forward differences
    derecdT = ((e0 * dp1 + e1 * dp2) + e2 * dp3) + e3 * dp4
    cvm2 = _cvmol(lnT + _DLOG) if mol else 0.0
    dcvfd = (_cveff(x1, x2, x3, x4, cvm2, X, Y) - cveff) / _DLOG
    imu = (0.5 * x1 + x2) * X + 0.25 * (x3 + x4 - 1.0) * Y + 0.5
    dimu_dlnT = T * ((0.5 * dp1 + dp2) * X + 0.25 * (dp3 + dp4) * Y)
    logQs = lqs - 2.0 * logT + 12.0
    y1 = _xonly(logT, logQs, bs0, bbs0, _C0, _D0)
    y2 = _xonly(logT, logQs, b1, _BR, _C1, _D1)
    y3 = _xonly(logT, logQs, b2, _BR, _C2, _D2)
    y4 = _xonly(logT, logQs, b3, _BR, _C3, _D3)
    dimu_dlnd = (((0.5 * y1 + y2) * X + 0.25 * (y3 + y4 - 1.0) * Y + 0.5) - imu) / _DLOG
    deraddT = 4.0 * radconst * T3 / d
    q = Rg * (imu + dimu_dlnT) + deraddT / 3.0
    cs2 = Rg * (imu + dimu_dlnd) * T + q * q * T / (Rg * (cveff + dcvfd) + deraddT + derecdT)
    p = (Rg * imu * d + radconst * T3 / 3.0) * T
    xmin = min(min(x1, x2), min(x3, x4))
    dimu = (0.5 * dx1 + dx2) * X + 0.25 * (dx3 + dx4) * Y  # exact d(1/mu)/dlnT
    dp = Rg * d * T * (imu + dimu) + 4.0 / 3.0 * radconst * T3 * T  # exact dP/dlnT
    return e, slope, p, cs2, imu, xmin, dp, dimu


@kernel
def _particle(d, logd, eint, T0, X, Y, eion, rtol, maxiter, tmin, dmax, cvmin, warm):
    """Solve one particle (logd = log10 d); returns (T, iterations, status, P, cs^2, 1/mu, min fraction)."""
    lq = logd if logd > -14.0 else -14.0  # max(-14., logd)
    logds = logd + _DLOG
    lqs = logds if logds > -14.0 else -14.0
    e0 = eion[0] * X * 0.5
    e1 = eion[1] * X
    e2 = eion[2] * Y * 0.25
    e3 = eion[3] * Y * 0.25
    yfac = 1.0 - _FREC * Y
    if logd < _EDGE:
        b0, bb0 = _A0LO * _LE0, _B0LO
    else:
        b0, bb0 = _A0HI * _LE0, _B0HI
    if logds < _EDGE:
        bs0, bbs0 = _A0LO * _LE0, _B0LO
    else:
        bs0, bbs0 = _A0HI * _LE0, _B0HI
    b1 = yfac * _A1 * _LE1
    b2 = yfac * _A2 * _LE2
    b3 = yfac * _A3 * _LE3
    lnE = math.log(eint)
    hi = min(math.sqrt(math.sqrt(eint / radconst)), eint / (Rg * d * cvmin))
    lo = 0.0
    T = T0
    if not (T > 0.0 and T < hi):
        T = hi
    if not (T > tmin):
        T = tmin
    dy1 = math.inf
    dy2 = math.inf
    ertol = math.exp(rtol)
    want = warm
    it = 0
    while it < maxiter:
        it += 1
        e, s, p, cs2, imu, xmin, dp, dimu = _evaluate(T, d, X, Y, lq, lqs, e0, e1, e2, e3, b0, bb0, bs0, bbs0,
                                                      b1, b2, b3, want)
        f = math.log(e) - lnE
        if not math.isfinite(f):
            break
        if f < 0.0:
            lo = T
        elif f > 0.0:
            hi = T
        dy = -f / s
        if not math.isfinite(dy):
            dy = -dmax
        stalled = False
        if abs(dy) < rtol and abs(f) > FTOL:
            stalled = True  # a tiny step with the energy still off: not a root; bisect instead
        elif abs(dy) < rtol:
            Tf = T * math.exp(dy)
            if want and abs(dy) <= DY_REUSE:
                p = p + dp * dy
                imu = imu + dimu * dy
            else:
                _, _, p, cs2, imu, xmin, _, _ = _evaluate(Tf, d, X, Y, lq, lqs, e0, e1, e2, e3, b0, bb0, bs0,
                                                          bbs0, b1, b2, b3, True)
            return Tf, it, ST_OK, p, cs2, imu, xmin
        dyc = min(max(dy, -dmax), dmax)
        Tn = T * math.exp(dyc)
        two = lo > 0.0
        newton = True
        if stalled or not (Tn > lo and Tn < hi) or (two and abs(dyc) > 0.5 * abs(dy2)):
            Tn = math.sqrt(lo * hi) if two else hi * math.exp(-dmax)
            newton = False
        if two and hi < lo * ertol:  # log(hi/lo) < rtol
            T = Tn if Tn > tmin else tmin
            e, _, p, cs2, imu, xmin, _, _ = _evaluate(T, d, X, Y, lq, lqs, e0, e1, e2, e3, b0, bb0, bs0, bbs0,
                                                      b1, b2, b3, True)
            if not abs(math.log(e) - lnE) <= FTOL:  # the bracket closed on a jump of the fit, not a root
                return T, it, ST_NOSOL, math.nan, math.nan, math.nan, math.nan
            return T, it, ST_OK, p, cs2, imu, xmin
        if f > 0.0 and T <= tmin:
            return T, it, ST_NOSOL, math.nan, math.nan, math.nan, math.nan
        if Tn < tmin:
            Tn = tmin
            newton = False
        dy2 = dy1
        dy1 = dyc if newton else math.log(Tn / T)
        want = newton and abs(dyc) < PREDICT
        T = Tn
    return T, it, ST_NOCONV, math.nan, math.nan, math.nan, math.nan


@kernel
def _run_all(rho, u, temp, has_temp, X, Y, mu, eion, udens, uergg, upres, uvel, rtol, maxiter, tmin, dmax,
             cvmin, table, lgd0, dlgd, lgu0, dlgu, ponrho, cs, Tout, gam, muout, its, status):
    n = rho.shape[0]
    nr, nc = table.shape
    for i in range(n):
        r = rho[i]
        ui = u[i]
        its[i] = 0
        ponrho[i] = math.nan
        cs[i] = math.nan
        Tout[i] = math.nan
        gam[i] = math.nan
        muout[i] = math.nan
        if not (math.isfinite(r) and math.isfinite(ui)):
            status[i] = ST_NONFINITE
            continue
        if r <= 0.0:
            status[i] = ST_BADRHO
            continue
        if ui <= 0.0:
            status[i] = ST_BADU
            continue
        d = r * udens
        ucgs = ui * uergg
        eint = ucgs * d
        if not (math.isfinite(eint) and eint > 0.0 and math.isfinite(d) and d > 0.0):
            status[i] = ST_OVERFLOW
            continue
        t_in = temp[i] if has_temp else -1.0
        warm = t_in > 0.0
        logd = math.log10(d)
        if warm:
            T0 = t_in
        else:  # the table lookup (the oracle's table_guess), written out here (a call would incref/decref
            # the table array)
            T0 = math.nan
            if nr > 1:
                fr = (logd - lgd0) / dlgd
                fc = (math.log10(ucgs) - lgu0) / dlgu
                if fr >= 0.0 and fc >= 0.0 and fr < nr - 1 and fc < nc - 1:
                    ir = int(fr)
                    jc = int(fc)
                    wr = fr - ir
                    wc = fc - jc
                    lt = (1.0 - wr) * ((1.0 - wc) * table[ir, jc] + wc * table[ir, jc + 1]) + wr * (
                        (1.0 - wc) * table[ir + 1, jc] + wc * table[ir + 1, jc + 1])
                    T0 = math.exp(lt)
            if not math.isfinite(T0):
                T0 = min(0.67 * ucgs * mu[i] / Rg, (ucgs * d / radconst) ** 0.25)
        T, it, st, p, cs2, imu, xmin = _particle(d, logd, eint, T0, X[i], Y[i], eion, rtol, maxiter, tmin, dmax,
                                                 cvmin, warm)
        its[i] = it
        if st != ST_OK:
            status[i] = st
            continue
        if xmin < 0.0:
            status[i] = ST_NEGX
            continue
        status[i] = ST_OK
        Tout[i] = T
        ponrho[i] = p / (upres * r)
        cs[i] = math.sqrt(cs2) / uvel if cs2 >= 0.0 else math.nan
        gam[i] = cs2 * d / p
        muout[i] = 1.0 / imu


_EMPTY = read_only(np.zeros((1, 1)))  # read-only like every array input: one compiled specialisation


@kernel
def _energy_grid(d, T, X, Y, eion, out):
    for i in range(d.shape[0]):
        for j in range(T.shape[0]):
            out[i, j] = _particle_energy(d[i], T[j], X, Y, eion)


@kernel
def _particle_energy(d, T, X, Y, eion):
    logd = math.log10(d)
    lq = logd if logd > -14.0 else -14.0
    yfac = 1.0 - _FREC * Y
    b0, bb0 = (_A0LO * _LE0, _B0LO) if logd < _EDGE else (_A0HI * _LE0, _B0HI)
    e = _evaluate(T, d, X, Y, lq, lq, eion[0] * X * 0.5, eion[1] * X, eion[2] * Y * 0.25, eion[3] * Y * 0.25,
                  b0, bb0, b0, bb0, yfac * _A1 * _LE1, yfac * _A2 * _LE2, yfac * _A3 * _LE3, False)[0]
    return e


def energy_grid(d: np.ndarray, T: np.ndarray, X: float, Y: float, eion: Sequence[float]) -> np.ndarray:
    """e(d_i, T_j) (erg/cm^3) on the outer product of d (rows) and T (columns); scalar X, Y."""
    out = np.empty((d.shape[0], T.shape[0]))
    _energy_grid(np.ascontiguousarray(d, dtype=float), np.ascontiguousarray(T, dtype=float), float(X), float(Y),
                 tuple(float(e) for e in eion), out)
    return out


def _per_particle(a, n):
    """float64, C-contiguous, length n (a scalar is broadcast), read-only: a per-particle array handed in
    is read-only (EOSState.read_only) and a copy made here would not be, and numba compiles one
    specialisation per flag, so without it mixed X, Y, mu and T arrays were several of _run_all (5 in one
    test run)."""
    return read_only(np.ascontiguousarray(np.broadcast_to(np.asarray(a, dtype=float), (n,))))


def run(rho: np.ndarray, u: ArrayLike, temp: ArrayLike | None, X: ArrayLike, Y: ArrayLike, mu: ArrayLike,
        eion: Sequence[float], units: Units, rtol: float, maxiter: int = MAXITER,
        table: tuple | None = None) -> tuple[np.ndarray, ...]:
    """The whole of ieos 20 for all particles in one compiled pass; ``table`` = (T table, log10 rho0,
    dlog10 rho, log10 u0, dlog10 u) for the cold-start guess, or None for Phantom's guess.
    Returns ponrho, cs (code units), T, gamma, mu, iterations, status (ST_* codes)."""
    n = rho.shape[0]
    out = [np.empty(n) for _ in range(5)]
    its = np.empty(n, dtype=np.int64)
    st = np.empty(n, dtype=np.int8)
    has_temp = temp is not None
    tab, lgd0, dlgd, lgu0, dlgu = table if table is not None else (_EMPTY, 0.0, 1.0, 0.0, 1.0)
    tab = read_only(tab)  # the guess table or the placeholder: the same array type either way
    _run_all(read_only(np.ascontiguousarray(rho, dtype=float)), read_only(np.ascontiguousarray(u, dtype=float)),
             _per_particle(temp, n) if has_temp else _EMPTY[0], has_temp, _per_particle(X, n), _per_particle(Y, n),
             _per_particle(mu, n), tuple(float(e) for e in eion),
             float(units.unit_density), float(units.unit_ergg), float(units.unit_pressure),
             float(units.unit_velocity), float(rtol), int(maxiter), T_MIN, DLNT_MAX, CVEFF_MIN,
             tab, float(lgd0), float(dlgd), float(lgu0), float(dlgu), *out, its, st)
    return (*out, its, st)
