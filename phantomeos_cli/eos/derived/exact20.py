"""ieos 20's sound speed and gamma from the exact derivatives of HORMONE's fit (opt-in: ``sound_speed_exact``,
``gamma_exact``); the default ``sound_speed``/``gamma`` stay Phantom's.

Phantom's cs^2 (eos_gasradrec) combines dxion (its dx/dT, without the 1/ln 10 of d log10 T/dT), a forward
difference of cveff in ln T (dlog = 1e-4, fractions held fixed) and one of 1/mu in log10 rho.  Here the same fit
(:mod:`phantomeos_cli.eos.gasradrec.ionization`: its constants, rational tanh and sigmoid, the H2 switch at
log10 rho = -9.4) is differentiated exactly by the complex step: P(rho, T) = (Rg rho/mu + a T^3/3) T and
u(rho, T) = (a T^4 + Rg rho cveff T + rho e_rec)/rho are evaluated at T + i h and rho + i h (h = 1e-20 of the
value), so dP/dT = Im P/h etc. to round-off, with no cancellation; then

    cs^2 = (dP/drho)_T + T (dP/dT)_rho^2 / (rho^2 (du/dT)_rho),   gamma = cs^2 rho / P,

at the temperature ieos 20's solve found.  The branches of the fit (saturated tanh, sigmoid, x_H2 = 0) are taken
on the real part, as the real evaluation takes them.  tests/test_derived.py holds both against mpmath (40 digits).
"""
from __future__ import annotations

import cmath
import math

import numpy as np
from numpy.typing import ArrayLike

from ...constants import Rg, radconst
from ..backend import kernel
from ..gasradrec import ionization as ion

_TE, _TC, _SE = ion.TANH_EDGE, ion.TANH_C, ion.SIGM_EDGE
_LE = ion.LOGEION
_A, _A0HI, _B0HI, _BR = ion.AREC, ion.AREC1_HI, ion.BREC1_HI, ion.BREC[1]
_C, _D = ion.CREC, ion.DREC
_EDGE, _FREC, _LN10 = ion.EDGE, ion.FREC, ion.LN10
_TROT, _TVIB, _SR, _SV = ion.TROT, ion.TVIB, ion.SIGROT, ion.SIGVIB
STEP = 1e-20


@kernel(inline=True)
def _ctanh(x):
    if abs(x.real) >= _TE:
        return math.copysign(1.0, x.real) - _TC / x
    x2 = x * x
    return (((x2 + 105.0) * x2 + 945.0) * x) / (((x2 + 28.0) * x2 + 63.0) * 15.0)


@kernel(inline=True)
def _csigm(x):
    if abs(x.real) >= _SE:
        return complex(math.copysign(1.0, x.real), 0.0)
    x2 = x * x
    return x * (1.01892853 + (0.61598944 + 0.12291505 * x2) * x2) / (1.0 + (0.481799 + 0.480846 * x2) * x2)


@kernel(inline=True)
def _frac(logT, logQ, base, b, c, dr):
    ttra = base + b * logQ
    width = ttra * c * (1.0 + dr * logQ)
    return 0.5 * (_ctanh((logT - ttra) / width) + 1.0)


@kernel
def _pu(d, T, X, Y, e0, e1, e2, e3):
    """(P, u) for complex rho [g/cm^3] and T [K] (cgs)."""
    logd = cmath.log(d) / _LN10
    lnT = cmath.log(T)
    logT = lnT / _LN10
    lq = logd if logd.real > -14.0 else complex(-14.0, 0.0)
    logQ = lq - 2.0 * logT + 12.0
    yfac = 1.0 - _FREC * Y
    if logd.real < _EDGE:
        b0, bb0 = _A[0] * _LE[0], 0.0
    else:
        b0, bb0 = _A0HI * _LE[0], _B0HI
    x1 = _frac(logT, logQ, b0, bb0, _C[0], _D[0])
    x2 = _frac(logT, logQ, yfac * _A[1] * _LE[1], _BR, _C[1], _D[1])
    x3 = _frac(logT, logQ, yfac * _A[2] * _LE[2], _BR, _C[2], _D[2])
    x4 = _frac(logT, logQ, yfac * _A[3] * _LE[3], _BR, _C[3], _D[3])
    erec = e0 * x1 + e1 * x2 + e2 * x3 + e3 * x4
    if x1.real < 1.0:
        cvm = 0.5 * (_csigm((lnT - _TROT) / _SR) + _csigm((lnT - _TVIB) / _SV) + 5.0)
        xmol = (1.0 - x1) * X
        xbar = x1 * X / (1.0 - xmol)
        ybar = Y / (1.0 - xmol)
        imup = 0.5 * (1.0 + 2.0 * x2) * xbar + 0.25 * (x3 + x4 - 1.0) * ybar + 0.5
        cveff = cvm / 2.0 * xmol + 1.5 * imup * (1.0 - xmol)
    else:
        cveff = 1.5 * (0.5 * (x1 + 2.0 * x2) * X + 0.25 * (x3 + x4 - 1.0) * Y + 0.5)
    imu = (0.5 * x1 + x2) * X + 0.25 * (x3 + x4 - 1.0) * Y + 0.5
    T3 = T * T * T
    P = (Rg * imu * d + radconst * T3 / 3.0) * T
    u = ((radconst * T3 + Rg * d * cveff) * T + d * erec) / d
    return P, u


@kernel
def exact_cs2_gamma(d, T, X, Y, eion, cs2, gam):
    """Exact cs^2 [cm^2/s^2] and gamma for arrays rho [g/cm^3], T [K]; X, Y may be length 1."""
    xs = 0 if X.shape[0] == 1 else 1
    ys = 0 if Y.shape[0] == 1 else 1
    for i in range(d.shape[0]):
        x = X[i * xs]
        y = Y[i * ys]
        e0 = eion[0] * x * 0.5
        e1 = eion[1] * x
        e2 = eion[2] * y * 0.25
        e3 = eion[3] * y * 0.25
        di = d[i]
        ti = T[i]
        if not (di > 0.0 and ti > 0.0 and math.isfinite(di) and math.isfinite(ti)):
            cs2[i] = math.nan
            gam[i] = math.nan
            continue
        ht = STEP * ti
        hd = STEP * di
        p0, _ = _pu(complex(di, 0.0), complex(ti, 0.0), x, y, e0, e1, e2, e3)
        pt, ut = _pu(complex(di, 0.0), complex(ti, ht), x, y, e0, e1, e2, e3)
        pd, _ = _pu(complex(di, hd), complex(ti, 0.0), x, y, e0, e1, e2, e3)
        dPdT = pt.imag / ht
        dudT = ut.imag / ht
        dPdd = pd.imag / hd
        c2 = dPdd + ti * dPdT * dPdT / (di * di * dudT)
        cs2[i] = c2
        gam[i] = c2 * di / p0.real


def exact(rho_cgs: ArrayLike, T: ArrayLike, X: ArrayLike, Y: ArrayLike, irecomb: int) -> tuple[np.ndarray, np.ndarray]:
    """(cs^2 [cm^2/s^2], gamma) of ieos 20's fit with exact derivatives, at (rho, T)."""
    d = np.ascontiguousarray(rho_cgs, dtype=np.float64)
    t = np.ascontiguousarray(T, dtype=np.float64)
    cs2, gam = np.empty(d.shape[0]), np.empty(d.shape[0])
    exact_cs2_gamma(d, t, np.ascontiguousarray(np.atleast_1d(np.asarray(X, dtype=np.float64))),
                    np.ascontiguousarray(np.atleast_1d(np.asarray(Y, dtype=np.float64))),
                    tuple(float(e) for e in ion.eion_for(int(irecomb))), cs2, gam)
    return cs2, gam
