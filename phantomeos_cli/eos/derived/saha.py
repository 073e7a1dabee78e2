"""``ionization_mod::ionisation_fraction(dens, temp, X, Y, ...)``: the Saha equations of H, He and He+
solved together, cgs in.

Phantom's scheme, kept as it is (its answers are defined by it): number densities n_H = X rho/m_p,
n_He = Y rho/(4 m_p), n = n_H + n_He; const = (sqrt(2pi m_e k_B)/h)^3/n with physcon's truncated 2pi
(6.2831853072); A, B, C the Saha factors of H (13.598 eV), He (24.587 eV, statistical weight 4),
He+ (54.418 eV); unknowns the ion number fractions per particle (start 0.4, 0.3, 0.2); exactly 50
Newton steps with no convergence test, the 3x3 Jacobian inverted by cross products (vectorutils'
matrixinvert3D); once a step leaves all three unchanged the rest would too, so the loop stops there (the
same numbers, fewer steps).  Outputs x_HII = max(xh1 n/n_H, 1e-99), x_HeII and x_HeIII likewise over n_He (the
1e-99 floor is Phantom's), and the neutral fractions x_HI, x_HeI (unfloored).  A singular Jacobian
(|det| <= tiny) is fatal in Phantom: NaN here, counted by the caller.
"""
from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from ...constants import eV, kboltz, mass_electron_cgs, mass_proton_cgs, planckh
from ..backend import kernel

TWOPI = 6.2831853072  # physcon's twopi (truncated)
CHI_H0, CHI_HE0, CHI_HE1 = 13.598, 24.587, 54.418  # eV
NSTEPS = 50
FLOOR = 1.0e-99
TINY = 2.2250738585072014e-308  # tiny(0d0)


@kernel
def _point(dens, temp, X, Y):
    nh = X * dens / mass_proton_cgs
    nhe = Y * dens / (4.0 * mass_proton_cgs)
    n = nh + nhe
    s = math.sqrt(TWOPI * mass_electron_cgs * kboltz) / planckh
    const = s * s * s / n
    t15 = temp ** 1.5
    kt = kboltz * temp
    A = 1.0 * const * t15 * math.exp(-(CHI_H0 * eV) / kt)
    B = 4.0 * const * t15 * math.exp(-(CHI_HE0 * eV) / kt)
    C = 1.0 * const * t15 * math.exp(-(CHI_HE1 * eV) / kt)
    a = 0.4
    b = 0.3
    c = 0.2
    fh = nh / n
    fhe = nhe / n
    for _ in range(NSTEPS):
        s3 = a + b + 2.0 * c
        f = a * s3 - A * (fh - a)
        g = b * s3 - B * (fhe - b - c)
        h = c * s3 - C * b
        m11 = 2.0 * a + b + 2.0 * c + A
        m12 = a
        m13 = 2.0 * a
        m21 = b
        m22 = a + 2.0 * b + 2.0 * c + B
        m23 = 2.0 * b + B
        m31 = c
        m32 = c - C
        m33 = a + b + 4.0 * c
        # matrixinvert3D: columns of the inverse are cross products of the rows over det
        r1 = m22 * m33 - m23 * m32
        r2 = m23 * m31 - m21 * m33
        r3 = m21 * m32 - m22 * m31
        det = m11 * r1 + m12 * r2 + m13 * r3
        if not (abs(det) > TINY):
            return math.nan, math.nan, math.nan, math.nan, math.nan
        ddet = 1.0 / det
        i11, i21, i31 = r1 * ddet, r2 * ddet, r3 * ddet
        q1 = m32 * m13 - m33 * m12
        q2 = m33 * m11 - m31 * m13
        q3 = m31 * m12 - m32 * m11
        i12, i22, i32 = q1 * ddet, q2 * ddet, q3 * ddet
        w1 = m12 * m23 - m13 * m22
        w2 = m13 * m21 - m11 * m23
        w3 = m11 * m22 - m12 * m21
        i13, i23, i33 = w1 * ddet, w2 * ddet, w3 * ddet
        v1, v2, v3 = -f, -g, -h
        an = a + (i11 * v1 + i12 * v2 + i13 * v3)
        bn = b + (i21 * v1 + i22 * v2 + i23 * v3)
        cn = c + (i31 * v1 + i32 * v2 + i33 * v3)
        if an == a and bn == b and cn == c:
            break  # a fixed point: Phantom's remaining steps would repeat this one exactly
        a, b, c = an, bn, cn
    xh1 = max(a * n / nh, FLOOR)
    xhe1 = max(b * n / nhe, FLOOR)
    xhe2 = max(c * n / nhe, FLOOR)
    xh0 = (fh - a) * n / nh
    xhe0 = (fhe - b - c) * n / nhe
    return xh1, xhe1, xhe2, xh0, xhe0


@kernel
def saha_cgs(dens, temp, X, Y, xh1, xhe1, xhe2, xh0, xhe0):
    """Fill the five fraction arrays; X and Y may be length 1 (broadcast)."""
    xs = 0 if X.shape[0] == 1 else 1
    ys = 0 if Y.shape[0] == 1 else 1
    for i in range(dens.shape[0]):
        xh1[i], xhe1[i], xhe2[i], xh0[i], xhe0[i] = _point(dens[i], temp[i], X[i * xs], Y[i * ys])


def ionisation_fraction(dens_cgs: ArrayLike, temp: ArrayLike, X: ArrayLike, Y: ArrayLike) -> dict:
    """{'x_HII', 'x_HeII', 'x_HeIII', 'x_HI', 'x_HeI'} arrays (ionisation_fraction's xh1, xhe1, xhe2,
    xh0, xhe0) for rho [g/cm^3], T [K], X and Y = 1 - X - Z (scalars or per-particle)."""
    d = np.ascontiguousarray(np.atleast_1d(dens_cgs), dtype=np.float64)
    t = np.ascontiguousarray(np.broadcast_to(np.asarray(temp, dtype=np.float64), d.shape))
    out = [np.empty(d.shape[0]) for _ in range(5)]
    saha_cgs(d, t, np.ascontiguousarray(np.atleast_1d(np.asarray(X, dtype=np.float64))),
             np.ascontiguousarray(np.atleast_1d(np.asarray(Y, dtype=np.float64))), *out)
    return dict(zip(("x_HII", "x_HeII", "x_HeIII", "x_HI", "x_HeI"), out))
