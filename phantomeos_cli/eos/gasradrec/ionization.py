"""HORMONE's fitted ionisation model (Phantom's ``ionization_mod``), vectorised with numpy.

Everything here is cgs.  The four "species" are, in Phantom's order, H2 dissociation, H
ionisation, He first and He second ionisation; per-species quantities are stacked as (4, N)
arrays.  The ionised fraction of species k is ``0.5*(rapid_tanh(arg_k) + 1)`` with
``arg_k = (log10 T - Ttra_k)/width_k``, where the transition temperature and width depend on
``logQ = max(-14, log10 rho) - 2 log10 T + 12`` (Hirai et al. 2020, appendix C).

Phantom's quirks kept on purpose (they define its answers):

* ``rapid_tanh`` is a [7/6] rational approximation, glued at ``tanh_edge`` (found by one
  Newton step from 3.646738: Phantom's loop ``do while (corr/x > tol)`` stops as soon as the
  correction is negative) to ``sign(1,x) - tanh_c/x``; tanh_c is ~2e-15, not 0, so a saturated
  fraction is ~1e-15/|arg|, never exactly 0 or 1.
* ``rapid_sigm`` (molecular-hydrogen heat capacity) is a rational fit, not x/(1+|x|^n)^(1/n).
* ``dxion`` (Phantom's dx/dT, used by its sound speed and by its Newton iteration) lacks the
  1/ln(10) of d(log10 T)/dT; ``dcveffdlnT`` is a forward difference in ln T with
  ``dlog = 1e-4`` holding the fractions fixed; ``dimurecdlnd`` a forward difference in
  *log10* rho, divided by the same dlog.  :func:`cs2` reproduces all of that.
* irecomb zeroes eion(1), eion(1:2) or eion(1:4) *after* logeion has been computed, so the
  transition temperatures never change with irecomb, only the energies.

For the temperature solve we also need the *true* derivative of the energy, see
:func:`energy_and_slope`.  Expressions are written in Fortran's evaluation order (left to right,
no re-association, integer powers as products) so that values agree with gfortran to round-off.
"""
from __future__ import annotations

import math

import numpy as np

from ...constants import Rg, radconst

LN10 = math.log(10.0)

# ---- fit constants (ionization_setup) ------------------------------------------------------
EION0 = (4.36e12, 1.312e13, 2.3723e13, 5.2505e13)  # [erg/mol]: H2, HI, HeI, HeII
LOGEION = tuple(math.log10(e / Rg) for e in EION0)  # computed before irecomb zeroes any eion
FREC = 0.005
AREC = (math.log10(3500.0) / LOGEION[0], 0.821, 0.829, 0.846)  # arec1c(1) for H2 at logd < edge
AREC1_HI = 0.753  # arec1c(2): H2 at logd >= edge
BREC = (0.0, 0.055, 0.055, 0.055)  # brec1c(1)=0 for H2 at logd < edge
BREC1_HI = 0.055  # brec1c(2)
CREC = (0.02, 0.025, 0.015, 0.015)
DREC = (0.05, 0.05, 0.05, 0.05)
EDGE = -9.4  # log10(rho) switching the H2 fit
TROT = math.log(130.0)
TVIB = math.log(2000.0)
SIGROT = 0.7
SIGVIB = 0.7
SIGM_EDGE = 1.43713233658279
DLOG = 1.0e-4


def _solve_tanh_edge() -> float:
    """Phantom's solve_tanh_edge, including its loop test (stops once corr/x <= 1e-16)."""
    x = 3.646738
    corr = math.inf
    while corr / x > 1.0e-16:
        x2 = x * x
        num = 1.0 - (((x2 + 105.0) * x2 + 945.0) * x) / (((x2 + 28.0) * x2 + 63.0) * 15.0)
        b = (x2 + 28.0) * x2 + 63.0
        den = -((((x2 - 21.0) * x2 + 420.0) * x2 - 6615.0) * x2 + 59535.0) / (15.0 * (b * b))
        corr = num / den
        x = x - corr
    return x


TANH_EDGE = _solve_tanh_edge()
_x = TANH_EDGE
TANH_C = _x * (1.0 - ((_x * _x + 105.0) * _x * _x + 945.0) * _x / (((_x * _x + 28.0) * _x * _x + 63.0) * 15.0))
_b = (_x * _x + 28.0) * _x * _x + 63.0
DTANH_C = _x * _x * ((((_x * _x - 21.0) * _x * _x + 420.0) * _x * _x - 6615.0) * _x * _x + 59535.0) / (15.0 * (_b * _b))
del _x, _b


def eion_for(irecomb: int) -> np.ndarray:
    """eion(1:4) after init_eos_gasradrec: irecomb 1 drops H2, 2 drops H2+H, 3 drops all."""
    e = np.array(EION0, dtype=float)
    if irecomb == 1:
        e[0] = 0.0
    elif irecomb == 2:
        e[:2] = 0.0
    elif irecomb == 3:
        e[:] = 0.0
    elif irecomb != 0:
        raise ValueError(f"irecomb must be 0..3 (Phantom's init_eos sets ierr=1), got {irecomb}")
    return e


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
