"""Timmes' Hermite interpolation in the Helmholtz table, vectorised over particles.

The free energy is interpolated with a biquintic Hermite polynomial (it matches f, its first and
second derivatives and their cross derivatives at the four corners of the cell); the derivative
tables (dpdf, ef, xf) with a bicubic Hermite polynomial.  The basis polynomials, the cell lookup
(``int((log10 x - lo)/step) + 1`` clamped to the first/last cell) and the clamp of the in-cell
coordinate at 0 from below (but not at 1 from above: beyond the last node the polynomial is
extrapolated) follow Phantom's ``eos_helmholtz_compute_pres_sound``.  Sums are accumulated term by
term in Phantom's order so that round-off matches a straight evaluation of its expressions.
"""
from __future__ import annotations

import numpy as np

from .table import HelmTable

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
        flat = table.flat(name)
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
        flat = table.flat(name)
        for off, dside, tside in _corner_offsets(g.jmax):
            term = flat[base + off] * wd[dside][od] * wt[tside][ot]
            acc = term if acc is None else acc + term
    return acc
