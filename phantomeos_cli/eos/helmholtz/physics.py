"""The Helmholtz EOS at given (rho, T): tabulated electrons + ideal ions + radiation + Coulomb.

Follows Phantom's ``eos_helmholtz_compute_pres_sound`` (Timmes & Swesty 2000): Planck radiation,
an ideal gas of ions of mean mass abar (Sackur-Tetrode entropy), electrons/positrons from the table
entered at ``din = ye*rho``, and the uniform-background Coulomb correction of Yakovlev & Shalybkov
(1989) -- dropped when the total pressure, energy or entropy would come out <= 0.  Everything is
cgs.  The expressions are evaluated in Phantom's order of operations.

Composition: Phantom's fixed list of 15 species (H ... Zn, A = 1, 4, 12, 16, ..., 60, Z = A/2
except H); only H, He, C, O, Ne and Mg can be set (.in options xh, xhe, xc, xo, xne, xmg).
"""
from __future__ import annotations

import math

import numpy as np

from ... import constants as K
from .interp import cubic, free_energy
from .table import DPDF_NAMES, HelmTable

#: physcon's electron charge [esu] (not in constants.py; kept local to this family)
QE = 4.8032068e-10

AION = (1.0, 4.0, 12.0, 16.0, 20.0, 24.0, 28.0, 32.0, 36.0, 40.0, 44.0, 48.0, 52.0, 56.0, 60.0)
ZION = (1.0, 2.0, 6.0, 8.0, 10.0, 12.0, 14.0, 16.0, 18.0, 20.0, 22.0, 24.0, 26.0, 28.0, 30.0)
#: the settable species, in Phantom's order, as (.in option, species index)
SPECIES_OPTIONS = ("xh", "xhe", "xc", "xo", "xne", "xmg")

# parameter-statement constants, each operation rounded as gfortran folds them
SIONCON = (2.0 * K.pi * K.atomic_mass_unit * K.kboltz) / (K.planckh * K.planckh)
FORTH = 4.0 / 3.0
KERGAVO = K.kboltz * K.avogadro
ASOL = K.steboltz * 4.0 / K.c
ASOLI3 = ASOL / 3.0
LIGHT2 = K.c * K.c
THIRD = 1.0 / 3.0
ESQU = QE * QE
A1, B1, C1, D1, E1 = -0.898004, 0.96786, 0.220703, -0.86097, 2.5269
A2, B2, C2 = 0.29561, 1.9885, 0.288675


def mass_fraction_sum(xmass) -> float:
    s = 0.0
    for x in xmass:  # gfortran's sum(): sequential
        s = s + x
    return s


def abar_zbar(xmass):
    """abar = 1/sum(X_i/A_i), zbar = abar*sum(X_i Z_i/A_i) over the 15 species (sequential sums)."""
    xm = list(xmass) + [0.0] * (len(AION) - len(xmass))
    s1 = 0.0
    s2 = 0.0
    for x, a, z in zip(xm, AION, ZION):
        s1 = s1 + x / a
        s2 = s2 + x * z / a
    abar = 1.0 / s1
    zbar = abar * s2
    return abar, zbar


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

