"""Oracle for ieos 12 (ideal gas + radiation): the algorithm of phantomeos_cli/eos/idealplusrad in
array form, the same operations in the same order as the compiled kernel, so that the tests can
hold the two bit-for-bit equal.

Every particle takes ``newton_steps_needed(rtol)`` Newton steps; after that only the particles whose
last step failed the convergence test keep iterating (a mask of unconverged particles), up to
``maxiter``.  The kernel's constants and first-guess polynomials are setup data shared with it
(read from the kernels module at call time, so a test may replace the guess in one place).
"""
from __future__ import annotations

import numpy as np

from phantomeos_cli.constants import Rg, radconst
from phantomeos_cli.eos.idealplusrad import kernels as K
from phantomeos_cli.eos.idealplusrad.kernels import (
    ALL_NAN,
    GASFAC_RG,
    INV_SQRT_A,
    MAXITER,
    ST_BAD_INPUT,
    ST_CGS,
    ST_OK,
    ST_RHO_NEG,
    ST_RHO_ZERO,
    ST_U_NEG,
    ST_U_ZERO,
    ST_UNCONVERGED,
    STEP_BOUND_C,
    newton_steps_needed,
)


def horner(coef: np.ndarray, t: np.ndarray) -> np.ndarray:
    out = np.full_like(t, coef[0])
    for c in coef[1:]:
        out = out * t + c
    return out


def classify_numpy(rho_code, u_code, rho_cgs, u_cgs) -> np.ndarray:
    """Status per particle (precedence: bad input > u<0 > rho<0 > cgs overflow > rho=0 > u=0 > ok)."""
    with np.errstate(invalid="ignore"):
        conds = [~(np.isfinite(rho_code) & np.isfinite(u_code)), u_code < 0.0, rho_code < 0.0,
                 ~(np.isfinite(rho_cgs) & np.isfinite(u_cgs)), rho_code == 0.0, u_code == 0.0]
    codes = [ST_BAD_INPUT, ST_U_NEG, ST_RHO_NEG, ST_CGS, ST_RHO_ZERO, ST_U_ZERO]
    return np.select(conds, codes, ST_OK).astype(np.int8)


def solve_temperature_numpy(rho_cgs, u_cgs, mu, rtol: float = 1e-15, maxiter: int = MAXITER):
    """T [K] solving u rho = 1.5 Rg rho T/mu + a T^4 for finite rho > 0, u > 0 (cgs arrays).

    Returns (T, iterations, converged)."""
    rho = np.asarray(rho_cgs, dtype=np.float64)
    u = np.asarray(u_cgs, dtype=np.float64)
    n = rho.shape[0]
    mu = np.broadcast_to(np.asarray(mu, dtype=np.float64), (n,))
    nfix = newton_steps_needed(rtol)
    with np.errstate(all="ignore"):
        t_gas = u * mu / GASFAC_RG
        # (u rho/a)^(1/4) written so that u*rho cannot over/underflow (Phantom's u*rho can go subnormal)
        t_rad = np.sqrt(np.sqrt(u) * np.sqrt(rho) * INV_SQRT_A)
        gas = t_gas <= t_rad
        t_ref = np.where(gas, t_gas, t_rad)  # the smaller one: T = x t_ref, x in [0.72, 1]
        t_big = np.where(gas, t_rad, t_gas)
        ratio = np.where(t_big > 0.0, t_ref / t_big, 0.0)
        # gas side: x + k x^4 = 1 with k = ratio^4, s = 1;  radiation side: s x + x^4 = 1, s = ratio, k = 1
        k = np.where(gas, (ratio * ratio) * (ratio * ratio), 1.0)
        s = np.where(gas, 1.0, ratio)
        x = np.where(gas, horner(K.GAS_GUESS, ratio), horner(K.RAD_GUESS, ratio))
        iters = np.zeros(n, dtype=np.int64)
        conv = np.zeros(n, dtype=bool)
        active = np.arange(n)
        for j in range(maxiter):
            if active.size == 0:
                break
            xa, ka, sa = x[active], k[active], s[active]
            x3 = xa * xa * xa
            dx = (sa * xa + ka * (x3 * xa) - 1.0) / (sa + 4.0 * ka * x3)
            xa = xa - dx
            x[active] = xa
            iters[active] += 1
            if j + 1 < nfix:
                continue
            adx = np.abs(dx)
            stop = (adx <= rtol * xa) | (STEP_BOUND_C * adx * adx <= rtol * xa)
            conv[active[stop]] = True
            active = active[~stop]
        temp = x * t_ref
    return temp, iters, conv


def evaluate_numpy(rho_code, u_code, mu, units, rtol: float = 1e-15, maxiter: int = MAXITER) -> dict:
    """The whole of eos.f90 case(12) on arrays: the same dict as kernels.evaluate."""
    rho_code = np.asarray(rho_code, dtype=np.float64)
    u_code = np.asarray(u_code, dtype=np.float64)
    n = rho_code.shape[0]
    mu = np.broadcast_to(np.asarray(mu, dtype=np.float64), (n,))
    with np.errstate(all="ignore"):
        rho = rho_code * units.unit_density
        u = u_code * units.unit_ergg
    status = classify_numpy(rho_code, u_code, rho, u)
    temp = np.full(n, np.nan)
    iters = np.zeros(n, dtype=np.int64)
    regular = np.flatnonzero(status == ST_OK)
    t, it, cv = solve_temperature_numpy(rho[regular], u[regular], mu[regular], rtol, maxiter)
    temp[regular] = t
    iters[regular] = it
    status[regular[~cv]] = ST_UNCONVERGED
    temp[(status == ST_RHO_ZERO) | (status == ST_U_ZERO)] = 0.0  # exact root a T^4 = 0 / Phantom's T = 0
    with np.errstate(all="ignore"):
        # get_idealplusrad_pres / get_idealplusrad_spsoundi, Phantom's order; T**3 as T*T*T
        pres = (Rg * rho / mu + radconst * (temp * temp * temp) / 3.0) * temp
        gamma = 1.0 + pres / (u * rho)
        cs = np.sqrt(gamma * pres / rho)
        ponrho = (pres / units.unit_pressure) / rho_code
        cs = cs / units.unit_velocity
    bad = np.isin(status, ALL_NAN)
    for arr in (ponrho, cs, temp, gamma):
        arr[bad] = np.nan
    return {"ponrho": ponrho, "sound_speed": cs, "temperature": temp, "gamma": gamma, "iterations": iters,
            "status": status}


def idealplusrad_numpy(state, p) -> dict:
    """The model function of ieos 12 with the oracle in place of the kernel (same dict as the model's)."""
    from phantomeos_cli.eos.idealplusrad.model import outputs_from

    return outputs_from(evaluate_numpy(state.rho, state.u, p.mu, state.units, p.eos_rtol))
