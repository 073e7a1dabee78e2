"""``eos::entropy(rho, pres, mu, ientropy)`` without its optional arguments, cgs in and out.

* ientropy 1 (gas only): s = (k_B/m_H)/mu ln(T^1.5/rho) with T = P mu/(rho Rg).  Phantom's quirk,
  kept: the prefactor is k_B/m_H (physcon's kb_on_mh) while the temperature inside comes from Rg
  (0.73% apart), and T is re-derived from P, not taken from the EOS.
* ientropy 2 (gas + radiation): T solved from P = rho Rg T/mu + a T^4/3 by Phantom's own
  ``get_idealgasplusrad_tempfrompres`` (start min((3P/a)^(1/4), P mu/(rho Rg)), Newton steps clamped
  to [0.8 T, 1.2 T], stop when |correction| <= 1e-15 T or after 1000 steps), then
  s = (k_B/m_H)/mu ln(T^1.5/rho) + 4 a T^3/(3 rho).

Up to Phantom's additive constant; erg g^-1 K^-1.  Expressions in Fortran's evaluation order.
"""
from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from ...constants import Rg, kb_on_mh, radconst
from ..backend import kernel

TOLERANCE = 1.0e-15  # eos_idealplusrad's tolerance
ITER_MAX = 1000


@kernel(inline=True)
def tempfrompres(pres, rho, mu):
    """get_idealgasplusrad_tempfrompres: T [K] from P [dyn/cm^2], rho [g/cm^3], mu."""
    imu = 1.0 / mu
    t = min((3.0 * pres / radconst) ** 0.25, pres * mu / (rho * Rg))
    corr = math.inf
    it = 0
    while abs(corr) > TOLERANCE * t and it < ITER_MAX:
        t2 = t * t
        num = pres - rho * Rg * t * imu - radconst * (t2 * t2) / 3.0
        den = -(rho * Rg * imu) - 4.0 / 3.0 * radconst * (t2 * t)
        corr = num / den
        tn = t - corr
        if tn > 1.2 * t:
            t = 1.2 * t
        elif tn < 0.8 * t:
            t = 0.8 * t
        else:
            t = tn
        it += 1
    return t


@kernel
def entropy_cgs(rho, pres, mu, ientropy, out):
    """out[i] = eos::entropy(rho[i], pres[i], mu[i], ientropy) (cgs; mu may be length 1)."""
    mstride = 0 if mu.shape[0] == 1 else 1
    for i in range(rho.shape[0]):
        r = rho[i]
        p = pres[i]
        m = mu[i * mstride]
        if ientropy == 1:
            temp = p * m / (r * Rg)
            out[i] = kb_on_mh / m * math.log(temp ** 1.5 / r)
        else:
            if not (p > 0.0 and r > 0.0 and math.isfinite(p) and math.isfinite(r) and m > 0.0):
                out[i] = math.nan  # no gas state (Phantom's loop would run on garbage)
                continue
            temp = tempfrompres(p, r, m)
            out[i] = kb_on_mh / m * math.log(temp ** 1.5 / r) + 4.0 * radconst * (temp * temp * temp) / (3.0 * r)


@kernel
def entropy_gasrad_at_cgs(rho, temp, mu, out):
    """out[i] = ientropy 2's s at the EOS's own temperature temp[i] (no solve of T from P): the same
    expression as :func:`entropy_cgs` after its solve (cgs; mu may be length 1)."""
    mstride = 0 if mu.shape[0] == 1 else 1
    for i in range(rho.shape[0]):
        r = rho[i]
        temp_i = temp[i]
        m = mu[i * mstride]
        if not (temp_i > 0.0 and r > 0.0 and math.isfinite(temp_i) and math.isfinite(r) and m > 0.0):
            out[i] = math.nan  # no gas state (as entropy_cgs where P <= 0 or not finite)
            continue
        out[i] = kb_on_mh / m * math.log(temp_i ** 1.5 / r) + 4.0 * radconst * (temp_i * temp_i * temp_i) / (3.0 * r)


def entropy_gasrad_at(rho_cgs: ArrayLike, temp: ArrayLike, mu: ArrayLike) -> np.ndarray:
    """ientropy 2 (gas + radiation) at the temperature ``temp`` [K] the EOS solved (cgs): erg g^-1 K^-1.

    Phantom's ``entropy(rho, P, mu, 2)`` re-solves T from P = rho Rg T/mu + a T^4/3; where P came from
    that very law at the EOS's T (ieos 12; ieos 20 with its own mu), the root is the EOS's T to the
    solvers' tolerance (1e-15 relative), so the second solve (5-10 clamped Newton steps, most of the
    cost) is skipped; tests/test_derived.py holds the two within 1e-14 of s's scale."""
    rho = np.ascontiguousarray(rho_cgs, dtype=np.float64)
    out = np.empty(rho.shape[0])
    entropy_gasrad_at_cgs(rho, np.ascontiguousarray(temp, dtype=np.float64),
                          np.ascontiguousarray(np.atleast_1d(np.asarray(mu, dtype=np.float64))), out)
    return out


def entropy(rho_cgs: ArrayLike, pres_cgs: ArrayLike, mu: ArrayLike, ientropy: int) -> np.ndarray:
    """eos::entropy for arrays (cgs): erg g^-1 K^-1."""
    if ientropy not in (1, 2):
        raise ValueError(f"ientropy {ientropy}: only 1 (gas) and 2 (gas + radiation) are built")
    rho = np.ascontiguousarray(rho_cgs, dtype=np.float64)
    out = np.empty(rho.shape[0])
    entropy_cgs(rho, np.ascontiguousarray(pres_cgs, dtype=np.float64),
                np.ascontiguousarray(np.atleast_1d(np.asarray(mu, dtype=np.float64))), int(ientropy), out)
    return out
