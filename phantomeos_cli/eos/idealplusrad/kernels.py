"""Compiled kernels of ieos 12 (ideal gas + radiation): the only run-time path.

The algorithm is described in :mod:`.model`.  Here it is one fused, branch-light loop per particle
(so that LLVM vectorises it): classification of the inputs, the polynomial first guess, the first
``nfix`` Newton steps unrolled, the outputs; then a scalar pass continues Newton under its stopping
test for the rare particles whose test failed after ``nfix`` steps (none in practice), up to
``maxiter``.  Timings: docs/performance.md (benchmarks/bench_idealplusrad.py) and, against Phantom's
own loop in the same run, docs/benchmarks.md (benchmarks/bench_vs_phantom.py).

Every kernel is a module-level :func:`~phantomeos_cli.eos.backend.kernel` (compiled once, cached on
disk); the numerical constants are module globals, frozen into the kernels at compile time.  The
first-guess polynomials are fitted at import by plain numpy setup code (not a per-particle path) and
passed to the kernels as arguments.  The readable array form of the same algorithm, the same
operations in the same order, is the test oracle ``tests/oracles/idealplusrad.py``; the tests hold
the two bit-for-bit equal.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from ...constants import Rg, radconst
from ..backend import kernel

if TYPE_CHECKING:
    from ...units import Units

GASFAC = 1.5  # Phantom's hard-coded monatomic factor (not gamma)
GASFAC_RG = GASFAC * Rg
INV_SQRT_A = 1.0 / np.sqrt(radconst)
RG = Rg
ARAD = radconst
#: bound used by the predictive stop: |error after a step| <~ C dx^2 on the scaled equations
STEP_BOUND_C = 4.0
MAXITER = 30

# status codes (int8), shared with the model and the oracle
ST_OK, ST_BAD_INPUT, ST_U_NEG, ST_RHO_NEG, ST_CGS, ST_RHO_ZERO, ST_U_ZERO, ST_UNCONVERGED = range(8)
#: statuses whose every output is NaN
ALL_NAN = (ST_BAD_INPUT, ST_U_NEG, ST_RHO_NEG, ST_CGS, ST_UNCONVERGED)


# ------------------------------------------------------------------ first guess (setup, at import) --------
def _fit_first_guess(root, degree: int) -> np.ndarray:
    """Power-series coefficients (highest first, for Horner) of a fit to root(t) on t in [0, 1]."""
    nodes = 0.5 * (1.0 - np.cos(np.pi * (np.arange(4 * degree) + 0.5) / (4 * degree)))  # Chebyshev, [0,1]
    cheb = np.polynomial.Chebyshev.fit(nodes, root(nodes), degree, domain=[0.0, 1.0])
    power = cheb.convert(kind=np.polynomial.Polynomial, domain=[0.0, 1.0], window=[0.0, 1.0])
    return np.ascontiguousarray(power.coef[::-1], dtype=np.float64)


def _exact_x(q):
    """Root of x + q^4 x^4 = 1 to round-off (setup only)."""
    k = q ** 4
    x = np.ones_like(q)
    for _ in range(60):
        x = x - (x + k * x ** 4 - 1.0) / (1.0 + 4.0 * k * x ** 3)
    return x


def _exact_z(s):
    """Root of s z + z^4 = 1 to round-off (setup only)."""
    z = np.ones_like(s)
    for _ in range(60):
        z = z - (s * z + z ** 4 - 1.0) / (s + 4.0 * z ** 3)
    return z


def _horner(coef: np.ndarray, t: np.ndarray) -> np.ndarray:
    out = np.full_like(t, coef[0])
    for c in coef[1:]:
        out = out * t + c
    return out


#: first guess x(q) of the gas side (degree 10) and z(s) of the radiation side (degree 6)
GAS_GUESS = _fit_first_guess(_exact_x, 10)
RAD_GUESS = _fit_first_guess(_exact_z, 6)
if GAS_GUESS.shape != (11,) or RAD_GUESS.shape != (7,):  # _guess's Horner is unrolled for these
    raise ValueError("the ieos 12 kernel expects first-guess polynomials of degree 10 and 6")


def _guess_error() -> float:
    """Worst error of the two first guesses on a fine grid (~1e-5), for the a-priori step count."""
    t = np.linspace(0.0, 1.0, 4001)
    return float(max(np.max(np.abs(_horner(GAS_GUESS, t) - _exact_x(t))),
                     np.max(np.abs(_horner(RAD_GUESS, t) - _exact_z(t)))))


GUESS_ERROR = _guess_error()


def newton_steps_needed(rtol: float) -> int:
    """Newton steps every particle takes before its convergence test (from the a-priori bound on the
    first guess): 1 if C e0^2 already meets rtol, else 2 (enough for any rtol >= 1e-16)."""
    e0 = GUESS_ERROR
    return 1 if STEP_BOUND_C * e0 * e0 <= 0.5 * rtol else 2


# ------------------------------------------------------------------------------------------ kernels ------
@kernel(inline=True)
def _guess(rho, u, m, gas_coef, rad_coef):
    """(x0, k, s, t_ref): the scaled equation s x + k x^4 = 1, its first guess and T = x t_ref."""
    t_gas = u * m / GASFAC_RG
    # (u rho/a)^(1/4) written so that u*rho cannot over/underflow (Phantom's u*rho can go subnormal)
    t_rad = np.sqrt(np.sqrt(u) * np.sqrt(rho) * INV_SQRT_A)
    gas = t_gas <= t_rad
    t_ref = t_gas if gas else t_rad  # the smaller one: T = x t_ref, x in [0.72, 1]
    t_big = t_rad if gas else t_gas
    ratio = t_ref / t_big if t_big > 0.0 else 0.0
    r2 = ratio * ratio
    # gas side: x + k x^4 = 1 with k = ratio^4, s = 1;  radiation side: s x + x^4 = 1, s = ratio, k = 1
    k = r2 * r2 if gas else 1.0
    s = 1.0 if gas else ratio
    # Horner unrolled by hand (a loop here would be an inner loop and stop vectorisation)
    g = gas_coef
    pg = g[0] * ratio + g[1]
    pg = pg * ratio + g[2]
    pg = pg * ratio + g[3]
    pg = pg * ratio + g[4]
    pg = pg * ratio + g[5]
    pg = pg * ratio + g[6]
    pg = pg * ratio + g[7]
    pg = pg * ratio + g[8]
    pg = pg * ratio + g[9]
    pg = pg * ratio + g[10]
    c = rad_coef
    pr = c[0] * ratio + c[1]
    pr = pr * ratio + c[2]
    pr = pr * ratio + c[3]
    pr = pr * ratio + c[4]
    pr = pr * ratio + c[5]
    pr = pr * ratio + c[6]
    x = pg if gas else pr
    return x, k, s, t_ref


@kernel(inline=True)
def _step(x, k, s):
    """One Newton step on s x + k x^4 = 1: (new x, step)."""
    x3 = x * x * x
    dx = (s * x + k * (x3 * x) - 1.0) / (s + 4.0 * k * x3)
    return x - dx, dx


@kernel(inline=True)
def _finish(r, rho, u, m, temp, st, upres, uvel):
    """get_idealplusrad_pres / get_idealplusrad_spsoundi in Phantom's order (T**3 as T*T*T), then code
    units; NaN for the statuses in ALL_NAN."""
    pres = (RG * rho / m + ARAD * (temp * temp * temp) / 3.0) * temp
    gamma = 1.0 + pres / (u * rho)
    cs = np.sqrt(gamma * pres / rho)
    ponrho = (pres / upres) / r
    cs = cs / uvel
    bad = (st == 1) | (st == 2) | (st == 3) | (st == 4) | (st == 7)
    nan = np.nan
    return (nan if bad else ponrho), (nan if bad else cs), (nan if bad else temp), (nan if bad else gamma)


@kernel(inline=True)
def _classify(r, uu, rho, u, ok):
    """Status (precedence: bad input > u<0 > rho<0 > cgs overflow > rho=0 > u=0 > ok/unconverged).

    Written as a chain of selects (no early returns) so that the main loop vectorises;
    (x - x == 0) is False for nan and +-inf."""
    st = np.int8(0) if ok else np.int8(7)
    st = np.int8(6) if uu == 0.0 else st
    st = np.int8(5) if r == 0.0 else st
    st = np.int8(4) if not ((rho - rho == 0.0) & (u - u == 0.0)) else st
    st = np.int8(3) if r < 0.0 else st
    st = np.int8(2) if uu < 0.0 else st
    st = np.int8(1) if not ((r - r == 0.0) & (uu - uu == 0.0)) else st
    return st


@kernel(inline=True)
def _point(r, uu, m, udens, uergg, upres, uvel, gas_coef, rad_coef, rtol, nfix):
    """One particle with exactly ``nfix`` Newton steps (status 7 if the stopping test then fails)."""
    rho = r * udens
    u = uu * uergg
    x, k, s, t_ref = _guess(rho, u, m, gas_coef, rad_coef)
    x, dx = _step(x, k, s)
    if nfix == 2:
        x, dx = _step(x, k, s)
    adx = abs(dx)
    ok = (adx <= rtol * x) | (STEP_BOUND_C * adx * adx <= rtol * x)  # '7' is provisional: see _finish_unconverged
    st = _classify(r, uu, rho, u, ok)
    t = 0.0 if ((st == 5) | (st == 6)) else x * t_ref
    ponrho, cs, temp, gamma = _finish(r, rho, u, m, t, st, upres, uvel)
    it = nfix if ((st == 0) | (st == 7)) else 0
    return ponrho, cs, temp, gamma, it, st


@kernel(inline=True)
def _loop(rho_c, u_c, mu, mstride, udens, uergg, upres, uvel, gas_coef, rad_coef, rtol, nfix,
          ponrho, cs, temp, gamma, iters, status):
    n = rho_c.shape[0]
    if mstride == 0:  # one mu for all: a separate loop, since a strided load would stop vectorisation
        m = mu[0]
        for i in range(n):
            ponrho[i], cs[i], temp[i], gamma[i], iters[i], status[i] = _point(
                rho_c[i], u_c[i], m, udens, uergg, upres, uvel, gas_coef, rad_coef, rtol, nfix)
    else:
        for i in range(n):
            ponrho[i], cs[i], temp[i], gamma[i], iters[i], status[i] = _point(
                rho_c[i], u_c[i], mu[i], udens, uergg, upres, uvel, gas_coef, rad_coef, rtol, nfix)


@kernel
def _main(rho_c, u_c, mu, mstride, udens, uergg, upres, uvel, gas_coef, rad_coef, rtol, nfix,
          ponrho, cs, temp, gamma, iters, status):
    """The fused pass over all particles, ``nfix`` (1 or 2) Newton steps each.  Each branch passes
    nfix as a literal, so that the inlined loop is compiled with the step count fixed (unrolled)."""
    if nfix == 1:
        _loop(rho_c, u_c, mu, mstride, udens, uergg, upres, uvel, gas_coef, rad_coef, rtol, 1,
              ponrho, cs, temp, gamma, iters, status)
    else:
        _loop(rho_c, u_c, mu, mstride, udens, uergg, upres, uvel, gas_coef, rad_coef, rtol, 2,
              ponrho, cs, temp, gamma, iters, status)


@kernel
def _finish_unconverged(rho_c, u_c, mu, mstride, udens, uergg, upres, uvel, gas_coef, rad_coef, rtol,
                        nfix, maxiter, ponrho, cs, temp, gamma, iters, status):
    """Newton from the first guess again, under the stopping test, for particles left at status 7."""
    for i in range(rho_c.shape[0]):
        if status[i] != 7:
            continue
        r = rho_c[i]
        uu = u_c[i]
        m = mu[i * mstride]
        rho = r * udens
        u = uu * uergg
        x, k, s, t_ref = _guess(rho, u, m, gas_coef, rad_coef)
        it = 0
        st = 7
        while it < maxiter:
            x, dx = _step(x, k, s)
            it += 1
            if it < nfix:
                continue
            adx = abs(dx)
            if adx <= rtol * x or STEP_BOUND_C * adx * adx <= rtol * x:
                st = 0
                break
        iters[i] = it
        status[i] = st
        ponrho[i], cs[i], temp[i], gamma[i] = _finish(r, rho, u, m, x * t_ref, st, upres, uvel)


def evaluate(rho_code: ArrayLike, u_code: ArrayLike, mu: ArrayLike, units: Units, rtol: float = 1e-15,
             maxiter: int = MAXITER) -> dict:
    """The whole of eos.f90 case(12) for every particle (any N, 0 included): ponrho, sound_speed
    (code units), temperature [K], gamma, iterations, status (ST_* codes)."""
    rho_code = np.ascontiguousarray(rho_code, dtype=np.float64)
    u_code = np.ascontiguousarray(u_code, dtype=np.float64)
    n = rho_code.shape[0]
    mu = np.asarray(mu, dtype=np.float64)
    if mu.ndim == 0 or mu.size == 1:
        mu, mstride = np.ascontiguousarray(mu.reshape(1)), 0
    else:
        mu, mstride = np.ascontiguousarray(np.broadcast_to(mu, (n,))), 1
    out = {name: np.empty(n) for name in ("ponrho", "sound_speed", "temperature", "gamma")}
    iters = np.empty(n, dtype=np.int64)
    status = np.empty(n, dtype=np.int8)
    nfix = newton_steps_needed(rtol)
    args = (rho_code, u_code, mu, mstride, units.unit_density, units.unit_ergg, units.unit_pressure,
            units.unit_velocity, GAS_GUESS, RAD_GUESS, float(rtol), nfix)
    outs = (out["ponrho"], out["sound_speed"], out["temperature"], out["gamma"], iters, status)
    _main(*args, *outs)
    _finish_unconverged(*args, int(maxiter), *outs)
    out["iterations"] = iters
    out["status"] = status
    return out
