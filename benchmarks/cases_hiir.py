"""Benchmark cases for ieos 21, 22 (HII region two-temperature) and 25 (zero-temperature degenerate gas).

benchmarks/bench_vs_phantom.py times Phantom's loop on them in the same run.  21/22 use DISC units with 30% of the
particles marked ionised exactly as Phantom's H2regions marks them (T = 1e4 K, u = uIon).  25 uses STAR
units.  Reference answers are the formulas evaluated independently in extended precision (numpy
longdouble) from physcon constants, rounded to float64.  For ieos 25 below ~1e6 g/cm^3 Phantom's
formula loses digits to cancellation (f(x) ~ 8/5 x^5 from O(x) terms); we reproduce Phantom's rounding
bit for bit, so the error reported there against the extended-precision physics is Phantom's own.
"""
from __future__ import annotations

import numpy as np

from phantomeos_cli.units import Units

L = np.longdouble
KB_ON_MH = L(1.38066e-16) / L(1.67262158e-24)
RG = L(8.31446261815324e7)


def _tc(units):
    v = L(units.udist) / L(units.utime)
    return v * v / RG, v * v


def _case21(n, rng, disc):
    rho = 10 ** rng.uniform(-12, -2, n)
    polyk, mu = (2e4 / disc.unit_velocity) ** 2, 2.381
    ion = rng.random(n) < 0.3
    temp = np.where(ion, 1e4, float(L(polyk) * L(mu) * _tc(disc)[0]))  # H2regions: Tion or Tcold
    tc, v2 = _tc(disc)
    pki = KB_ON_MH * L(1e4) / L(0.5) / v2
    ponrho = np.where(ion, pki, L(polyk))
    ref = {"pressure": (ponrho * L(1) * rho).astype(float), "sound_speed": np.sqrt(ponrho).astype(float),
           "temperature": np.where(ion, L(1e4), tc * L(mu) * ponrho).astype(float)}
    return {"label": "ieos21 DISC rho=10^U(-12,-2), 30% ionised (T=1e4), cs_neutral=0.2 km/s", "ieos": 21,
            "kwargs": dict(rho=rho, temperature=temp, units=disc, params=dict(polyk=polyk, mu=mu)),
            "reference": ref}


def _case22(n, rng, disc):
    gamma, mu = 5.0 / 3.0, 2.381
    tc, v2 = _tc(disc)
    uion_l = KB_ON_MH * L(1e4) / (L(0.5) * (L(gamma) - 1)) / v2
    from phantomeos_cli.eos.hiir import uion_from
    uion = uion_from(gamma, disc)
    rho = 10 ** rng.uniform(-12, -2, n)
    ion = rng.random(n) < 0.3
    u = np.where(ion, uion, 10 ** rng.uniform(-4, 0, n))
    pki = KB_ON_MH * L(1e4) / L(0.5) / v2
    ponrho = np.where(ion, pki, (L(gamma) - 1) * u)
    cs = np.where(ion, np.sqrt(pki), np.sqrt(L(gamma) * ponrho))
    ref = {"pressure": (ponrho * rho).astype(float), "sound_speed": cs.astype(float),
           "temperature": np.where(ion, L(1e4), tc * L(mu) * ponrho).astype(float)}
    assert abs(float(uion_l) - uion) <= 2e-16 * uion
    return {"label": "ieos22 DISC rho=10^U(-12,-2), u=10^U(-4,0), 30% ionised (u=uIon), gamma=5/3", "ieos": 22,
            "kwargs": dict(rho=rho, u=u, units=disc, params=dict(gamma=gamma, mu=mu)),
            "reference": ref}


def _ref25(rho, units, mu_e=2.0):
    pi, me, c, h, amu = L(3.1415926536), L(9.10938291e-28), L(2.997924e10), L(6.6260755e-27), L(1.660538921e-24)
    r = L(1) * rho * (L(units.umass) / L(units.udist) ** 3)
    x = np.cbrt(3 * (r / (mu_e * amu)) * h ** 3 / (8 * pi * me ** 3 * c ** 3))
    sq = np.sqrt(1 + x * x)
    f = x * (2 * x * x - 3) * sq + 3 * np.arcsinh(x)
    pres = pi * me ** 4 * c ** 5 / (3 * h ** 3) * f
    cs = np.sqrt(me * c * c * x * x / (3 * amu * mu_e * sq))
    up = L(units.umass) / (L(units.udist) * L(units.utime) ** 2)
    uv = L(units.udist) / L(units.utime)
    return {"pressure": (pres / up).astype(float), "sound_speed": (cs / uv).astype(float),
            "temperature": np.zeros(rho.shape[0])}


def _case25(n, rng, star, lo, hi, note):
    rho = 10 ** rng.uniform(lo, hi, n) / star.unit_density
    return {"label": f"ieos25 STAR rho=10^U({lo},{hi}) g/cm^3, C/O 50/50 (mu_e=2){note}", "ieos": 25,
            "kwargs": dict(rho=rho, units=star), "reference": _ref25(rho, star)}


def cases(n, rng):
    disc = Units.from_dist_mass_G1(1.496e13, 1.9891e33)
    star = Units.from_dist_mass_G1(6.9595e10, 1.9891e33)
    return [_case21(n, rng, disc), _case22(n, rng, disc),
            _case25(n, rng, star, 6, 10, ", white-dwarf interior"),
            _case25(n, rng, star, 0, 6, ", envelope: cancellation, error is Phantom's formula's own")]
