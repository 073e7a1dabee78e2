"""ieos 20's ionisation state from HORMONE's fit, as Phantom's ``ionization_mod`` gives it (cgs):
``get_xion(log10 rho, T, Y, xion)`` -> x_H2 = 1 - xion(1), x_HII = xion(2), x_HeII = xion(3) - xion(4),
x_HeIII = xion(4); ``get_erec_components(log10 rho, T, X, Y, erec)`` summed -> e_rec [erg/g].

The fit itself is not restated here: the per-species fraction is the kernel ieos 20's solve uses
(:func:`phantomeos_cli.eos.gasradrec.kernels._xonly`) with the constants of
:mod:`phantomeos_cli.eos.gasradrec.ionization`; this module only feeds it Phantom's arguments, with
log10 T from ``log10`` (the solve's own log(T)/ln 10 differs by an ulp).  Kept quirks: the H2 fit
switches coefficients at log10 rho = -9.4 (arec1/brec1 test log10 rho itself, not max(-14, .)), so x_H2
jumps there; the fit is tuned for -6 < logQ < -3.5 (logQ = max(-14, log10 rho) - 2 log10 T + 12) and
is evaluated as Phantom does outside it (the caller flags those particles); irecomb zeroes the
energies, never the fractions, so e_rec = 0 for irecomb 3.
"""
from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from ..backend import kernel
from ..gasradrec import ionization as ion
from ..gasradrec.kernels import _xonly

_LE0, _LE1, _LE2, _LE3 = ion.LOGEION
_A0LO, _A1, _A2, _A3 = ion.AREC
_A0HI = ion.AREC1_HI
_B0LO = ion.BREC[0]
_B0HI = ion.BREC1_HI
_BR = ion.BREC[1]
_C0, _C1, _C2, _C3 = ion.CREC
_D0, _D1, _D2, _D3 = ion.DREC
_EDGE = ion.EDGE
_FREC = ion.FREC
#: get_erec_cveff's stated validity range of logQ
LOGQ_VALID = (-6.0, -3.5)


@kernel
def xion_cgs(dens, temp, X, Y, eion, want_erec, xh2, xhii, xheii, xheiii, erec, logq):
    """Fill the fractions, e_rec (when want_erec) and logQ for every particle; X, Y may be length 1."""
    xs = 0 if X.shape[0] == 1 else 1
    ys = 0 if Y.shape[0] == 1 else 1
    for i in range(dens.shape[0]):
        x = X[i * xs]
        y = Y[i * ys]
        logd = math.log10(dens[i])
        logT = math.log10(temp[i])
        lq = logd if logd > -14.0 else -14.0
        logQ = lq - 2.0 * logT + 12.0
        yfac = 1.0 - _FREC * y
        if logd < _EDGE:
            b0, bb0 = _A0LO * _LE0, _B0LO
        else:
            b0, bb0 = _A0HI * _LE0, _B0HI
        x1 = _xonly(logT, logQ, b0, bb0, _C0, _D0)
        x2 = _xonly(logT, logQ, yfac * _A1 * _LE1, _BR, _C1, _D1)
        x3 = _xonly(logT, logQ, yfac * _A2 * _LE2, _BR, _C2, _D2)
        x4 = _xonly(logT, logQ, yfac * _A3 * _LE3, _BR, _C3, _D3)
        xh2[i] = 1.0 - x1
        xhii[i] = x2
        xheii[i] = x3 - x4
        xheiii[i] = x4
        logq[i] = logQ
        if want_erec:
            e0 = eion[0] * x * 0.5
            e1 = eion[1] * x
            e2 = eion[2] * y * 0.25
            e3 = eion[3] * y * 0.25
            erec[i] = ((e0 * x1 + e1 * x2) + e2 * x3) + e3 * x4
        else:
            erec[i] = math.nan


def xion(dens_cgs: ArrayLike, temp: ArrayLike, X: ArrayLike, Y: ArrayLike, irecomb: int = 0,
         erec: bool = True) -> dict:
    """{'x_H2', 'x_HII', 'x_HeII', 'x_HeIII', 'e_rec' [erg/g], 'logQ'} for rho [g/cm^3], T [K],
    X and Y = 1 - X - Z (scalars or per-particle) and ieos 20's irecomb."""
    d = np.ascontiguousarray(np.atleast_1d(dens_cgs), dtype=np.float64)
    t = np.ascontiguousarray(np.broadcast_to(np.asarray(temp, dtype=np.float64), d.shape))
    out = [np.empty(d.shape[0]) for _ in range(6)]
    eion = tuple(float(e) for e in ion.eion_for(int(irecomb)))
    xion_cgs(d, t, np.ascontiguousarray(np.atleast_1d(np.asarray(X, dtype=np.float64))),
             np.ascontiguousarray(np.atleast_1d(np.asarray(Y, dtype=np.float64))), eion, bool(erec), *out)
    return dict(zip(("x_H2", "x_HII", "x_HeII", "x_HeIII", "e_rec", "logQ"), out))
