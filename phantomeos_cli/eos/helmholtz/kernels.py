"""The kernels of ieos 15, the only run-time path: Phantom's T-from-u Newton iteration with the
biquintic/bicubic Hermite table evaluation (:func:`solve`), and the evaluation at given (rho, T)
(:func:`pres_sound`), one particle at a time.

Phantom's ``eos_helmholtz_compute_pres_sound`` operation for operation: no fastmath (so no
reassociation and no FMA contraction), powers with real exponents, log10, log and sqrt through the
C library as gfortran calls them.  A numpy re-statement lives in tests/oracles/helmholtz.py (layers
free_energy/cubic -> pres_sound -> solve_temperature); tests/test_helmholtz.py holds kernel ==
oracle bit for bit.

The table values a cell needs are packed per cell (36 free-energy values in Phantom's h5 order, then
the 16 dpdf values in its h3 order), so that one evaluation reads one contiguous 416-byte block.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from ... import constants as K
from ..backend import kernel
from ..registry import read_only
from .physics import A1, A2, ASOLI3, B1, B2, C1, C2, D1, E1, ESQU, FORTH, KERGAVO, LIGHT2, SIONCON, THIRD

if TYPE_CHECKING:
    from .table import HelmTable

_KB = K.kboltz
_NA = K.avogadro
_PI = K.pi
_C = K.c
_INT_LIMIT = 2147483648.0


@kernel(inline=True)
def _cell(x, lo, stepi, n):
    """0-based cell: Fortran int() (truncation; nan/inf/huge -> INT_MIN) + 1, clamped to 1..n-1."""
    v = (math.log10(x) - lo) * stepi
    if v > -_INT_LIMIT and v < _INT_LIMIT:
        k = int(v) + 1
    else:
        k = -2147483647
    if k > n - 1:
        k = n - 1
    if k < 1:
        k = 1
    return k - 1


@kernel(inline=True)
def _h5(q, c, w0t, w1t, w2t, w0mt, w1mt, w2mt, w0d, w1d, w2d, w0md, w1md, w2md):
    """Phantom's biquintic sum over the 36 corner values of cell c, left to right in its order."""
    return (q[c, 0] * w0d * w0t
            + q[c, 1] * w0md * w0t
            + q[c, 2] * w0d * w0mt
            + q[c, 3] * w0md * w0mt
            + q[c, 4] * w0d * w1t
            + q[c, 5] * w0md * w1t
            + q[c, 6] * w0d * w1mt
            + q[c, 7] * w0md * w1mt
            + q[c, 8] * w0d * w2t
            + q[c, 9] * w0md * w2t
            + q[c, 10] * w0d * w2mt
            + q[c, 11] * w0md * w2mt
            + q[c, 12] * w1d * w0t
            + q[c, 13] * w1md * w0t
            + q[c, 14] * w1d * w0mt
            + q[c, 15] * w1md * w0mt
            + q[c, 16] * w2d * w0t
            + q[c, 17] * w2md * w0t
            + q[c, 18] * w2d * w0mt
            + q[c, 19] * w2md * w0mt
            + q[c, 20] * w1d * w1t
            + q[c, 21] * w1md * w1t
            + q[c, 22] * w1d * w1mt
            + q[c, 23] * w1md * w1mt
            + q[c, 24] * w2d * w1t
            + q[c, 25] * w2md * w1t
            + q[c, 26] * w2d * w1mt
            + q[c, 27] * w2md * w1mt
            + q[c, 28] * w1d * w2t
            + q[c, 29] * w1md * w2t
            + q[c, 30] * w1d * w2mt
            + q[c, 31] * w1md * w2mt
            + q[c, 32] * w2d * w2t
            + q[c, 33] * w2md * w2t
            + q[c, 34] * w2d * w2mt
            + q[c, 35] * w2md * w2mt)


@kernel(inline=True)
def _h3(q, c, w0t, w1t, w0mt, w1mt, w0d, w1d, w0md, w1md):
    """Phantom's bicubic sum over the 16 corner values of cell c, left to right in its order."""
    return (q[c, 0] * w0d * w0t
            + q[c, 1] * w0md * w0t
            + q[c, 2] * w0d * w0mt
            + q[c, 3] * w0md * w0mt
            + q[c, 4] * w0d * w1t
            + q[c, 5] * w0md * w1t
            + q[c, 6] * w0d * w1mt
            + q[c, 7] * w0md * w1mt
            + q[c, 8] * w1d * w0t
            + q[c, 9] * w1md * w0t
            + q[c, 10] * w1d * w0mt
            + q[c, 11] * w1md * w0mt
            + q[c, 12] * w1d * w1t
            + q[c, 13] * w1md * w1t
            + q[c, 14] * w1d * w1mt
            + q[c, 15] * w1md * w1mt)


@kernel(inline=True)
def _density_terms(d, dd, dd2, ddi, dlo, dstpi, imax, den, abar, zbar):
    """Everything of one evaluation that depends on density only (the same at every Newton step):
    the density cell, its Hermite weights, ion number density and the Coulomb ion spacing."""
    ytot1 = 1.0 / abar
    ye = ytot1 * zbar
    if not (ye > 1.0e-16):
        ye = 1.0e-16
    deni = 1.0 / den
    xni = _NA * ytot1 * den
    dxnidd = _NA * ytot1
    xion = abar * abar * math.sqrt(abar) * deni / _NA
    din = ye * den
    iat = _cell(din, dlo, dstpi, imax)
    xd = (din - d[iat]) * ddi[iat]
    if not (xd > 0.0):
        xd = 0.0
    mxd = 1.0 - xd
    ddj = dd[iat]
    dd2j = dd2[iat]
    ddij = ddi[iat]
    si0d = xd * xd * xd * (xd * (-6.0 * xd + 15.0) - 10.0) + 1.0
    si1d = xd * (xd * xd * (xd * (-3.0 * xd + 8.0) - 6.0) + 1.0) * ddj
    si2d = 0.5 * xd * xd * (xd * (xd * (-xd + 3.0) - 3.0) + 1.0) * dd2j
    si0md = mxd * mxd * mxd * (mxd * (-6.0 * mxd + 15.0) - 10.0) + 1.0
    si1md = -(mxd * (mxd * mxd * (mxd * (-3.0 * mxd + 8.0) - 6.0) + 1.0)) * ddj
    si2md = 0.5 * mxd * mxd * (mxd * (mxd * (-mxd + 3.0) - 3.0) + 1.0) * dd2j
    dsi0d = xd * xd * (xd * (-30.0 * xd + 60.0) - 30.0) * ddij
    dsi1d = xd * xd * (xd * (-15.0 * xd + 32.0) - 18.0) + 1.0
    dsi2d = 0.5 * xd * (xd * (xd * (-5.0 * xd + 12.0) - 9.0) + 2.0) * ddj
    dsi0md = -(mxd * mxd * (mxd * (-30.0 * mxd + 60.0) - 30.0)) * ddij
    dsi1md = mxd * mxd * (mxd * (-15.0 * mxd + 32.0) - 18.0) + 1.0
    dsi2md = -(0.5 * mxd * (mxd * (mxd * (-5.0 * mxd + 12.0) - 9.0) + 2.0)) * ddj
    x0d = xd * xd * (2.0 * xd - 3.0) + 1.0
    x1d = xd * (xd * (xd - 2.0) + 1.0) * ddj
    x0md = mxd * mxd * (2.0 * mxd - 3.0) + 1.0
    x1md = -(mxd * (mxd * (mxd - 2.0) + 1.0)) * ddj
    z = FORTH * _PI
    s = z * xni
    dsdd = z * dxnidd
    lami = 1.0 / math.pow(s, THIRD)
    inv_lami = 1.0 / lami
    z = -THIRD * lami
    lamidd = z * dsdd / s
    return (ytot1, ye, deni, xni, dxnidd, xion, din, iat, ddj, si0d, si1d, si2d, si0md, si1md, si2md, dsi0d, dsi1d,
            dsi2d, dsi0md, dsi1md, dsi2md, x0d, x1d, x0md, x1md, s, lami, inv_lami, lamidd)


@kernel(inline=True)
def _evaluate(pq, pc, t, dt, dt2, dti, dt2i, tlo, tstpi, jmax, temp, den, abar, zbar, dq):
    """(pres, sound, ener, denerdt, gam1) at (temp, den), one particle; dq = _density_terms(den)."""
    (ytot1, ye, deni, xni, dxnidd, xion, din, iat, ddj, si0d, si1d, si2d, si0md, si1md, si2md,
     dsi0d, dsi1d, dsi2d, dsi0md, dsi1md, dsi2md, x0d, x1d, x0md, x1md, s_c, lami, inv_lami, lamidd) = dq
    tempi = 1.0 / temp
    kt = _KB * temp
    ktinv = 1.0 / kt

    prad = ASOLI3 * temp * temp * temp * temp
    dpraddt = 4.0 * prad * tempi
    erad = 3.0 * prad * deni
    deraddt = 3.0 * dpraddt * deni
    srad = (prad * deni + erad) * tempi

    pion = xni * kt
    dpiondd = dxnidd * kt
    dpiondt = xni * _KB
    eion = 1.5 * pion * deni
    deiondt = 1.5 * dpiondt * deni
    s = SIONCON * temp
    z = xion * s * math.sqrt(s)
    sion = (pion * deni + eion) * tempi + KERGAVO * ytot1 * math.log(z)

    # electrons/positrons: cell, in-cell coordinates, basis functions
    jat = _cell(temp, tlo, tstpi, jmax)
    xt = (temp - t[jat]) * dti[jat]
    if not (xt > 0.0):
        xt = 0.0
    mxt = 1.0 - xt
    dtj = dt[jat]
    dt2j = dt2[jat]
    dtij = dti[jat]
    dt2ij = dt2i[jat]

    # quintic basis, value / first / second derivative, at xt, mxt, xd, mxd
    si0t = xt * xt * xt * (xt * (-6.0 * xt + 15.0) - 10.0) + 1.0
    si1t = xt * (xt * xt * (xt * (-3.0 * xt + 8.0) - 6.0) + 1.0) * dtj
    si2t = 0.5 * xt * xt * (xt * (xt * (-xt + 3.0) - 3.0) + 1.0) * dt2j
    si0mt = mxt * mxt * mxt * (mxt * (-6.0 * mxt + 15.0) - 10.0) + 1.0
    si1mt = -(mxt * (mxt * mxt * (mxt * (-3.0 * mxt + 8.0) - 6.0) + 1.0)) * dtj
    si2mt = 0.5 * mxt * mxt * (mxt * (mxt * (-mxt + 3.0) - 3.0) + 1.0) * dt2j

    dsi0t = xt * xt * (xt * (-30.0 * xt + 60.0) - 30.0) * dtij
    dsi1t = xt * xt * (xt * (-15.0 * xt + 32.0) - 18.0) + 1.0
    dsi2t = 0.5 * xt * (xt * (xt * (-5.0 * xt + 12.0) - 9.0) + 2.0) * dtj
    dsi0mt = -(mxt * mxt * (mxt * (-30.0 * mxt + 60.0) - 30.0)) * dtij
    dsi1mt = mxt * mxt * (mxt * (-15.0 * mxt + 32.0) - 18.0) + 1.0
    dsi2mt = -(0.5 * mxt * (mxt * (mxt * (-5.0 * mxt + 12.0) - 9.0) + 2.0)) * dtj

    ddsi0t = xt * (xt * (-120.0 * xt + 180.0) - 60.0) * dt2ij
    ddsi1t = xt * (xt * (-60.0 * xt + 96.0) - 36.0) * dtij
    ddsi2t = 0.5 * (xt * (xt * (-20.0 * xt + 36.0) - 18.0) + 2.0)
    ddsi0mt = mxt * (mxt * (-120.0 * mxt + 180.0) - 60.0) * dt2ij
    ddsi1mt = -(mxt * (mxt * (-60.0 * mxt + 96.0) - 36.0)) * dtij
    ddsi2mt = 0.5 * (mxt * (mxt * (-20.0 * mxt + 36.0) - 18.0) + 2.0)

    c = iat * (jmax - 1) + jat
    free = _h5(pq, c, si0t, si1t, si2t, si0mt, si1mt, si2mt, si0d, si1d, si2d, si0md, si1md, si2md)
    df_d = _h5(pq, c, si0t, si1t, si2t, si0mt, si1mt, si2mt, dsi0d, dsi1d, dsi2d, dsi0md, dsi1md, dsi2md)
    df_t = _h5(pq, c, dsi0t, dsi1t, dsi2t, dsi0mt, dsi1mt, dsi2mt, si0d, si1d, si2d, si0md, si1md, si2md)
    df_tt = _h5(pq, c, ddsi0t, ddsi1t, ddsi2t, ddsi0mt, ddsi1mt, ddsi2mt, si0d, si1d, si2d, si0md, si1md, si2md)
    df_dt = _h5(pq, c, dsi0t, dsi1t, dsi2t, dsi0mt, dsi1mt, dsi2mt, dsi0d, dsi1d, dsi2d, dsi0md, dsi1md, dsi2md)

    # bicubic dpdf (tables dpdf, dpdft, dpdfd, dpdfdt)
    x0t = xt * xt * (2.0 * xt - 3.0) + 1.0
    x1t = xt * (xt * (xt - 2.0) + 1.0) * dtj
    x0mt = mxt * mxt * (2.0 * mxt - 3.0) + 1.0
    x1mt = -(mxt * (mxt * (mxt - 2.0) + 1.0)) * dtj
    h3 = _h3(pc, c, x0t, x1t, x0mt, x1mt, x0d, x1d, x0md, x1md)
    dpepdd = ye * h3
    if not (dpepdd > 1.0e-30):
        dpepdd = 1.0e-30

    x = din * din
    pele = x * df_d
    dpepdt = x * df_dt
    sele = -df_t * ye
    dsepdt = -df_tt * ye
    eele = ye * free + temp * sele
    deepdt = temp * dsepdt

    # Coulomb
    plasg = zbar * zbar * ESQU * ktinv * inv_lami
    z = -plasg * inv_lami
    plasgdd = z * lamidd
    plasgdt = -plasg * ktinv * _KB
    if plasg >= 1.0:
        xs = math.pow(plasg, 0.25)
        ys = _NA * ytot1 * _KB
        ecoul = ys * temp * (A1 * plasg + B1 * xs + C1 / xs + D1)
        pcoul = THIRD * den * ecoul
        scoul = -ys * (3.0 * B1 * xs - 5.0 * C1 / xs + D1 * (math.log(plasg) - 1.0) - E1)
        ys = _NA * ytot1 * kt * (A1 + 0.25 / plasg * (B1 * xs - C1 / xs))
        decouldd = ys * plasgdd
        decouldt = ys * plasgdt + ecoul / temp
        ys = THIRD * den
        dpcouldd = THIRD * ecoul + ys * decouldd
        dpcouldt = ys * decouldt
    else:
        xw = plasg * math.sqrt(plasg)
        yw = math.pow(plasg, B2)
        zw = C2 * xw - THIRD * A2 * yw
        pcoul = -pion * zw
        ecoul = 3.0 * pcoul / den
        scoul = -_NA / abar * _KB * (C2 * xw - A2 * (B2 - 1.0) / B2 * yw)
        sw = 1.5 * C2 * xw / plasg - THIRD * A2 * B2 * yw / plasg
        dpcouldd = -dpiondd * zw - pion * sw * plasgdd
        dpcouldt = -dpiondt * zw - pion * sw * plasgdt
        decouldt = 3.0 / den * dpcouldt

    ptot = prad + pion + pele + pcoul
    etot = erad + eion + eele + ecoul
    stot = srad + sion + sele + scoul
    if ptot <= 0.0 or etot <= 0.0 or stot <= 0.0:
        pcoul = 0.0
        dpcouldd = 0.0
        dpcouldt = 0.0
        ecoul = 0.0
        decouldt = 0.0

    pgas = pion + pele + pcoul
    egas = eion + eele + ecoul
    dpgasdt = dpiondt + dpepdt + dpcouldt
    degasdt = deiondt + deepdt + decouldt
    pres = prad + pgas
    ener = erad + egas
    dpresdt = dpraddt + dpgasdt
    denerdt = deraddt + degasdt
    dpresdd = 0.0 + (dpiondd + dpepdd + dpcouldd)

    zz = pres * deni
    zzi = den / pres
    chit = temp / pres * dpresdt
    chid = dpresdd * zzi
    cv = denerdt
    x = zz * chit / (temp * cv)
    gam1 = chit * x + chid
    z = 1.0 + (ener + LIGHT2) * zzi
    sound = _C * math.sqrt(gam1 / z)
    return pres, sound, ener, denerdt, gam1


@kernel
def solve_kernel(pq, pc, t, d, dt, dt2, dti, dt2i, dd, dd2, ddi, tlo, tstpi, dlo, dstpi, imax, jmax,
                 tempmin, tempmax, rho, u, t0, abar, zbar, maxiter, tol,
                 temp_out, pres_out, sound_out, gam1_out, iters, converged, hit_limit, maxed):
    """model.solve_temperature for each particle (rho > 0 and T0 > 0 already checked): a first Newton
    step from T0, then up to maxiter more (maxiter < 1: the first step only, no table values)."""
    for p in range(rho.size):
        den = rho[p]
        tg = t0[p]
        up = u[p]
        dq = _density_terms(d, dd, dd2, ddi, dlo, dstpi, imax, den, abar, zbar)
        pres, sound, ener, dedt, gam1 = _evaluate(pq, pc, t, dt, dt2, dti, dt2i, tlo, tstpi, jmax, tg, den,
                                                  abar, zbar, dq)
        tnew = tg - (ener - up) / dedt
        if tnew > 2.0 * tg:
            tnew = 2.0 * tg
        if tnew < 0.5 * tg:
            tnew = 0.5 * tg
        if tnew > tempmax:
            tnew = tempmax
        if tnew < tempmin:
            tnew = tempmin
        if maxiter < 1:
            temp_out[p] = tnew
            pres_out[p] = math.nan
            sound_out[p] = math.nan
            gam1_out[p] = math.nan
            iters[p] = 0
            converged[p] = False
            hit_limit[p] = False
            maxed[p] = False
            continue
        ok = False
        hit = False
        it = 0
        while True:
            it += 1
            tprev = tnew
            pres, sound, ener, dedt, gam1 = _evaluate(pq, pc, t, dt, dt2, dti, dt2i, tlo, tstpi, jmax, tprev, den,
                                                      abar, zbar, dq)
            tnew = tprev - (ener - up) / dedt
            if tnew > 2.0 * tprev:
                tnew = 2.0 * tprev
            if tnew < 0.5 * tprev:
                tnew = 0.5 * tprev
            ok = abs(tnew - tprev) < tg * tol
            hit = False
            if tnew > tempmax:
                tnew = tempmax
                hit = True
            if tnew < tempmin:
                tnew = tempmin
                hit = True
            if ok or hit or it >= maxiter:
                break
        temp_out[p] = tnew
        pres_out[p] = pres
        sound_out[p] = sound
        gam1_out[p] = gam1
        iters[p] = it
        converged[p] = ok
        hit_limit[p] = hit
        maxed[p] = not (ok or hit)


@kernel
def pres_sound_kernel(pq, pc, t, d, dt, dt2, dti, dt2i, dd, dd2, ddi, tlo, tstpi, dlo, dstpi, imax, jmax,
                      temp, den, abar, zbar, out):
    """out[p] = (pres, sound, ener, denerdt, gam1) at (temp[p], den[p]) for each particle."""
    for p in range(den.size):
        dq = _density_terms(d, dd, dd2, ddi, dlo, dstpi, imax, den[p], abar, zbar)
        pres, sound, ener, dedt, gam1 = _evaluate(pq, pc, t, dt, dt2, dti, dt2i, tlo, tstpi, jmax, temp[p],
                                                  den[p], abar, zbar, dq)
        out[p, 0] = pres
        out[p, 1] = sound
        out[p, 2] = ener
        out[p, 3] = dedt
        out[p, 4] = gam1


def _corners(v):
    """(imax-1, jmax-1, 4): the values of table v at (i,j), (i+1,j), (i,j+1), (i+1,j+1) of each cell."""
    return np.stack([v[:-1, :-1], v[1:, :-1], v[:-1, 1:], v[1:, 1:]], axis=-1)


def packed_cells(table: HelmTable) -> tuple[np.ndarray, np.ndarray]:
    """(ncell, 36) free-energy and (ncell, 16) dpdf corner values per cell (i, j), cell = i*(jmax-1)+j,
    cached on the table."""
    cache = table.__dict__.setdefault("_packed", {})
    if "pq" not in cache:
        a = table.arrays
        imax, jmax = table.shape
        q = np.concatenate([_corners(a[nm]) for nm in ("f", "ft", "ftt", "fd", "fdd", "fdt", "fddt", "fdtt", "fddtt")],
                           axis=-1)
        c3 = np.concatenate([_corners(a[nm]) for nm in ("dpdf", "dpdft", "dpdfd", "dpdfdt")], axis=-1)
        cache["pq"] = np.ascontiguousarray(q.reshape((imax - 1) * (jmax - 1), 36))
        cache["pc"] = np.ascontiguousarray(c3.reshape((imax - 1) * (jmax - 1), 16))
    return cache["pq"], cache["pc"]


def solve(table: HelmTable, rho_cgs: ArrayLike, u_cgs: ArrayLike, t_guess: ArrayLike, abar: float, zbar: float,
          maxiter: int, tol: float) -> dict[str, np.ndarray]:
    """T, P, cs, gamma1 and the iteration diagnostics for 1-D arrays (see model.solve_temperature)."""
    g = table.grid
    pq, pc = packed_cells(table)
    rho_cgs = np.ascontiguousarray(rho_cgs, dtype=np.float64)
    n = rho_cgs.shape[0]
    out = {"temperature": np.empty(n), "pres": np.empty(n), "sound": np.empty(n), "gam1": np.empty(n),
           "iterations": np.zeros(n, dtype=np.int64), "converged": np.zeros(n, dtype=bool),
           "hit_limit": np.zeros(n, dtype=bool), "maxed": np.zeros(n, dtype=bool)}
    solve_kernel(pq, pc, g.t, g.d, g.dt, g.dt2, g.dti, g.dt2i, g.dd, g.dd2, g.ddi, g.tlo, g.tstpi, g.dlo, g.dstpi,
                 g.imax, g.jmax, g.tempmin, g.tempmax,
                 rho_cgs, np.ascontiguousarray(u_cgs, dtype=np.float64),
                 np.ascontiguousarray(t_guess, dtype=np.float64), float(abar), float(zbar), int(maxiter), float(tol),
                 out["temperature"], out["pres"], out["sound"], out["gam1"], out["iterations"], out["converged"],
                 out["hit_limit"], out["maxed"])
    return out


def pres_sound(table: HelmTable, temp: ArrayLike, den: ArrayLike, abar: float, zbar: float) -> dict:
    """P [erg/cm^3], cs [cm/s], e [erg/g], de/dT, Gamma1 at (den [g/cm^3], temp [K]), arrays of one
    shape (broadcast).  Callers keep temp > 0 and den > 0 (Phantom stops otherwise)."""
    temp, den = np.broadcast_arrays(np.asarray(temp, dtype=np.float64), np.asarray(den, dtype=np.float64))
    shape = den.shape
    g = table.grid
    pq, pc = packed_cells(table)
    res = np.empty((den.size, 5))
    # temp, den read-only whoever made them: one compiled specialisation (registry.EOSState.read_only)
    pres_sound_kernel(pq, pc, g.t, g.d, g.dt, g.dt2, g.dti, g.dt2i, g.dd, g.dd2, g.ddi, g.tlo, g.tstpi, g.dlo,
                      g.dstpi, g.imax, g.jmax, read_only(np.ascontiguousarray(temp).ravel()),
                      read_only(np.ascontiguousarray(den).ravel()), float(abar), float(zbar), res)
    return {name: np.ascontiguousarray(res[:, k]).reshape(shape)
            for k, name in enumerate(("pres", "sound", "ener", "denerdt", "gam1"))}
