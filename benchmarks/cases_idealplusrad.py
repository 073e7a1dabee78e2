"""Benchmark cases for ieos 12 (ideal gas + radiation).

* "Phantom's inputs": as Phantom was timed (../shared/reference/throughput.csv): STAR units, mu = 0.6,
  rho = 10^U(-10,-1) g/cm^3, T = 10^U(3,8) K, u = 1.5 Rg T/mu + a T^4/rho; "cold" (Phantom's own
  guess: 319 ns/particle in the quietest set, 379-497 in the others) and "warm" (temp_in = converged T:
  ~40-90 ns).  Our solver ignores temp_in, so cold and warm cost the same here.
* three regimes (no Phantom timing exists for them separately): gas-dominated (beta > 0.99),
  transition (beta 0.1-0.9) and radiation-dominated (rho = 1e-12 g/cm^3, T ~ 1e7 K, beta ~ 1e-6).

The reference is an independent high-precision solve for the *same* cgs inputs (rho*unit_density,
u*unit_ergg in float64): Newton on the unscaled quartic in 80-bit long double (eps 1.1e-19) from
min(T_gas, T_rad), iterated to |dT| < 1e-18 T; P, cs, gamma then follow in long double.
"""
from __future__ import annotations

import numpy as np

from phantomeos_cli.units import Units

STAR = Units.from_dist_mass_G1(6.9595e10, 1.9891e33)
RG = 8.31446261815324e7
ARAD = 7.5646e-15


def reference_solution(rho_code, u_code, mu, units=STAR):
    """{temperature, pressure, sound_speed, gamma} (code units, T in K) in long double."""
    ld = np.longdouble
    rho = (rho_code * units.unit_density).astype(ld)
    u = (u_code * units.unit_ergg).astype(ld)
    mu = np.broadcast_to(np.asarray(mu, dtype=ld), rho.shape)
    g = ld(1.5) * ld(RG) / mu
    a = ld(ARAD)
    T = np.minimum(u / g, np.sqrt(np.sqrt(u * rho / a)))  # both bound the root from above
    active = np.ones(T.shape, dtype=bool)
    for _ in range(200):  # monotone from above: convex increasing residual
        t = T[active]
        r, e, gg = rho[active], u[active], g[active]
        dT = (gg * t * r + a * t ** 4 - e * r) / (gg * r + 4 * a * t ** 3)
        T[active] = t - dT
        done = np.abs(dT) <= ld(1e-18) * T[active]
        idx = np.flatnonzero(active)
        active[idx[done]] = False
        if not active.any():
            break
    P = ld(RG) * rho * T / mu + a * T ** 4 / 3
    gam = 1 + P / (u * rho)
    cs = np.sqrt(gam * P / rho)
    return {"temperature": T.astype(float), "pressure": (P / ld(units.unit_pressure)).astype(float),
            "sound_speed": (cs / ld(units.unit_velocity)).astype(float), "gamma": gam.astype(float)}


def _u_of(rho_cgs, T, mu):
    return 1.5 * RG * T / mu + ARAD * T ** 4 / rho_cgs


def regime_inputs(name, n, rng, mu=0.6):
    """(rho_code, u_code) in STAR units for one regime."""
    if name == "phantom":
        rho = 10 ** rng.uniform(-10, -1, n)
        T = 10 ** rng.uniform(3, 8, n)
    elif name == "gas":
        rho = 10 ** rng.uniform(-2, 2, n)
        T = 10 ** rng.uniform(3, 6, n)
    elif name == "transition":
        # beta = P_gas/P between ~0.1 and ~0.9: rho = x a T^3 mu/(3 Rg) with x = beta/(1-beta)
        T = 10 ** rng.uniform(4, 8, n)
        x = 10 ** rng.uniform(-1, 1, n)
        rho = x * ARAD * T ** 3 * mu / (3 * RG)
    elif name == "radiation":
        rho = np.full(n, 1e-12)
        T = 10 ** rng.uniform(6.5, 7.5, n)
    else:
        raise ValueError(name)
    u = _u_of(rho, T, mu)
    return rho / STAR.unit_density, u / STAR.unit_ergg


def cases(n, rng):
    from phantomeos_cli import compute

    out = []
    rho, u = regime_inputs("phantom", n, rng)
    params = {"mu": 0.6}
    ref = reference_solution(rho, u, 0.6)
    warm = compute(12, rho, u=u, units=STAR, params=params)["temperature"]
    for variant, temp in (("cold", None), ("warm", warm)):
        out.append({"label": f"ieos 12 gas+rad {variant} (Phantom's inputs, STAR)", "ieos": 12,
                    "kwargs": dict(rho=rho, u=u, units=STAR, params=params, temperature=temp),
                    "reference": ref})
    for name in ("gas", "transition", "radiation"):
        rho, u = regime_inputs(name, n, rng)
        out.append({"label": f"ieos 12 gas+rad {name}-dominated (STAR)" if name != "transition"
                    else "ieos 12 gas+rad transition (STAR)", "ieos": 12,
                    "kwargs": dict(rho=rho, u=u, units=STAR, params=params),
                    "reference": reference_solution(rho, u, 0.6)})
    return out
