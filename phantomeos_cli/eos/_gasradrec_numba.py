"""Compiled (numba) version of the ieos 20 temperature solve and outputs.

Same algorithm and the same expressions, in the same order, as the numpy reference
(:func:`.gasradrec.solve_temperature_numpy`, :mod:`._ionization`); the tests hold the two equal.
numpy evaluates every array expression for all four species and both branches, with a temporary
per operation; this per-particle loop does only what each particle needs (see the benchmark in
benchmarks/bench_gasradrec.py).  Compiled once and cached on disk.
"""
from __future__ import annotations

import math

import numba as nb
import numpy as np

from ..constants import Rg, radconst
from . import _ionization as ion

_TE = ion.TANH_EDGE
_TC = ion.TANH_C
_DTC = ion.DTANH_C
_SE = ion.SIGM_EDGE
_LE = np.array(ion.LOGEION)
_AREC = np.array(ion.AREC)
_BREC = np.array(ion.BREC)
_CREC = np.array(ion.CREC)
_DREC = np.array(ion.DREC)
_A1HI = ion.AREC1_HI
_B1HI = ion.BREC1_HI
_EDGE = ion.EDGE
_FREC = ion.FREC
_TROT, _TVIB, _SR, _SV = ion.TROT, ion.TVIB, ion.SIGROT, ion.SIGVIB
_LN10 = ion.LN10
_DLOG = ion.DLOG
_jit = nb.njit(cache=True, fastmath=False, nogil=True, error_model="numpy")  # x/0 -> inf/nan, as Fortran


@_jit
def _rtanh(x):
    if abs(x) >= _TE:
        return math.copysign(1.0, x) - _TC / x
    x2 = x * x
    return (((x2 + 105.0) * x2 + 945.0) * x) / (((x2 + 28.0) * x2 + 63.0) * 15.0)


@_jit
def _pade_dtanh(x2):
    b = (x2 + 28.0) * x2 + 63.0
    return ((((x2 - 21.0) * x2 + 420.0) * x2 - 6615.0) * x2 + 59535.0) / (15.0 * (b * b))


@_jit
def _sigm(x):
    if abs(x) >= _SE:
        return math.copysign(1.0, x)
    x2 = x * x
    a = 1.01892853 + (0.61598944 + 0.12291505 * x2) * x2
    b = 1.0 + (0.481799 + 0.480846 * x2) * x2
    return x * a / b


@_jit
def _dsigm(x):
    if abs(x) >= _SE:
        return 0.0
    x2 = x * x
    a = 1.01892853 + (0.61598944 + 0.12291505 * x2) * x2
    b = 1.0 + (0.481799 + 0.480846 * x2) * x2
    da = (2.0 * 0.61598944 + 4.0 * 0.12291505 * x2) * x
    db = (2.0 * 0.481799 + 4.0 * 0.480846 * x2) * x
    return (a + x * da) / b - x * a * db / (b * b)


@_jit
def _cvmol(lnT):
    return 0.5 * (_sigm((lnT - _TROT) / _SR) + _sigm((lnT - _TVIB) / _SV) + 5.0)


@_jit
def _dcvmol(lnT):
    return 0.5 * (_dsigm((lnT - _TROT) / _SR) / _SR + _dsigm((lnT - _TVIB) / _SV) / _SV)


@_jit
def _xion(logd, T, Y, mode, x, dxp, dxe):
    """Fill x (fractions); mode 1 also Phantom's dxion (dxp), mode 2 also exact dx/dlnT (dxe)."""
    logT = math.log10(T)
    lq = logd if logd > -14.0 else -14.0
    logQ = lq - 2.0 * logT + 12.0
    yfac = 1.0 - _FREC * Y
    low = logd < _EDGE
    for k in range(4):
        if k == 0:
            a = _AREC[0] if low else _A1HI
            b = _BREC[0] if low else _B1HI
            ttra = a * _LE[0] + b * logQ
        else:
            b = _BREC[k]
            ttra = yfac * _AREC[k] * _LE[k] + b * logQ
        onedq = 1.0 + _DREC[k] * logQ
        width = ttra * _CREC[k] * onedq
        dlt = logT - ttra
        arg = dlt / width
        x[k] = 0.5 * (_rtanh(arg) + 1.0)
        if mode > 0:
            num = width * (1.0 + 2.0 * b) + 2.0 * _CREC[k] * dlt * (b * onedq + _DREC[k] * ttra)
            x2 = arg * arg
            edge = abs(arg) >= _TE
            if mode == 1:
                dt = _DTC / x2 if edge else _pade_dtanh(x2)
                dxp[k] = num / (2.0 * T * width * width) * dt
            else:
                dt = _TC / x2 if edge else _pade_dtanh(x2)
                dxe[k] = num / (width * width) * dt * (0.5 / _LN10)


@_jit
def _cveff(lnT, x, X, Y):
    x1 = x[0]
    if x1 < 1.0:
        xmol = (1.0 - x1) * X
        xbar = x1 * X / (1.0 - xmol)
        ybar = Y / (1.0 - xmol)
        imup = 0.5 * (1.0 + 2.0 * x[1]) * xbar + 0.25 * (x[2] + x[3] - 1.0) * ybar + 0.5
        return _cvmol(lnT) / 2.0 * xmol + 1.5 * imup * (1.0 - xmol)
    imup = 0.5 * (x1 + 2.0 * x[1]) * X + 0.25 * (x[2] + x[3] - 1.0) * Y + 0.5
    return 1.5 * imup


@_jit
def _esum(ek, x):
    return ((ek[0] * x[0] + ek[1] * x[1]) + ek[2] * x[2]) + ek[3] * x[3]


@_jit
def _imurec(x, X, Y):
    return (0.5 * x[0] + x[1]) * X + 0.25 * (x[2] + x[3] - 1.0) * Y + 0.5


@_jit
def _energy_slope(logd, d, T, X, Y, ek, x, dx, scratch):
    _xion(logd, T, Y, 2, x, scratch, dx)
    lnT = math.log(T)
    x1, x2 = x[0], x[1]
    erec = _esum(ek, x)
    cveff = _cveff(lnT, x, X, Y)
    T3 = T * T * T
    e = (radconst * T3 + Rg * d * cveff) * T + d * erec
    if x1 < 1.0:
        cvm = _cvmol(lnT)
        c1 = -0.5 * cvm * X + 0.75 * (1.0 + 2.0 * x2) * X + 0.75 * X
        c2 = 1.5 * x1 * X
    else:
        c1 = 0.75 * X
        c2 = 1.5 * X
    c34 = 0.375 * Y
    dcv = c1 * dx[0] + c2 * dx[1] + c34 * (dx[2] + dx[3])
    if x1 < 1.0:
        dcv = dcv + 0.5 * _dcvmol(lnT) * (1.0 - x1) * X
    derec = _esum(ek, dx)
    slope = (4.0 * radconst * T3 * T + Rg * d * T * (cveff + dcv) + d * derec) / e
    return e, slope


@_jit
def _solve(d, eint, T0, X, Y, eion, rtol, maxiter, tmin, dmax, cvmin, Tout, its, status):
    n = d.shape[0]
    x = np.empty(4)
    dx = np.empty(4)
    scratch = np.empty(4)
    ek = np.empty(4)
    for i in range(n):
        di = d[i]
        Xi = X[i]
        Yi = Y[i]
        ek[0] = eion[0] * Xi * 0.5
        ek[1] = eion[1] * Xi
        ek[2] = eion[2] * Yi * 0.25
        ek[3] = eion[3] * Yi * 0.25
        logd = math.log10(di)
        lnE = math.log(eint[i])
        hi = min((eint[i] / radconst) ** 0.25, eint[i] / (Rg * di * cvmin))
        lo = 0.0
        T = T0[i]
        if not (T > 0.0 and T < hi):
            T = hi
        if not (T > tmin):
            T = tmin
        dy1 = math.inf
        dy2 = math.inf
        st = 2
        it = 0
        while it < maxiter:
            it += 1
            e, s = _energy_slope(logd, di, T, Xi, Yi, ek, x, dx, scratch)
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
            if abs(dy) < rtol:
                T = T * math.exp(dy)
                st = 0
                break
            dyc = min(max(dy, -dmax), dmax)
            Tn = T * math.exp(dyc)
            two = lo > 0.0
            if not (Tn > lo and Tn < hi) or (two and abs(dyc) > 0.5 * abs(dy2)):
                Tn = math.sqrt(lo * hi) if two else hi * math.exp(-dmax)
            if two and math.log(hi / lo) < rtol:
                T = Tn if Tn > tmin else tmin
                st = 0
                break
            if f > 0.0 and T <= tmin:
                st = 1
                break
            if Tn < tmin:
                Tn = tmin
            dy2 = dy1
            dy1 = math.log(Tn / T)
            T = Tn
        Tout[i] = T
        its[i] = it
        status[i] = st


def solve_temperature(d, eint, T0, X, Y, eion, rtol, maxiter):
    from .gasradrec import CVEFF_MIN, DLNT_MAX, T_MIN

    n = d.shape[0]
    T = np.empty(n)
    its = np.zeros(n, dtype=np.int64)
    st = np.empty(n, dtype=np.int8)
    X = np.ascontiguousarray(np.broadcast_to(np.asarray(X, dtype=float), (n,)))
    Y = np.ascontiguousarray(np.broadcast_to(np.asarray(Y, dtype=float), (n,)))
    _solve(np.ascontiguousarray(d), np.ascontiguousarray(eint), np.ascontiguousarray(T0, dtype=float), X, Y,
           np.asarray(eion, dtype=float), float(rtol), int(maxiter), T_MIN, DLNT_MAX, CVEFF_MIN, T, its, st)
    return T, its, st


@_jit
def _outputs(d, T, X, Y, eion, p, cs2, imu, xmin):
    x = np.empty(4)
    dxp = np.empty(4)
    dxe = np.empty(4)
    x2 = np.empty(4)
    ek = np.empty(4)
    for i in range(d.shape[0]):
        di, Ti, Xi, Yi = d[i], T[i], X[i], Y[i]
        ek[0] = eion[0] * Xi * 0.5
        ek[1] = eion[1] * Xi
        ek[2] = eion[2] * Yi * 0.25
        ek[3] = eion[3] * Yi * 0.25
        logd = math.log10(di)
        _xion(logd, Ti, Yi, 1, x, dxp, dxe)
        lnT = math.log(Ti)
        cveff = _cveff(lnT, x, Xi, Yi)
        derecdT = _esum(ek, dxp)
        dcv = (_cveff(lnT + _DLOG, x, Xi, Yi) - cveff) / _DLOG
        im = _imurec(x, Xi, Yi)
        dimu_dlnT = Ti * ((0.5 * dxp[0] + dxp[1]) * Xi + 0.25 * (dxp[2] + dxp[3]) * Yi)
        _xion(logd + _DLOG, Ti, Yi, 0, x2, dxp, dxe)
        dimu_dlnd = (_imurec(x2, Xi, Yi) - im) / _DLOG
        T3 = Ti * Ti * Ti
        deraddT = 4.0 * radconst * T3 / di
        q = Rg * (im + dimu_dlnT) + deraddT / 3.0
        cs2[i] = Rg * (im + dimu_dlnd) * Ti + q * q * Ti / (Rg * (cveff + dcv) + deraddT + derecdT)
        p[i] = (Rg * im * di + radconst * T3 / 3.0) * Ti
        imu[i] = im
        xmin[i] = min(min(x[0], x[1]), min(x[2], x[3]))


def pressure_cs2(d, T, X, Y, eion):
    n = d.shape[0]
    out = [np.empty(n) for _ in range(4)]
    X = np.ascontiguousarray(np.broadcast_to(np.asarray(X, dtype=float), (n,)))
    Y = np.ascontiguousarray(np.broadcast_to(np.asarray(Y, dtype=float), (n,)))
    _outputs(np.ascontiguousarray(d), np.ascontiguousarray(T), X, Y, np.asarray(eion, dtype=float), *out)
    return tuple(out)
