"""Benchmark case for ieos 23 (Tillotson), as Phantom was timed (../shared/reference/throughput.csv):
IMPACT units (earth radius, earth mass, G = 1), basalt, rho = U(0.5, 1.5) rho_0, u = U(0, 3) u_cv;
Phantom: 55.4 ns/particle (quietest set; 67 and 78 in the others).  A second case samples the
expanded states widely (eta = 10^U(-6, 0), u = 10^U(8, 14) erg/g).

The reference is the same closed form written out here in 80-bit long double for the same cgs inputs
(branch tests on the float64 cgs values, as in the model).  P changes sign in these states (tension
in cold expanded matter): near P = 0 the float64 formula itself cancels (A mu against (a + b/omega)
rho u, or P_c against P_e in the intermediate interpolation), so the worst relative error reported
(~1e-12 here, ~1e-6 in the expanded case) is that cancellation, shared by Phantom's float64 code
(which we match bit-for-bit in P/rho on its reference table), not a solver error."""
from __future__ import annotations

import numpy as np

from phantomeos_cli.units import Units

IMPACT = Units.from_dist_mass_G1(6.371315e8, 5.979e27)
BASALT = dict(rho_0=2.7, aparam=0.5, bparam=1.5, A=2.67e11, B=2.67e11, alpha_t=5.0, beta_t=5.0, u_0=4.87e12,
              u_iv=4.72e10, u_cv=1.82e11)


def reference(rho_code, u_code, units=IMPACT, m=BASALT):
    ld = np.longdouble
    rho64 = rho_code * units.unit_density
    u64 = u_code * units.unit_ergg
    rho, u = rho64.astype(ld), u64.astype(ld)
    r0, a, b, A, B = (ld(m[k]) for k in ("rho_0", "aparam", "bparam", "A", "B"))
    al, be, u0, uiv, ucv = (ld(m[k]) for k in ("alpha_t", "beta_t", "u_0", "u_iv", "u_cv"))
    eta = rho / r0
    mu = eta - 1
    nu = 1 / eta - 1
    om = 1 + u / (u0 * eta ** 2)
    pc = (a + b / om) * rho * u + A * mu + B * mu ** 2
    cc2 = pc / rho * (1 + a + b / om) + b * (om - 1) / om ** 2 * (2 * u - pc / rho) + (A + B * (eta ** 2 - 1)) / rho
    ea, eb = np.exp(-al * nu ** 2), np.exp(-be * nu)
    pe = a * rho * u + (b * rho * u / om + A * mu * eb) * ea
    ce2 = pe / rho * (1 + a + b / om * ea) + ea * (b * rho * u / (om ** 2 * eta ** 2) * (
        (2 * u - pe / rho) / (u0 * rho) + 2 * al * nu * om / r0) + A / r0 * (1 + mu / eta ** 2 * (be + 2 * al * nu - eta)) * eb)
    cold = (rho64 >= m["rho_0"]) | (u64 < m["u_iv"])
    hot = ~cold & (u64 >= m["u_cv"])
    w = (u - uiv) / (ucv - uiv)
    p = np.where(cold, pc, np.where(hot, pe, w * pe + (1 - w) * pc))
    c2 = np.where(cold, cc2, np.where(hot, ce2, w * ce2 + (1 - w) * cc2))
    cs = np.sqrt(np.maximum(c2, A / r0))
    return {"pressure": (p / ld(units.unit_pressure)).astype(float),
            "sound_speed": (cs / ld(units.unit_velocity)).astype(float)}


def cases(n, rng):
    rho_cgs = rng.uniform(0.5, 1.5, n) * 2.7
    u_cgs = rng.uniform(0.0, 3.0, n) * 1.82e11
    rho, u = rho_cgs / IMPACT.unit_density, u_cgs / IMPACT.unit_ergg
    out = [{"label": "ieos 23 Tillotson basalt (Phantom's inputs, IMPACT)", "ieos": 23,
            "kwargs": dict(rho=rho, u=u, units=IMPACT), "reference": reference(rho, u)}]
    rho2 = 10 ** rng.uniform(-6, 0, n) * 2.7 / IMPACT.unit_density
    u2 = 10 ** rng.uniform(8, 14, n) / IMPACT.unit_ergg
    out.append({"label": "ieos 23 Tillotson basalt expanded (IMPACT)", "ieos": 23,
                "kwargs": dict(rho=rho2, u=u2, units=IMPACT), "reference": reference(rho2, u2)})
    return out
