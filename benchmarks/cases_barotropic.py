"""Benchmark cases for the density/position closed forms: ieos 7 (stratified disc), 8 (barotropic), 9 (piecewise).

Inputs follow ../shared/reference/throughput.csv where Phantom was timed (8: CLOUD units, rho = 10^U(-22,0)
g/cm^3, polyk = (2e4 cm/s)^2, polyk2 = 0; 9: NS units, rho = 10^U(10,16) g/cm^3, default parameters).
Phantom has no timing for ieos 7; its positions copy the ieos 3 timing (R = 10^U(-1,2), z = U(-0.05,0.05)),
and Phantom's ieos 3 figure is given in the label for comparison.  The reference answers are the same
formulas evaluated independently in extended precision (numpy longdouble), rounded to float64.
"""
from __future__ import annotations

import numpy as np

from phantomeos_cli.units import Units

L = np.longdouble


def _positions(n, rng, zscale):
    R = 10 ** rng.uniform(-1, 2, n)
    phi = rng.uniform(0, 2 * np.pi, n)
    z = rng.uniform(-zscale, zscale, n) * (R if zscale > 0.06 else 1.0)
    return np.column_stack([R * np.cos(phi), R * np.sin(phi), z])


def _ref_stratified(xyz, istrat, polyk, polyk2, qfacdisc, qfacdisc2, alpha_z, beta_z, z0):
    x, y, z = (L(1) * xyz[:, i] for i in range(3))
    r2 = x * x + y * y
    mid = L(polyk) * r2 ** L(-qfacdisc)
    atm = L(polyk2) * r2 ** L(-qfacdisc2)
    zq = L(z0) * r2 ** (L(beta_z) / 2)
    if istrat == 1:
        c = np.cos(4 * np.arctan(L(1)) * z / (2 * zq))
        cs2 = np.where(z < zq, atm + (mid - atm) * c * c, atm)
    else:
        cs2 = (mid ** 4 + (1 + np.tanh((np.abs(z) - L(alpha_z) * zq) / zq)) / 2 * atm ** 4) ** (L(1) / 4)
    return cs2


def _ref_barotropic(rho, units, polyk, polyk2, drho, rc_cgs, gammas):
    rc = [L(c) / L(units.unit_density) for c in rc_cgs]
    r = L(1) * rho
    g1, g2, g3, g4 = (L(g) for g in gammas)
    pk, pk2 = L(polyk), L(polyk2)
    f2 = pk * (rc[2] / rc[1]) ** (g1 - 1)
    f3 = f2 * (rc[3] / rc[2]) ** (g2 - 1)
    f4 = f3 * (rc[4] / rc[3]) ** (g3 - 1)
    conds = [r < rc[1], r < rc[2], r < rc[3], r < rc[4]]
    vals = [np.full_like(r, pk), pk * (r / rc[1]) ** (g1 - 1), f2 * (r / rc[2]) ** (g2 - 1),
            f3 * (r / rc[3]) ** (g3 - 1)]
    gam = np.select(conds, [L(1), g1, g2, g3], g4)
    ponrho = np.select(conds, vals, f4 * (r / rc[4]) ** (g4 - 1))
    if polyk2 > 0:
        rT = rc[0] * (1 - L(drho))
        frac = (np.log(r) - np.log(rT)) / (np.log(rc[0]) - np.log(rT))
        trans = np.exp(np.log(pk2) + frac * (np.log(pk) - np.log(pk2)))
        ponrho = np.where(r < rT, pk2, np.where(r < rc[0], trans, ponrho))
        gam = np.where(r < rc[0], L(1), gam)
    return ponrho, gam


def _ref_piecewise(rho, units):
    r0, r1, r2 = (L(c) / L(units.unit_density) for c in (2.62780e12, 5.01187e14, 1.0e15))
    g0, g1, g2, g3 = L(5) / 3, L(3.166), L(3.573), L(3.281)
    p1 = L(2.46604e34) / L(units.unit_pressure)
    r = L(1) * rho
    P = np.select([r < r0, r < r1, r < r2],
                  [p1 * (r0 / r1) ** g1 * (r / r0) ** g0, p1 * (r / r1) ** g1, p1 * (r / r1) ** g2],
                  p1 * (r2 / r1) ** g2 * (r / r2) ** g3)
    gam = np.select([r < r0, r < r1, r < r2], [g0, g1, g2], g3)
    return P / r, gam


def _out(ponrho, gam, rho, units, mu=2.381):
    ponrho = np.asarray(ponrho)
    out = {"pressure": (ponrho * rho).astype(float), "sound_speed": np.sqrt(gam * ponrho).astype(float),
           "temperature": (L(units.temperature_coef) * L(mu) * ponrho).astype(float)}
    return out


def cases(n, rng):
    out = []
    disc = Units.from_dist_mass_G1(1.496e13, 1.9891e33)
    strat = dict(polyk=0.0025, polyk2=0.04, qfacdisc=0.5, qfacdisc2=0.25, alpha_z=3.01, beta_z=0.42, z0=0.1)
    for istrat, zscale in ((0, 0.3), (1, 0.3)):
        xyz = _positions(n, rng, zscale)
        rho = 10 ** rng.uniform(-12, -2, n)
        cs2 = _ref_stratified(xyz, istrat, **strat)
        ref = _out(cs2, L(1), rho, disc)
        out.append({"label": f"ieos7 istrat={istrat} DISC, R=10^U(-1,2), |z|<0.3R",
                    "ieos": 7, "kwargs": dict(rho=rho, xyz=xyz, units=disc, params=dict(strat, istrat=istrat)),
                    "reference": ref})

    cloud = Units.from_dist_mass_G1(1e16, 1.9891e33)
    polyk = (2e4 / cloud.unit_velocity) ** 2
    baro = ((1e-18, 1e-14, 1e-10, 1e-3, 1e-1), (1.4, 1.1, 5.0 / 3.0, 1.1))
    for polyk2, label in ((0.0, "polyk2=0 (Phantom's timing inputs)"), ((1e5 / cloud.unit_velocity) ** 2,
                                                                          "polyk2=(1e5 cm/s)^2, warm medium")):
        rho = 10 ** rng.uniform(-22, 0, n) / cloud.unit_density
        ponrho, gam = _ref_barotropic(rho, cloud, polyk, polyk2, 0.5, *baro)
        out.append({"label": f"ieos8 CLOUD rho=10^U(-22,0) g/cm^3, {label}", "ieos": 8,
                    "kwargs": dict(rho=rho, units=cloud, params=dict(polyk=polyk, polyk2=polyk2),
                                   quantities=("pressure", "sound_speed", "temperature")),
                    "reference": _out(ponrho, gam, rho, cloud)})

    nsu = Units.from_dist_mass_G1(1e6, 1.9891e33)
    rho = 10 ** rng.uniform(10, 16, n) / nsu.unit_density
    ponrho, gam = _ref_piecewise(rho, nsu)
    out.append({"label": "ieos9 NS rho=10^U(10,16) g/cm^3, default parameters", "ieos": 9,
                "kwargs": dict(rho=rho, units=nsu, quantities=("pressure", "sound_speed", "temperature")),
                "reference": _out(ponrho, gam, rho, nsu)})
    return out
