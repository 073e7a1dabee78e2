"""The kernel of the ieos 10 table lookup, the only run-time path: Phantom's getvalue_mesa one
particle at a time (no fastmath, so the operation order and rounding are Phantom's).

The numpy re-statement (tests/oracles/mesa.py) is the tests' oracle; tests/test_mesa.py checks the
two agree.  x/0 follows the numpy error model (inf/NaN) like every kernel: a table with a
repeated axis value would have raised ZeroDivisionError before; no valid table divides by zero.
"""
from __future__ import annotations

import math

import numpy as np

from ..backend import kernel

_INT_MIN = -2147483648.0


@kernel(inline=True)
def _cell(x, n):
    t = math.trunc(x) if (x > _INT_MIN - 1.0) and (x < -_INT_MIN) else _INT_MIN  # NaN -> INT_MIN
    i = 1 + int(t)
    if i < 1:
        i = 1
    if i > n - 1:
        i = n - 1
    return i


@kernel(inline=True)
def _spline(y0, y1, y2, y3, x0, x1, x2, x3, tt):
    k2 = (y3 - y1) / (x3 - x1)
    k1 = (y2 - y0) / (x2 - x0)
    h = x2 - x1
    dy = y2 - y1
    as_ = k1 * h - dy
    bs = -(k2 * h) + dy
    omt = 1.0 - tt
    return (omt * y1 + tt * y2) + (tt * omt) * (as_ * omt + bs * tt)


@kernel
def lookup_kernel(data, logE, logV, rho_cgs, u_cgs, out, interior, beyond):
    """data (ne, nv, 4) logP, logPgas, logT, Gamma1; out (n, 4) <- P, Pgas, T [cgs, K], Gamma1."""
    NE = logE.size
    NV = logV.size
    dE = logE[1] - logE[0]
    dV = logV[1] - logV[0]
    yy = np.empty(4)
    for p in range(rho_cgs.size):
        loge = math.log10(u_cgs[p]) if u_cgs[p] > 0.0 else (-math.inf if u_cgs[p] == 0.0 else math.nan)
        lr = math.log10(rho_cgs[p]) if rho_cgs[p] > 0.0 else (-math.inf if rho_cgs[p] == 0.0 else math.nan)
        logv = (20.0 + lr) - 0.7 * loge
        ne = _cell((loge - logE[0]) / dE, NE)
        nv = _cell((logv - logV[0]) / dV, NV)
        i = ne - 1
        j = nv - 1
        inside = (ne > 1) and (nv > 1) and (ne < NE - 1) and (nv < NV - 1)
        interior[p] = inside
        beyond[p] = (loge < logE[0]) or (loge > logE[NE - 1]) or (logv < logV[0]) or (logv > logV[NV - 1])
        if inside:
            x0, x1, x2, x3 = logE[i - 1], logE[i], logE[i + 1], logE[i + 2]
            tte = (loge - x1) / dE
            v0, v1, v2, v3 = logV[j - 1], logV[j], logV[j + 1], logV[j + 2]
            ttv = (logv - v1) / dV
            for c in range(4):
                for b in range(4):
                    jj = j + b - 1
                    yy[b] = _spline(data[i - 1, jj, c], data[i, jj, c], data[i + 1, jj, c], data[i + 2, jj, c],
                                    x0, x1, x2, x3, tte)
                out[p, c] = _spline(yy[0], yy[1], yy[2], yy[3], v0, v1, v2, v3, ttv)
        else:
            de = (loge - logE[i]) / dE
            dv = (logv - logV[j]) / dV
            for c in range(4):
                out[p, c] = ((((1.0 - de) * (1.0 - dv)) * data[i, j, c] + (de * (1.0 - dv)) * data[i + 1, j, c])
                             + ((1.0 - de) * dv) * data[i, j + 1, c]) + (de * dv) * data[i + 1, j + 1, c]
        for c in range(3):
            out[p, c] = 10.0 ** out[p, c]


@kernel
def lookup_column_kernel(data, logE, logV, rho_cgs, u_cgs, out):
    """One column (data (ne, nv), stored as log10) looked up as :func:`lookup_kernel` does, then 10**:
    getvalue_mesa(rho, eint, 9, .) for the entropy column (Phantom exponentiates ivout 9 too)."""
    NE = logE.size
    NV = logV.size
    dE = logE[1] - logE[0]
    dV = logV[1] - logV[0]
    yy = np.empty(4)
    for p in range(rho_cgs.size):
        loge = math.log10(u_cgs[p]) if u_cgs[p] > 0.0 else (-math.inf if u_cgs[p] == 0.0 else math.nan)
        lr = math.log10(rho_cgs[p]) if rho_cgs[p] > 0.0 else (-math.inf if rho_cgs[p] == 0.0 else math.nan)
        logv = (20.0 + lr) - 0.7 * loge
        ne = _cell((loge - logE[0]) / dE, NE)
        nv = _cell((logv - logV[0]) / dV, NV)
        i = ne - 1
        j = nv - 1
        if (ne > 1) and (nv > 1) and (ne < NE - 1) and (nv < NV - 1):
            x0, x1, x2, x3 = logE[i - 1], logE[i], logE[i + 1], logE[i + 2]
            tte = (loge - x1) / dE
            v0, v1, v2, v3 = logV[j - 1], logV[j], logV[j + 1], logV[j + 2]
            ttv = (logv - v1) / dV
            for b in range(4):
                jj = j + b - 1
                yy[b] = _spline(data[i - 1, jj], data[i, jj], data[i + 1, jj], data[i + 2, jj], x0, x1, x2, x3, tte)
            v = _spline(yy[0], yy[1], yy[2], yy[3], v0, v1, v2, v3, ttv)
        else:
            de = (loge - logE[i]) / dE
            dv = (logv - logV[j]) / dV
            v = ((((1.0 - de) * (1.0 - dv)) * data[i, j] + (de * (1.0 - dv)) * data[i + 1, j])
                 + ((1.0 - de) * dv) * data[i, j + 1]) + (de * dv) * data[i + 1, j + 1]
        out[p] = 10.0 ** v
