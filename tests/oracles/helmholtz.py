"""Oracle for ieos 15 (Helmholtz): the numpy re-statement of Phantom's eos_helmholtz_pres_sound.

Moved out of the run-time package (phantomeos_cli/eos/helmholtz), whose only path is the numba
kernel in ``helmholtz/kernels.py``.  Three layers, each vectorised over particles:

* :func:`free_energy`, :func:`cubic`, :func:`locate` -- Timmes' Hermite interpolation in the table.
  The free energy is interpolated with a biquintic Hermite polynomial (it matches f, its first and
  second derivatives and their cross derivatives at the four corners of the cell); the derivative
  tables (dpdf, ef, xf) with a bicubic Hermite polynomial.  The basis polynomials, the cell lookup
  (``int((log10 x - lo)/step) + 1`` clamped to the first/last cell) and the clamp of the in-cell
  coordinate at 0 from below (but not at 1 from above: beyond the last node the polynomial is
  extrapolated) follow Phantom's ``eos_helmholtz_compute_pres_sound``.  Sums are accumulated term
  by term in Phantom's order so that round-off matches a straight evaluation of its expressions.
* :func:`pres_sound` -- P, cs, e, de/dT (and, with ``full``, every component) at (rho, T):
  radiation, ideal ions, table electrons, Yakovlev & Shalybkov Coulomb, in Phantom's order of
  operations, with the three non-integer powers through the C library's pow (:func:`libm_pow`).
* :func:`solve_temperature` -- Phantom's T-from-u Newton iteration on arrays (the same outputs as
  ``phantomeos_cli.eos.helmholtz.model.solve_temperature``).

tests/test_helmholtz.py holds the kernel equal to these bit for bit.
"""
from __future__ import annotations

import math

import numpy as np

from phantomeos_cli import constants as K
from phantomeos_cli.eos.helmholtz.model import MAXITER, TOL
from phantomeos_cli.eos.helmholtz.physics import (
    A1,
    A2,
    ASOLI3,
    B1,
    B2,
    C1,
    C2,
    D1,
    E1,
    ESQU,
    FORTH,
    KERGAVO,
    LIGHT2,
    SIONCON,
    THIRD,
)
from phantomeos_cli.eos.helmholtz.table import DPDF_NAMES, HelmTable

#: particles per block (keeps the ~40 temporaries in cache and memory bounded)
CHUNK = 16384


# -- quintic Hermite basis (value, first, second derivative) on [0, 1]; Horner forms as Phantom's
def _psi0(z):
    return z * z * z * (z * (-6.0 * z + 15.0) - 10.0) + 1.0


def _dpsi0(z):
    return z * z * (z * (-30.0 * z + 60.0) - 30.0)


def _ddpsi0(z):
    return z * (z * (-120.0 * z + 180.0) - 60.0)


def _psi1(z):
    return z * (z * z * (z * (-3.0 * z + 8.0) - 6.0) + 1.0)


def _dpsi1(z):
    return z * z * (z * (-15.0 * z + 32.0) - 18.0) + 1.0


def _ddpsi1(z):
    return z * (z * (-60.0 * z + 96.0) - 36.0)


def _psi2(z):
    return 0.5 * z * z * (z * (z * (-z + 3.0) - 3.0) + 1.0)


def _dpsi2(z):
    return 0.5 * z * (z * (z * (-5.0 * z + 12.0) - 9.0) + 2.0)


def _ddpsi2(z):
    return 0.5 * (z * (z * (-20.0 * z + 36.0) - 18.0) + 2.0)


# -- cubic Hermite basis
def _xpsi0(z):
    return z * z * (2.0 * z - 3.0) + 1.0


def _xpsi1(z):
    return z * (z * (z - 2.0) + 1.0)


def _cell_index(x, lo, stepi, n):
    """0-based cell index: Fortran int() truncates toward zero, then clamp to cells 1..n-1 (1-based)."""
    with np.errstate(invalid="ignore"):
        v = (np.log10(x) - lo) * stepi
    v = np.where(np.isfinite(v), v, 0.0)  # nan/inf: any cell; the result is nan anyway
    k = np.trunc(v).astype(np.int64) + 1
    k = np.clip(k, 1, n - 1)
    return k - 1


def locate(table: HelmTable, temp, din):
    """(iat, jat) 0-based cell indices for ye*rho = din and T = temp."""
    g = table.grid
    jat = _cell_index(temp, g.tlo, g.tstpi, g.jmax)
    iat = _cell_index(din, g.dlo, g.dstpi, g.imax)
    return iat, jat


def _frac(x, x0, inv):
    """max((x - x0)*inv, 0) with gfortran's max (nan -> 0)."""
    v = (x - x0) * inv
    return np.where(v > 0.0, v, 0.0)


# the 36 terms of the biquintic sum in Phantom's order: (table, d-weight order, t-weight order),
# each applied at the corners (i,j), (i+1,j), (i,j+1), (i+1,j+1)
_QUINTIC_TERMS = (("f", 0, 0), ("ft", 0, 1), ("ftt", 0, 2), ("fd", 1, 0), ("fdd", 2, 0),
                  ("fdt", 1, 1), ("fddt", 2, 1), ("fdtt", 1, 2), ("fddtt", 2, 2))


def _corner_offsets(jmax):
    # flat offsets of (i,j), (i+1,j), (i,j+1), (i+1,j+1); the corner uses (w_d or w_md, w_t or w_mt)
    return ((0, False, False), (jmax, True, False), (1, False, True), (jmax + 1, True, True))


def free_energy(table: HelmTable, temp, din, want=("free", "df_d", "df_t", "df_tt", "df_dt")):
    """Biquintic interpolation: free energy and derivatives at (din, temp), arrays of shape (N,)."""
    temp = np.asarray(temp, dtype=np.float64)
    din = np.asarray(din, dtype=np.float64)
    n = temp.shape[0]
    out = {w: np.empty(n) for w in want}
    for s in range(0, n, CHUNK):
        sl = slice(s, min(n, s + CHUNK))
        res = _free_energy_block(table, temp[sl], din[sl], want)
        for w in want:
            out[w][sl] = res[w]
    return out


def _free_energy_block(table, temp, din, want):
    g = table.grid
    iat, jat = locate(table, temp, din)
    dtj, dt2j, dtij, dt2ij = g.dt[jat], g.dt2[jat], g.dti[jat], g.dt2i[jat]
    ddi_, dd2i_, ddii = g.dd[iat], g.dd2[iat], g.ddi[iat]
    xt = _frac(temp, g.t[jat], dtij)
    xd = _frac(din, g.d[iat], ddii)
    mxt = 1.0 - xt
    mxd = 1.0 - xd
    # temperature weights: [order 0, 1, 2] for the "t" side and the "mt" side
    wt = {
        0: ((_psi0(xt), _psi1(xt) * dtj, _psi2(xt) * dt2j),
            (_psi0(mxt), -_psi1(mxt) * dtj, _psi2(mxt) * dt2j)),
        1: ((_dpsi0(xt) * dtij, _dpsi1(xt), _dpsi2(xt) * dtj),
            (-_dpsi0(mxt) * dtij, _dpsi1(mxt), -_dpsi2(mxt) * dtj)),
        2: ((_ddpsi0(xt) * dt2ij, _ddpsi1(xt) * dtij, _ddpsi2(xt)),
            (_ddpsi0(mxt) * dt2ij, -_ddpsi1(mxt) * dtij, _ddpsi2(mxt))),
    }
    wd = {
        0: ((_psi0(xd), _psi1(xd) * ddi_, _psi2(xd) * dd2i_),
            (_psi0(mxd), -_psi1(mxd) * ddi_, _psi2(mxd) * dd2i_)),
        1: ((_dpsi0(xd) * ddii, _dpsi1(xd), _dpsi2(xd) * ddi_),
            (-_dpsi0(mxd) * ddii, _dpsi1(mxd), -_dpsi2(mxd) * ddi_)),
    }
    # which (density derivative, temperature derivative) of the interpolant each output is
    orders = {"free": (0, 0), "df_d": (1, 0), "df_t": (0, 1), "df_tt": (0, 2), "df_dt": (1, 1)}
    base = iat * g.jmax + jat
    acc = {w: None for w in want}
    for name, od, ot in _QUINTIC_TERMS:
        flat = _flat(table, name)
        for off, dside, tside in _corner_offsets(g.jmax):
            fi = flat[base + off]
            for w in want:
                kd, kt = orders[w]
                term = fi * wd[kd][dside][od] * wt[kt][tside][ot]
                acc[w] = term if acc[w] is None else acc[w] + term
    return acc


_CUBIC_TERMS_ORDER = ((0, 0), (0, 1), (1, 0), (1, 1))


def cubic(table: HelmTable, names, temp, din):
    """Bicubic Hermite interpolation of a derivative table (value, d-, t-, dt-derivative names in
    file order, e.g. ``("dpdf", "dpdfd", "dpdft", "dpdfdt")``) at (din, temp)."""
    temp = np.asarray(temp, dtype=np.float64)
    din = np.asarray(din, dtype=np.float64)
    n = temp.shape[0]
    out = np.empty(n)
    for s in range(0, n, CHUNK):
        sl = slice(s, min(n, s + CHUNK))
        out[sl] = _cubic_block(table, names, temp[sl], din[sl])
    return out


def _cubic_block(table, names, temp, din):
    g = table.grid
    iat, jat = locate(table, temp, din)
    dtj = g.dt[jat]
    ddj = g.dd[iat]
    xt = _frac(temp, g.t[jat], g.dti[jat])
    xd = _frac(din, g.d[iat], g.ddi[iat])
    mxt = 1.0 - xt
    mxd = 1.0 - xd
    wt = ((_xpsi0(xt), _xpsi1(xt) * dtj), (_xpsi0(mxt), -_xpsi1(mxt) * dtj))
    wd = ((_xpsi0(xd), _xpsi1(xd) * ddj), (_xpsi0(mxd), -_xpsi1(mxd) * ddj))
    value, dname, tname, dtname = names
    # Phantom's order: value, then the t-derivative table, then d, then dt
    terms = ((value, 0, 0), (tname, 0, 1), (dname, 1, 0), (dtname, 1, 1))
    base = iat * g.jmax + jat
    acc = None
    for name, od, ot in terms:
        flat = _flat(table, name)
        for off, dside, tside in _corner_offsets(g.jmax):
            term = flat[base + off] * wd[dside][od] * wt[tside][ot]
            acc = term if acc is None else acc + term
    return acc


def _flat(table: HelmTable, name: str) -> np.ndarray:
    """Table ``name`` raveled so that cell (i, j) is element i*jmax + j (cached on the table)."""
    cache = table.__dict__.setdefault("_flat", {})
    if name not in cache:
        cache[name] = np.ascontiguousarray(table.arrays[name]).ravel()
    return cache[name]


def _pow_scalar(x: float, y: float) -> float:
    try:
        return math.pow(x, y)
    except ValueError:  # negative base: C pow gives nan
        return math.nan
    except OverflowError:
        return math.inf


_POW = np.frompyfunc(_pow_scalar, 2, 1)


def libm_pow(a, y: float) -> np.ndarray:
    """a**y (real exponent) through the C library's pow, which is what gfortran calls.

    numpy's own SIMD pow (AVX-512 builds) is off by 1 ulp for ~5% of arguments; in the Coulomb
    terms that is amplified by cancellation in dP/dT and de/dT (up to 1e-11 relative) and, through
    the Newton iteration where de/dT is small, by far more in T.  Phantom's 3 non-integer powers
    (s**third, plasg**0.25, plasg**b2) are therefore taken here, one particle at a time (~0.1 us)."""
    a = np.asarray(a, dtype=np.float64)
    if a.size == 0:
        return np.empty(a.shape)
    return _POW(a, y).astype(np.float64)


def _fmax(a, b):
    """gfortran max(a, b) with array a and scalar b: b unless a > b (nan -> b)."""
    return np.where(a > b, a, b)


def pres_sound(table: HelmTable, temp, den, abar: float, zbar: float, full: bool = False) -> dict:
    """P [erg/cm^3], cs [cm/s], e [erg/g], de/dT at (den [g/cm^3], temp [K]); arrays (N,).

    ``full`` adds the components (prad, pion, pele, pcoul, gam1, ...), for tests and diagnostics.
    Callers must keep temp > 0 and den > 0 (Phantom stops otherwise).
    """
    temp = np.asarray(temp, dtype=np.float64)
    den = np.asarray(den, dtype=np.float64)
    ytot1 = 1.0 / abar
    ye = max(1.0e-16, ytot1 * zbar)  # max(1e-16, ytot1*zbar), scalar

    with np.errstate(all="ignore"):
        deni = 1.0 / den
        tempi = 1.0 / temp
        kt = K.kboltz * temp
        ktinv = 1.0 / kt

        # radiation
        prad = ASOLI3 * temp * temp * temp * temp
        dpraddt = 4.0 * prad * tempi
        erad = 3.0 * prad * deni
        deraddt = 3.0 * dpraddt * deni
        srad = (prad * deni + erad) * tempi

        # ions
        xni = K.avogadro * ytot1 * den
        dxnidd = K.avogadro * ytot1
        pion = xni * kt
        dpiondd = dxnidd * kt
        dpiondt = xni * K.kboltz
        eion = 1.5 * pion * deni
        deiondt = 1.5 * dpiondt * deni
        x = abar * abar * np.sqrt(abar) * deni / K.avogadro
        s = SIONCON * temp
        z = x * s * np.sqrt(s)
        sion = (pion * deni + eion) * tempi + KERGAVO * ytot1 * np.log(z)

        # electrons and positrons from the table, entered at ye*rho
        din = ye * den
        fe = free_energy(table, temp, din)
        dpepdd = cubic(table, DPDF_NAMES, temp, din)
        dpepdd = _fmax(ye * dpepdd, 1.0e-30)
        x = din * din
        pele = x * fe["df_d"]
        dpepdt = x * fe["df_dt"]
        sele = -fe["df_t"] * ye
        dsepdt = -fe["df_tt"] * ye
        eele = ye * fe["free"] + temp * sele
        deepdt = temp * dsepdt

        # Coulomb (uniform background), plasma coupling parameter plasg
        z = FORTH * K.pi
        s = z * xni
        dsdd = z * dxnidd
        lami = 1.0 / libm_pow(s, THIRD)
        inv_lami = 1.0 / lami
        z = -THIRD * lami
        lamidd = z * dsdd / s
        plasg = zbar * zbar * ESQU * ktinv * inv_lami
        z = -plasg * inv_lami
        plasgdd = z * lamidd
        plasgdt = -plasg * ktinv * K.kboltz

        strong = plasg >= 1.0  # Yakovlev & Shalybkov eqs 82, 85-87; else 102-104 (nan: weak, as Fortran)
        weak = ~strong
        # each branch's power only where that branch is taken (the other side's values are discarded)
        xs = np.full(plasg.shape, np.nan)
        xs[strong] = libm_pow(plasg[strong], 0.25)
        yw = np.full(plasg.shape, np.nan)
        yw[weak] = libm_pow(plasg[weak], B2)
        # strong coupling branch
        ys = K.avogadro * ytot1 * K.kboltz
        ecoul_s = ys * temp * (A1 * plasg + B1 * xs + C1 / xs + D1)
        pcoul_s = THIRD * den * ecoul_s
        scoul_s = -ys * (3.0 * B1 * xs - 5.0 * C1 / xs + D1 * (np.log(plasg) - 1.0) - E1)
        ys = K.avogadro * ytot1 * kt * (A1 + 0.25 / plasg * (B1 * xs - C1 / xs))
        decouldt_s = ys * plasgdt + ecoul_s / temp
        ys = THIRD * den
        dpcouldt_s = ys * decouldt_s
        # weak coupling branch
        xw = plasg * np.sqrt(plasg)
        zw = C2 * xw - THIRD * A2 * yw
        pcoul_w = -pion * zw
        ecoul_w = 3.0 * pcoul_w / den
        scoul_w = -K.avogadro / abar * K.kboltz * (C2 * xw - A2 * (B2 - 1.0) / B2 * yw)
        sw = 1.5 * C2 * xw / plasg - THIRD * A2 * B2 * yw / plasg
        dpcouldt_w = -dpiondt * zw - pion * sw * plasgdt
        decouldt_w = 3.0 / den * dpcouldt_w
        ys = K.avogadro * ytot1 * kt * (A1 + 0.25 / plasg * (B1 * xs - C1 / xs))
        decouldd_s = ys * plasgdd
        dpcouldd_s = THIRD * ecoul_s + THIRD * den * decouldd_s
        dpcouldd_w = -dpiondd * zw - pion * sw * plasgdd
        dpcouldd = np.where(strong, dpcouldd_s, dpcouldd_w)

        pcoul = np.where(strong, pcoul_s, pcoul_w)
        ecoul = np.where(strong, ecoul_s, ecoul_w)
        scoul = np.where(strong, scoul_s, scoul_w)
        dpcouldt = np.where(strong, dpcouldt_s, dpcouldt_w)
        decouldt = np.where(strong, decouldt_s, decouldt_w)

        # drop Coulomb where it would make P, e or s non-positive (nan passes, as in Fortran)
        ptot = prad + pion + pele + pcoul
        etot = erad + eion + eele + ecoul
        stot = srad + sion + sele + scoul
        drop = (ptot <= 0.0) | (etot <= 0.0) | (stot <= 0.0)
        pcoul = np.where(drop, 0.0, pcoul)
        dpcouldt = np.where(drop, 0.0, dpcouldt)
        ecoul = np.where(drop, 0.0, ecoul)
        decouldt = np.where(drop, 0.0, decouldt)

        pgas = pion + pele + pcoul
        egas = eion + eele + ecoul
        dpgasdt = dpiondt + dpepdt + dpcouldt
        degasdt = deiondt + deepdt + decouldt
        pres = prad + pgas
        ener = erad + egas
        dpresdt = dpraddt + dpgasdt
        denerdt = deraddt + degasdt
        dpcouldd = np.where(drop, 0.0, dpcouldd)
        # dpresdd = dpraddd (= 0) + dpgasdd
        dpresdd = 0.0 + (dpiondd + dpepdd + dpcouldd)

        zz = pres * deni
        zzi = den / pres
        chit = temp / pres * dpresdt
        chid = dpresdd * zzi
        cv = denerdt
        x = zz * chit / (temp * cv)
        gam1 = chit * x + chid
        z = 1.0 + (ener + LIGHT2) * zzi
        sound = K.c * np.sqrt(gam1 / z)

    out = {"pres": pres, "sound": sound, "ener": ener, "denerdt": denerdt, "gam1": gam1}
    if full:
        out.update(prad=prad, pion=pion, pele=pele, pcoul=pcoul, erad=erad, eion=eion, eele=eele,
                   ecoul=ecoul, srad=srad, sion=sion, sele=sele, scoul=scoul, coulomb_dropped=drop,
                   plasg=plasg, dpresdd=dpresdd, dpresdt=dpresdt, dpepdd=dpepdd, din=din)
    return out


def solve_temperature(table: HelmTable, rho_cgs, u_cgs, t_guess, abar: float, zbar: float,
                      maxiter: int = MAXITER, tol: float = TOL) -> dict:
    """Phantom's eos_helmholtz_pres_sound iteration on arrays (all inputs valid: rho > 0, T0 > 0).

    Returns T [K] and P [erg/cm^3], cs [cm/s], gam1 from the last table call, iterations, converged
    (tolerance met), hit_limit (ended on a table limit), maxed (ran out of iterations)."""
    g = table.grid
    tempmin, tempmax = g.tempmin, g.tempmax
    n = rho_cgs.shape[0]
    pres = np.full(n, np.nan)
    sound = np.full(n, np.nan)
    gam1 = np.full(n, np.nan)
    iters = np.zeros(n, dtype=np.int64)
    converged = np.zeros(n, dtype=bool)
    hit_limit = np.zeros(n, dtype=bool)
    maxed = np.zeros(n, dtype=bool)

    with np.errstate(all="ignore"):
        r0 = pres_sound(table, t_guess, rho_cgs, abar, zbar)
        tnew = t_guess - (r0["ener"] - u_cgs) / r0["denerdt"]
        tnew = np.where(tnew > 2.0 * t_guess, 2.0 * t_guess, tnew)
        tnew = np.where(tnew < 0.5 * t_guess, 0.5 * t_guess, tnew)
        tnew = np.where(tnew > tempmax, tempmax, tnew)
        tnew = np.where(tnew < tempmin, tempmin, tnew)

        act = np.arange(n)  # indices of particles still iterating
        t_act = tnew
        for it in range(1, maxiter + 1):
            rho_a = rho_cgs[act]
            tprev = t_act
            r = pres_sound(table, tprev, rho_a, abar, zbar)
            pres[act] = r["pres"]
            sound[act] = r["sound"]
            gam1[act] = r["gam1"]
            iters[act] = it
            t_next = tprev - (r["ener"] - u_cgs[act]) / r["denerdt"]
            t_next = np.where(t_next > 2.0 * tprev, 2.0 * tprev, t_next)
            t_next = np.where(t_next < 0.5 * tprev, 0.5 * tprev, t_next)
            ok = np.abs(t_next - tprev) < t_guess[act] * tol
            hi = t_next > tempmax
            lo = t_next < tempmin
            t_next = np.where(hi, tempmax, np.where(lo, tempmin, t_next))
            last = it >= maxiter
            done = ok | hi | lo | last
            tnew[act] = t_next
            converged[act] = ok
            hit_limit[act] = hi | lo
            if last:
                maxed[act] = ~(ok | hi | lo)
            keep = ~done
            act = act[keep]
            t_act = t_next[keep]
            if act.size == 0:
                break
    return {"temperature": tnew, "pres": pres, "sound": sound, "gam1": gam1, "iterations": iters,
            "converged": converged, "hit_limit": hit_limit, "maxed": maxed}
