"""Oracles for the derived quantities (phantomeos_cli/eos/derived): Phantom's routines restated
independently in numpy, whole arrays at a time.

* :func:`entropy`: ``eos::entropy`` ientropy 1 and 2; ientropy 2 solves P = rho Rg T/mu + a T^4/3 by
  bisection in log T to full precision (not Phantom's clamped Newton), so it agrees with the kernel to
  the solver's tolerance, not bit for bit;
* :func:`saha`: ``ionisation_fraction``'s 50 Newton steps with the Jacobian solved by
  ``numpy.linalg.solve`` (not the cross-product inverse);
* :func:`xion_erec`: get_xion and get_erec_components from the ieos 20 oracle's fit
  (tests/oracles/gasradrec.py :func:`xion`), species stacked;
* :func:`beta_rad`: (a T^4/3)/P.
"""
from __future__ import annotations

import numpy as np

from phantomeos_cli.constants import Rg, eV, kb_on_mh, kboltz, mass_electron_cgs, mass_proton_cgs, planckh, radconst

from . import gasradrec as g20


def temp_from_pres(P, rho, mu):
    """T with rho Rg T/mu + a T^4/3 = P, by 200 bisections in ln T (to the last bit)."""
    P, rho, mu = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (P, rho, mu)))
    hi = np.minimum((3.0 * P / radconst) ** 0.25, P * mu / (rho * Rg)) * 1.0000001
    lo = hi * 0.5  # the gas or radiation term alone bounds T within a factor 2^(1/4) from above
    lo = lo * 0.5
    for _ in range(200):
        mid = np.sqrt(lo * hi)
        f = rho * Rg * mid / mu + radconst * mid ** 4 / 3.0 - P
        hi = np.where(f > 0, mid, hi)
        lo = np.where(f > 0, lo, mid)
    return np.sqrt(lo * hi)


def entropy(rho, P, mu, ientropy):
    rho, P, mu = (np.asarray(a, dtype=float) for a in (rho, P, mu))
    if ientropy == 1:
        T = P * mu / (rho * Rg)
        return kb_on_mh / mu * np.log(T ** 1.5 / rho)
    T = temp_from_pres(P, rho, mu)
    return kb_on_mh / mu * np.log(T ** 1.5 / rho) + 4.0 * radconst * T ** 3 / (3.0 * rho)


def saha(rho, T, X, Y):
    """(x_HII, x_HeII, x_HeIII) as ionisation_fraction returns them (floored at 1e-99)."""
    rho, T, X, Y = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (rho, T, X, Y)))
    nh = X * rho / mass_proton_cgs
    nhe = Y * rho / (4.0 * mass_proton_cgs)
    n = nh + nhe
    const = (np.sqrt(6.2831853072 * mass_electron_cgs * kboltz) / planckh) ** 3 / n
    pre = const * T ** 1.5
    A = pre * np.exp(-13.598 * eV / (kboltz * T))
    B = 4.0 * pre * np.exp(-24.587 * eV / (kboltz * T))
    C = pre * np.exp(-54.418 * eV / (kboltz * T))
    x = np.stack([np.full_like(rho, 0.4), np.full_like(rho, 0.3), np.full_like(rho, 0.2)], axis=-1)
    fh, fhe = nh / n, nhe / n
    for _ in range(50):
        a, b, c = x[..., 0], x[..., 1], x[..., 2]
        s = a + b + 2 * c
        F = np.stack([a * s - A * (fh - a), b * s - B * (fhe - b - c), c * s - C * b], axis=-1)
        J = np.empty(rho.shape + (3, 3))
        J[..., 0, :] = np.stack([2 * a + b + 2 * c + A, a, 2 * a], axis=-1)
        J[..., 1, :] = np.stack([b, a + 2 * b + 2 * c + B, 2 * b + B], axis=-1)
        J[..., 2, :] = np.stack([c, c - C, a + b + 4 * c], axis=-1)
        x = x + np.linalg.solve(J, -F[..., None])[..., 0]
    return (np.maximum(x[..., 0] * n / nh, 1e-99), np.maximum(x[..., 1] * n / nhe, 1e-99),
            np.maximum(x[..., 2] * n / nhe, 1e-99))


def xion_erec(rho, T, X, Y, eion):
    """(x_H2, x_HII, x_HeII, x_HeIII, e_rec [erg/g]) from the ieos 20 oracle's fit."""
    rho, T, X, Y = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (rho, T, X, Y)))
    x = g20.xion(np.log10(rho), T, Y)
    e = g20.species_energy(np.asarray(eion, dtype=float), X, Y)
    return 1.0 - x[0], x[1], x[2] - x[3], x[3], g20.energy_terms(e, x)


def beta_rad(T, P):
    return radconst * np.asarray(T, dtype=float) ** 4 / 3.0 / np.asarray(P, dtype=float)


def kinematics(xyz, v, m, cs, centre, disc, n_annuli=64, min_count=8, G=1.0):
    """(mach, h_over_r, toomre_q) per particle: annuli in ln R (numpy.histogram) about ``centre``, velocities
    relative to the mass-weighted mean velocity; Omega = <v_phi>/<R>, Sigma = M/area, kappa^2 from
    d(R^2 Omega)/dR (numpy.gradient), as phantomeos_cli/eos/derived/kinematics.py states them."""
    d = np.asarray(xyz, float) - np.asarray(centre, float)
    vcom = (v * m[:, None]).sum(axis=0) / m.sum()
    u = v - vcom
    R = np.hypot(d[:, 0], d[:, 1])
    lnR = np.log(R)
    lo, hi = lnR.min(), lnR.max()
    dl = (hi - lo) / n_annuli * (1.0 + 1e-12)
    edges = lo + dl * np.arange(n_annuli + 1)
    b = np.clip(((lnR - lo) / dl).astype(int), 0, n_annuli - 1)
    vphi = (d[:, 0] * u[:, 1] - d[:, 1] * u[:, 0]) / R
    M = np.bincount(b, m, n_annuli)
    cnt = np.bincount(b, None, n_annuli)
    Rb = np.bincount(b, m * R, n_annuli) / M
    om = np.bincount(b, m * vphi, n_annuli) / M / Rb
    ok = cnt >= min_count
    om[~ok] = np.nan
    sig = np.where(ok, M / (np.pi * (np.exp(2 * edges[1:]) - np.exp(2 * edges[:-1]))), np.nan)
    kap = np.full(n_annuli, np.nan)
    g = np.flatnonzero(ok)
    k2 = 2 * om[g] / Rb[g] * np.gradient(Rb[g] ** 2 * om[g], Rb[g])
    kap[g] = np.sqrt(np.where(k2 >= 0, k2, np.nan))
    if disc:
        vc = np.stack([-om[b] * d[:, 1], om[b] * d[:, 0], np.zeros_like(R)], axis=1)
        mach = np.linalg.norm(u - vc, axis=1) / cs
    else:
        mach = np.linalg.norm(u, axis=1) / cs
    return mach, cs / (om[b] * R), cs * kap[b] / (np.pi * G * sig[b])


def gasradrec_cs2_mpmath(d, T, X, Y, eion, dps=40):
    """(cs^2 [cm^2/s^2], gamma) of ieos 20's fit at (rho, T) with 40-digit arithmetic: P(rho, T) and u(rho, T)
    of HORMONE's fit (the constants of phantomeos_cli/eos/gasradrec/ionization.py) differentiated by
    mpmath.diff; cs^2 = P_rho + T P_T^2/(rho^2 u_T), gamma = cs^2 rho/P."""
    import mpmath as mp

    from phantomeos_cli.eos.gasradrec import ionization as ion

    with mp.workdps(dps):
        f = mp.mpf
        TE, TC, SE = f(ion.TANH_EDGE), f(ion.TANH_C), f(ion.SIGM_EDGE)
        LE = [f(v) for v in ion.LOGEION]
        A = [f(v) for v in ion.AREC]
        C = [f(v) for v in ion.CREC]
        D = [f(v) for v in ion.DREC]
        BR = f(ion.BREC[1])
        X, Y = f(X), f(Y)
        e = [f(eion[0]) * X / 2, f(eion[1]) * X, f(eion[2]) * Y / 4, f(eion[3]) * Y / 4]
        a, R = f(radconst), f(Rg)

        def tanh_r(x):
            if abs(x) >= TE:
                return mp.sign(x) - TC / x
            x2 = x * x
            return ((x2 + 105) * x2 + 945) * x / (((x2 + 28) * x2 + 63) * 15)

        def sigm(x):
            if abs(x) >= SE:
                return mp.sign(x)
            x2 = x * x
            return x * (f("1.01892853") + (f("0.61598944") + f("0.12291505") * x2) * x2) / (
                1 + (f("0.481799") + f("0.480846") * x2) * x2)

        def state(dd, TT):
            logd, lnT = mp.log10(dd), mp.log(TT)
            logT = lnT / mp.log(10)
            logQ = max(f(-14), logd) - 2 * logT + 12
            yfac = 1 - f(ion.FREC) * Y
            if logd < f(ion.EDGE):
                base0, b0 = A[0] * LE[0], f(0)
            else:
                base0, b0 = f(ion.AREC1_HI) * LE[0], f(ion.BREC1_HI)
            bases = [base0, yfac * A[1] * LE[1], yfac * A[2] * LE[2], yfac * A[3] * LE[3]]
            bs = [b0, BR, BR, BR]
            x = []
            for k in range(4):
                ttra = bases[k] + bs[k] * logQ
                width = ttra * C[k] * (1 + D[k] * logQ)
                x.append((tanh_r((logT - ttra) / width) + 1) / 2)
            erec = sum(e[k] * x[k] for k in range(4))
            if x[0] < 1:
                cvm = (sigm((lnT - f(ion.TROT)) / f(ion.SIGROT)) + sigm((lnT - f(ion.TVIB)) / f(ion.SIGVIB)) + 5) / 2
                xmol = (1 - x[0]) * X
                imup = (1 + 2 * x[1]) * x[0] * X / (1 - xmol) / 2 + (x[2] + x[3] - 1) * Y / (1 - xmol) / 4 + f(0.5)
                cveff = cvm / 2 * xmol + f(1.5) * imup * (1 - xmol)
            else:
                cveff = f(1.5) * ((x[0] + 2 * x[1]) * X / 2 + (x[2] + x[3] - 1) * Y / 4 + f(0.5))
            imu = (x[0] / 2 + x[1]) * X + (x[2] + x[3] - 1) * Y / 4 + f(0.5)
            P = (R * imu * dd + a * TT ** 3 / 3) * TT
            u = (a * TT ** 4 + R * dd * cveff * TT + dd * erec) / dd
            return P, u

        dd, TT = f(d), f(T)
        P = state(dd, TT)[0]
        PT = mp.diff(lambda t: state(dd, t)[0], TT)
        uT = mp.diff(lambda t: state(dd, t)[1], TT)
        Pd = mp.diff(lambda r: state(r, TT)[0], dd)
        cs2 = Pd + TT * PT ** 2 / (dd ** 2 * uT)
        return float(cs2), float(cs2 * dd / P)
