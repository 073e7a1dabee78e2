"""Oracle for ieos 20 (gas + radiation + recombination, HORMONE): the algorithm of
phantomeos_cli/eos/gasradrec in array form, with numpy.

* HORMONE's fit (Phantom's ``ionization_mod``) vectorised: per-species quantities are stacked as
  (4, N) arrays (:func:`xion`, :func:`internal_energy`, :func:`energy_and_slope`,
  :func:`pressure_cs2`), with the constants of ``phantomeos_cli.eos.gasradrec.ionization``;
* the safeguarded Newton solve on all particles at once under a mask (:func:`solve_temperature_numpy`);
* the cold-start guess table built from this module's energy (:func:`guess_table_numpy`) and its
  bilinear lookup with Phantom's guess outside it (:func:`table_guess`);
* the whole model (:func:`gasradrec_numpy`, the model function's signature and result).

The kernels (phantomeos_cli/eos/gasradrec/kernels.py) do the same per particle, with the
differences their docstring lists (log10 T as log(T)/ln 10, outputs reused from the last evaluation
when the final step is <= 1e-14); the tests hold the two equal (T, P, mu to 1e-13; cs and gamma, which
hold Phantom's dlog = 1e-4 forward differences, to 1e-10).
"""
from __future__ import annotations

import numpy as np

from phantomeos_cli.constants import Rg, radconst
from phantomeos_cli.eos.common import sqrt_nowarn
from phantomeos_cli.eos.gasradrec import ionization as ion
from phantomeos_cli.eos.gasradrec.ionization import (
    AREC,
    AREC1_HI,
    BREC,
    BREC1_HI,
    CREC,
    DLOG,
    DREC,
    DTANH_C,
    EDGE,
    FREC,
    LN10,
    LOGEION,
    SIGM_EDGE,
    SIGROT,
    SIGVIB,
    TANH_C,
    TANH_EDGE,
    TROT,
    TVIB,
)
from phantomeos_cli.eos.gasradrec.kernels import CVEFF_MIN, DLNT_MAX, FTOL, MAXITER, T_MIN
from phantomeos_cli.eos.gasradrec.model import (
    FLAG_NEGX,
    FLAG_NOCONV,
    FLAG_NOSOL,
    FLAG_RHO,
    FLAG_U,
    TABLE_LGD,
    TABLE_LGT,
    TABLE_LGU,
)

STATUS_OK, STATUS_NOSOL, STATUS_NOCONV = 0, 1, 2


# ---- HORMONE's fit, vectorised -------------------------------------------------------------------
# ---- elementary functions --------------------------------------------------------------------
def rapid_tanh(x):
    with np.errstate(divide="ignore", invalid="ignore"):
        x2 = x * x
        a = ((x2 + 105.0) * x2 + 945.0) * x
        b = ((x2 + 28.0) * x2 + 63.0) * 15.0
        return np.where(np.abs(x) >= TANH_EDGE, np.copysign(1.0, x) - TANH_C / x, a / b)


def rapid_dtanh(x):
    with np.errstate(divide="ignore", invalid="ignore"):
        x2 = x * x
        b = (x2 + 28.0) * x2 + 63.0
        a = (((x2 - 21.0) * x2 + 420.0) * x2 - 6615.0) * x2 + 59535.0
        return np.where(np.abs(x) >= TANH_EDGE, DTANH_C / x2, a / (15.0 * (b * b)))


def rapid_dtanh_exact(x):
    """Exact derivative of rapid_tanh: beyond the edge it is tanh_c/x^2 (Phantom's rapid_dtanh
    uses dtanh_c/x^2 there, a C1 continuation, not the derivative); for the solver only."""
    with np.errstate(divide="ignore", invalid="ignore"):
        x2 = x * x
        b = (x2 + 28.0) * x2 + 63.0
        a = (((x2 - 21.0) * x2 + 420.0) * x2 - 6615.0) * x2 + 59535.0
        return np.where(np.abs(x) >= TANH_EDGE, TANH_C / x2, a / (15.0 * (b * b)))


def rapid_sigm(x):
    x2 = x * x
    a = 1.01892853 + (0.61598944 + 0.12291505 * x2) * x2
    b = 1.0 + (0.481799 + 0.480846 * x2) * x2
    return np.where(np.abs(x) >= SIGM_EDGE, np.copysign(1.0, x), x * a / b)


def rapid_dsigm(x):
    """Exact derivative of rapid_sigm (0 where it is clipped to +-1); for the solver only."""
    x2 = x * x
    a = 1.01892853 + (0.61598944 + 0.12291505 * x2) * x2
    b = 1.0 + (0.481799 + 0.480846 * x2) * x2
    da = (2.0 * 0.61598944 + 4.0 * 0.12291505 * x2) * x  # d a / dx
    db = (2.0 * 0.481799 + 4.0 * 0.480846 * x2) * x
    return np.where(np.abs(x) >= SIGM_EDGE, 0.0, (a + x * da) / b - x * a * db / (b * b))


def cvmol(lnT):
    return 0.5 * (rapid_sigm((lnT - TROT) / SIGROT) + rapid_sigm((lnT - TVIB) / SIGVIB) + 5.0)


def dcvmol_dlnT(lnT):
    return 0.5 * (rapid_dsigm((lnT - TROT) / SIGROT) / SIGROT + rapid_dsigm((lnT - TVIB) / SIGVIB) / SIGVIB)


def _coefficients(logd):
    """(arec, brec) as (4, N) arrays: the H2 row depends on log10 rho through ``edge``."""
    low = logd < EDGE
    n = logd.shape[0]
    a = np.empty((4, n))
    b = np.empty((4, n))
    a[0] = np.where(low, AREC[0], AREC1_HI)
    b[0] = np.where(low, BREC[0], BREC1_HI)
    for k in range(1, 4):
        a[k] = AREC[k]
        b[k] = BREC[k]
    return a, b


_CREC = np.array(CREC)[:, None]
_DREC = np.array(DREC)[:, None]
_LOGEION = np.array(LOGEION)[:, None]


def xion(logd, T, Y, *, deriv=False):
    """Ionised fractions (4, N) (get_xion), and with ``deriv`` also Phantom's dxion (4, N) and the
    pieces of the exact d x / d ln T (returned as a third array)."""
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        logT = np.log10(T)
        logQ = np.where(logd > -14.0, logd, -14.0) - 2.0 * logT + 12.0  # max(-14., logd)
        Yfac = 1.0 - FREC * Y
        a, b = _coefficients(logd)
        ttra = np.empty_like(a)
        ttra[0] = a[0] * _LOGEION[0] + b[0] * logQ
        ttra[1:] = Yfac * a[1:] * _LOGEION[1:] + b[1:] * logQ
        onedq = 1.0 + _DREC * logQ
        width = ttra * _CREC * onedq
        dlt = logT - ttra
        arg = dlt / width
        x = 0.5 * (rapid_tanh(arg) + 1.0)
        if not deriv:
            return x
        dt = rapid_dtanh(arg)
        num = width * (1.0 + 2.0 * b) + 2.0 * _CREC * dlt * (b * onedq + _DREC * ttra)
        dx_phantom = num / (2.0 * T * width * width) * dt  # Phantom's dxion (no 1/ln10)
        dx_dlnT = num / (width * width) * rapid_dtanh_exact(arg) * (0.5 / LN10)  # exact d x / d ln T
        return x, dx_phantom, dx_dlnT


def cveff_from(lnT, x, X, Y):
    """get_cveff: Cv/(mu Rg), with the molecular branch where x_H2 < 1."""
    x1, x2, x3, x4 = x[0], x[1], x[2], x[3]
    with np.errstate(divide="ignore", invalid="ignore"):
        xmol = (1.0 - x1) * X
        xbar = x1 * X / (1.0 - xmol)
        ybar = Y / (1.0 - xmol)
        imup_m = 0.5 * (1.0 + 2.0 * x2) * xbar + 0.25 * (x3 + x4 - 1.0) * ybar + 0.5
        cv_m = cvmol(lnT) / 2.0 * xmol + 1.5 * imup_m * (1.0 - xmol)
        imup_a = 0.5 * (x1 + 2.0 * x2) * X + 0.25 * (x3 + x4 - 1.0) * Y + 0.5
        cv_a = 1.5 * imup_a
    return np.where(x1 < 1.0, cv_m, cv_a)


def energy_terms(e, x):
    """sum(e(1:4)*x(1:4)) in gfortran's order."""
    return ((e[0] * x[0] + e[1] * x[1]) + e[2] * x[2]) + e[3] * x[3]


def species_energy(eion, X, Y):
    """e(1:4) of get_erec_cveff as a (4, N) array: (eion1*X)*0.5, eion2*X, (eion3*Y)*0.25, (eion4*Y)*0.25."""
    X = np.asarray(X, dtype=float)
    Y = np.asarray(Y, dtype=float)
    return np.stack(np.broadcast_arrays(eion[0] * X * 0.5, eion[1] * X, eion[2] * Y * 0.25, eion[3] * Y * 0.25))


def imurec_from(x, X, Y):
    """imurec1: 1/mu."""
    return (0.5 * x[0] + x[1]) * X + 0.25 * (x[2] + x[3] - 1.0) * Y + 0.5


def internal_energy(d, T, X, Y, eion):
    """Energy per unit volume e(T) = (a T^3 + Rg d cveff) T + d erec, as Phantom's residual has it."""
    logd = np.log10(d)
    x = xion(logd, T, Y)
    ek = species_energy(eion, X, Y)
    erec = energy_terms(ek, x)
    cveff = cveff_from(np.log(T), x, X, Y)
    return (radconst * (T * T * T) + Rg * d * cveff) * T + d * erec


def energy_and_slope(logd, d, T, X, Y, ek):
    """(e, dln e/dln T) with the *exact* derivative (incl. dcveff/dx dx/dT and the 1/ln10 that
    Phantom's Jacobian lacks); e is evaluated exactly as Phantom's residual."""
    x, _, dx = xion(logd, T, Y, deriv=True)
    lnT = np.log(T)
    x1, x2 = x[0], x[1]
    erec = energy_terms(ek, x)
    cveff = cveff_from(lnT, x, X, Y)
    T3 = T * T * T
    e = (radconst * T3 + Rg * d * cveff) * T + d * erec
    mol = x1 < 1.0
    cvm = cvmol(lnT)
    # d cveff / d x_k (see cveff_from: cveff is linear in x2..x4 and in x1 up to the branch)
    c1 = np.where(mol, -0.5 * cvm * X + 0.75 * (1.0 + 2.0 * x2) * X + 0.75 * X, 0.75 * X)
    c2 = np.where(mol, 1.5 * x1 * X, 1.5 * X)
    c34 = 0.375 * Y
    dcv = c1 * dx[0] + c2 * dx[1] + c34 * (dx[2] + dx[3])
    dcv = dcv + np.where(mol, 0.5 * dcvmol_dlnT(lnT) * (1.0 - x1) * X, 0.0)
    derec = energy_terms(ek, dx)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        slope = (4.0 * radconst * T3 * T + Rg * d * T * (cveff + dcv) + d * derec) / e
    return e, slope


def erec_cveff_phantom(logd, T, X, Y, ek):
    """get_erec_cveff with both optional outputs: erec, cveff, derecdT, dcveffdlnT (Phantom's)."""
    x, dxp, _ = xion(logd, T, Y, deriv=True)
    erec = energy_terms(ek, x)
    lnT = np.log(T)
    cveff = cveff_from(lnT, x, X, Y)
    derecdT = energy_terms(ek, dxp)
    cveff2 = cveff_from(lnT + DLOG, x, X, Y)
    return erec, cveff, derecdT, (cveff2 - cveff) / DLOG, x, dxp


def imurec_phantom(logd, T, X, Y):
    """get_imurec with dimurecdlnT and dimurecdlnd (Phantom's definitions)."""
    x, dxp, _ = xion(logd, T, Y, deriv=True)
    imu = imurec_from(x, X, Y)
    dlnT = T * ((0.5 * dxp[0] + dxp[1]) * X + 0.25 * (dxp[2] + dxp[3]) * Y)
    x2 = xion(logd + DLOG, T, Y)
    dlnd = (imurec_from(x2, X, Y) - imu) / DLOG
    return imu, dlnT, dlnd, x


def pressure_cs2(d, T, X, Y, ek):
    """(P, cs^2, 1/mu, min fraction) at (d, T): Phantom's pressure and get_cs2 with radiation in u and P."""
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        logd = np.log10(d)
        erec, cveff, derecdT, dcveffdlnT, x, _ = erec_cveff_phantom(logd, T, X, Y, ek)
        imu, dimu_dlnT, dimu_dlnd, _ = imurec_phantom(logd, T, X, Y)
        T3 = T * T * T
        deraddT = 4.0 * radconst * T3 / d
        q = Rg * (imu + dimu_dlnT) + deraddT / 3.0
        cs2 = Rg * (imu + dimu_dlnd) * T + q * q * T / (Rg * (cveff + dcveffdlnT) + deraddT + derecdT)
        p = (Rg * imu * d + radconst * T3 / 3.0) * T
    return p, cs2, imu, x.min(axis=0)


# ---- the temperature solve -----------------------------------------------------------------------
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
    before last.  Converged when the Newton step |d ln T| < rtol (that step is taken) and the energy
    is met (|g| <= FTOL; a tiny step with the energy off is replaced by bisection), or the bracket
    is narrower than rtol and the energy is met at its midpoint (else: no solution, a jump of the fit).  Returns (T, iterations, status): 0 ok, 1 no solution, 2 not
    converged."""
    n = d.shape[0]
    X = np.broadcast_to(np.asarray(X, dtype=float), (n,))
    Y = np.broadcast_to(np.asarray(Y, dtype=float), (n,))
    logd = np.log10(d)
    ek = species_energy(eion, X, Y)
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
        e, s = energy_and_slope(logd[act], d[act], Ta, X[act], Y[act], ek[:, act])
        its[act] += 1
        f = np.log(e) - lnE[act]
        broken = ~np.isfinite(f)  # NaN in the fit (e.g. X=1 fully molecular: 0/0 in cveff)
        lo = np.where(f < 0.0, Ta, tlo[act])
        hi = np.where(f > 0.0, Ta, thi[act])
        with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
            dy = -f / s
        dy = np.where(np.isfinite(dy), dy, -DLNT_MAX)
        small = (np.abs(dy) < rtol) & (np.abs(f) <= FTOL)  # a root meets the energy too
        stalled = (np.abs(dy) < rtol) & ~small
        dyc = np.clip(dy, -DLNT_MAX, DLNT_MAX)
        Tn = Ta * np.exp(dyc)
        two_sided = lo > 0.0
        with np.errstate(invalid="ignore", divide="ignore"):
            bis = stalled | ~((Tn > lo) & (Tn < hi)) | (two_sided & (np.abs(dyc) > 0.5 * np.abs(dy2[act])))
            Tb = np.where(two_sided, np.sqrt(lo * hi), hi * np.exp(-DLNT_MAX))
            narrow = two_sided & (np.log(hi / lo) < rtol)
        bis &= ~small  # a converged Newton step is always taken (|dy| < rtol, so dyc == dy)
        Tn = np.where(bis, Tb, Tn)
        Tn = np.where(Tn < T_MIN, T_MIN, Tn)
        if narrow.any():  # the bracket closed: a root only if the energy is met there (not a jump of the fit)
            en = energy_and_slope(logd[act], d[act], Tn, X[act], Y[act], ek[:, act])[0]
            with np.errstate(invalid="ignore", divide="ignore"):
                jump = narrow & ~small & ~(np.abs(np.log(en) - lnE[act]) <= FTOL)
        else:
            jump = np.zeros(act.size, bool)
        done = (small | (narrow & ~jump)) & ~broken
        nosol = ~done & (((f > 0.0) & (Ta <= T_MIN)) | jump) & ~broken
        dy2[act] = dy1[act]
        dy1[act] = np.log(Tn / Ta)
        T[act], tlo[act], thi[act] = Tn, lo, hi
        status[act[done]] = STATUS_OK
        status[act[nosol]] = STATUS_NOSOL
        act = act[~(done | nosol | broken)]
    return T, its, status


def outputs_numpy(d, T, X, Y, eion):
    """(P, cs^2, 1/mu, smallest fraction) in cgs at the solved T."""
    ek = species_energy(eion, X, Y)
    return pressure_cs2(d, T, X, Y, ek)


# ---- the cold-start guess ------------------------------------------------------------------------
_TABLES: dict = {}


def guess_table_numpy(X, Y, eion):
    """The model's guess table (same grid, same construction) built from this module's energy;
    None where X or Y vary between particles."""
    X = np.asarray(X, dtype=float)
    Y = np.asarray(Y, dtype=float)
    if X.size == 0 or Y.size == 0:
        return None
    x0, y0 = float(X.flat[0]), float(Y.flat[0])
    if (X.size > 1 and np.any(X != x0)) or (Y.size > 1 and np.any(Y != y0)) or not np.isfinite(x0 + y0):
        return None
    key = (x0, y0, tuple(float(e) for e in eion))
    if key not in _TABLES:
        lgd = TABLE_LGD[0] + TABLE_LGD[1] * np.arange(TABLE_LGD[2])
        lgu = TABLE_LGU[0] + TABLE_LGU[1] * np.arange(TABLE_LGU[2])
        lgT = TABLE_LGT[0] + TABLE_LGT[1] * np.arange(TABLE_LGT[2])
        d, T = 10.0 ** lgd, 10.0 ** lgT
        dd, TT = np.meshgrid(d, T, indexing="ij")
        e = internal_energy(dd.ravel(), TT.ravel(), np.full(dd.size, x0), np.full(dd.size, y0),
                            eion).reshape(dd.shape)
        with np.errstate(invalid="ignore", divide="ignore"):
            lu = np.log10(e / d[:, None])
        table = np.full((lgd.size, lgu.size), np.nan)
        for i in range(lgd.size):
            row = lu[i]
            good = np.isfinite(row)
            if good.sum() < 2:
                continue
            mono = np.maximum.accumulate(row[good])
            table[i] = np.interp(lgu, mono, lgT[good] * LN10, left=np.nan, right=np.nan)
        _TABLES[key] = (table, TABLE_LGD[0], TABLE_LGD[1], TABLE_LGU[0], TABLE_LGU[1])
    return _TABLES[key]


def table_guess(d, ucgs, mu, table):
    """The cold-start guess: bilinear interpolation of ln T in ``table`` at (log10 d, log10 u);
    Phantom's min(0.67 u mu/Rg, (u d/a)^0.25) outside it."""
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


# ---- the model -----------------------------------------------------------------------------------
def gasradrec_numpy(state, p) -> dict:
    """eos.f90 case(20) with this module in place of the kernels: the model function's signature and
    result (a test can put it in the registry to run it through compute())."""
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
        T0 = table_guess(d[idx], ucgs[idx], mu[idx], guess_table_numpy(X, Y, eion))
        if tin is not None:
            T0 = np.where(tin > 0.0, tin, T0)
        Ts, it, st = solve_temperature_numpy(d[idx], eint[idx], T0, X[idx], Y[idx], eion, float(p.eos_rtol))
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
        pc, cs2, imu, xmin = outputs_numpy(d[good], T[good], X[good], Y[good], eion)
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
