"""Ideal gas plus radiation: ieos 12 (Phantom's ``eos_idealplusrad``, eos.f90 case(12)).

In cgs (rho_cgs = rho*unit_density, u_cgs = u*unit_ergg) the temperature solves

    u rho = 1.5 Rg rho T/mu + a T^4                 (1.5 is Phantom's ``gasfac``, whatever gamma is)

and then  P = (Rg rho/mu + a T^3/3) T,  gamma = 1 + P/(rho u) (an *output*),  cs = sqrt(gamma P/rho),
returned as Phantom does: ponrho = (P/unit_pressure)/rho, cs/unit_velocity, T in K, gamma.

Solver (ours, not Phantom's)
----------------------------
Phantom runs Newton on the dimensional quartic from the gas-only temperature (or from temp_in),
stopping at |dT| <= 1e-15 T, at most 1000 iterations; from a gas guess far above the root it needs
~log(T_gas/T)/log(4/3) iterations and can run out (it then warns and returns the unconverged value),
or overflow in T^4 and return NaN.  We solve the same equation, scaled so that the root lies in
[0.72, 1]:

* T_gas = u mu/(1.5 Rg) and T_rad = (u rho/a)^(1/4) bound the root from above;
* gas side (T_gas <= T_rad): T = x T_gas with  x + q^4 x^4 = 1,  q = T_gas/T_rad in [0, 1];
* radiation side:            T = z T_rad with  s z + z^4 = 1,    s = T_rad/T_gas in [0, 1);
* x(q) and z(s) start from polynomial fits (degree 10 and 6, fitted at import to the exact roots on
  Chebyshev nodes; first guess good to ~1e-5), then Newton on the scaled equation.  Every particle
  takes ``newton_steps_needed(rtol)`` steps (2 at rtol < ~1e-9, else 1, from the a-priori bound on
  the guess); then a particle is converged when its last step satisfies |dx| <= rtol x (Phantom's
  test) or C dx^2 <= rtol x, which (quadratic convergence, |f''/2f'| <= 2.2 on the scaled equations,
  C = 4) bounds the error left below rtol.  Particles failing the test keep iterating under a mask
  (none do in practice), up to MAXITER, and are NaN and flagged if they still fail.  The scaled
  residuals are O(1), so nothing stalls above round-off even at rtol = 1e-16.

The result does not depend on any initial guess, so ``temperature`` (Phantom's temp_in) is not used.
``eos_rtol`` (default 1e-15, Phantom's own tolerance) is a phantom-eos solver setting, not a Phantom
option.  :func:`evaluate_numpy` is the readable reference; :func:`evaluate_numba` is the same
algorithm, the same operations in the same order, as one fused loop that LLVM vectorises (tested
bit-for-bit equal).  It is used from NUMBA_MIN_N particles on when numba is importable: ~20 ns
per particle against ~290 ns for the numpy version (benchmarks/bench_idealplusrad.py), and Phantom's
320-500 ns (cold) / 40-90 ns (warm).

Decided behaviour on hard cases
-------------------------------
* u = 0: T = 0, P = 0, gamma = 1 + 0/0 = NaN, cs = NaN, as Phantom; flagged (cs/gamma are NaN).
* u < 0: no non-negative root (1.5 Rg T/mu + a T^4/rho >= 0).  Phantom returns whatever its Newton
  reaches after 1000 oscillating iterations (a negative "temperature") with a warning; we return NaN
  in every output and flag it.
* rho = 0 (u > 0): the equation degenerates to a T^4 = 0: T = 0; P/rho = 0/0, cs and gamma NaN as in
  Phantom (whose T is a denormal left over from the underflow of T^4); flagged.
* rho < 0: NaN everywhere, flagged.
* rho -> 0 (tiny, positive): T -> T_rad (radiation-dominated), finite.
* NaN/inf rho or u (or rho*unit_density, u*unit_ergg overflowing): NaN outputs (compute() counts
  non-finite inputs; an overflow in the cgs conversion is flagged here).
* Where Phantom's Newton fails (its gas guess 1e10 x or more above the root: iterations run out or
  T^4 overflows to NaN) we return the converged root: these are Phantom failures, not reproduced.
"""
from __future__ import annotations

import numpy as np

from ...constants import Rg, radconst
from ..common import MU
from ..registry import EOSState, ParamSpec, register

GASFAC = 1.5  # Phantom's hard-coded monatomic factor (not gamma)
GASFAC_RG = GASFAC * Rg
INV_SQRT_A = 1.0 / np.sqrt(radconst)
#: bound used by the predictive stop: |error after a step| <~ C dx^2 on the scaled equations
STEP_BOUND_C = 4.0
MAXITER = 30
#: below this many particles the numpy reference is used (numba's call overhead/JIT are not worth it)
NUMBA_MIN_N = 2000

EOS_RTOL = ParamSpec("eos_rtol", 1e-15, "phantom-eos temperature solver relative tolerance (not a Phantom option; "
                     "Phantom's own eos_idealplusrad tolerance is 1e-15)", minimum=1e-16, maximum=0.1)

FLAG_U_NEG = "u < 0: no non-negative temperature solves the gas+radiation energy (Phantom iterates to garbage); NaN"
FLAG_U_ZERO = "u = 0: T = 0, P = 0, gamma = 1+0/0 and cs are NaN (as Phantom)"
FLAG_RHO_ZERO = "rho = 0: P/rho = 0/0, cs and gamma NaN (as Phantom), T = 0"
FLAG_RHO_NEG = "rho < 0: no physical temperature; NaN"
FLAG_CGS = "rho*unit_density or u*unit_ergg not finite (overflow); NaN"
FLAG_UNCONVERGED = "temperature iteration did not converge; NaN"


# ------------------------------------------------------------------------------ first guess ---------------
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


GAS_GUESS = _fit_first_guess(_exact_x, 10)
RAD_GUESS = _fit_first_guess(_exact_z, 6)


def _guess_error() -> float:
    """Worst error of the two first guesses on a fine grid (~1e-5), for the a-priori step count."""
    t = np.linspace(0.0, 1.0, 4001)
    return float(max(np.max(np.abs(_horner(GAS_GUESS, t) - _exact_x(t))),
                     np.max(np.abs(_horner(RAD_GUESS, t) - _exact_z(t)))))


def _horner(coef: np.ndarray, t: np.ndarray) -> np.ndarray:
    out = np.full_like(t, coef[0])
    for c in coef[1:]:
        out = out * t + c
    return out


GUESS_ERROR = _guess_error()


def newton_steps_needed(rtol: float) -> int:
    """Newton steps every particle takes before its convergence test (from the a-priori bound on the
    first guess): 1 if C e0^2 already meets rtol, else 2 (enough for any rtol >= 1e-16)."""
    e0 = GUESS_ERROR
    return 1 if STEP_BOUND_C * e0 * e0 <= 0.5 * rtol else 2


# status codes (int8) shared by both implementations
ST_OK, ST_BAD_INPUT, ST_U_NEG, ST_RHO_NEG, ST_CGS, ST_RHO_ZERO, ST_U_ZERO, ST_UNCONVERGED = range(8)
STATUS_FLAGS = {ST_U_NEG: FLAG_U_NEG, ST_RHO_NEG: FLAG_RHO_NEG, ST_CGS: FLAG_CGS, ST_RHO_ZERO: FLAG_RHO_ZERO,
                ST_U_ZERO: FLAG_U_ZERO, ST_UNCONVERGED: FLAG_UNCONVERGED}
#: statuses whose every output is NaN
_ALL_NAN = (ST_BAD_INPUT, ST_U_NEG, ST_RHO_NEG, ST_CGS, ST_UNCONVERGED)


# ------------------------------------------------------------------------- numpy reference ----------------
def classify_numpy(rho_code, u_code, rho_cgs, u_cgs) -> np.ndarray:
    """Status per particle (precedence: bad input > u<0 > rho<0 > cgs overflow > rho=0 > u=0 > ok)."""
    with np.errstate(invalid="ignore"):
        conds = [~(np.isfinite(rho_code) & np.isfinite(u_code)), u_code < 0.0, rho_code < 0.0,
                 ~(np.isfinite(rho_cgs) & np.isfinite(u_cgs)), rho_code == 0.0, u_code == 0.0]
    codes = [ST_BAD_INPUT, ST_U_NEG, ST_RHO_NEG, ST_CGS, ST_RHO_ZERO, ST_U_ZERO]
    return np.select(conds, codes, ST_OK).astype(np.int8)


def solve_temperature_numpy(rho_cgs, u_cgs, mu, rtol: float = 1e-15, maxiter: int = MAXITER):
    """T [K] solving u rho = 1.5 Rg rho T/mu + a T^4 for finite rho > 0, u > 0 (cgs arrays).

    Every particle takes ``newton_steps_needed(rtol)`` Newton steps; after that only the particles
    whose last step failed the convergence test keep iterating (a mask of unconverged particles),
    up to ``maxiter``.  Returns (T, iterations, converged)."""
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
        x = np.where(gas, _horner(GAS_GUESS, ratio), _horner(RAD_GUESS, ratio))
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
    """The whole of eos.f90 case(12) on arrays (the readable reference for the numba kernel)."""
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
    bad = np.isin(status, _ALL_NAN)
    for arr in (ponrho, cs, temp, gamma):
        arr[bad] = np.nan
    return {"ponrho": ponrho, "sound_speed": cs, "temperature": temp, "gamma": gamma, "iterations": iters,
            "status": status}


# ------------------------------------------------------------------------------ numba kernel --------------
_KERNELS = None
_NUMBA_ERROR: str | None = None


def _build_kernels():
    """The numba version of evaluate_numpy: one fused, branch-light loop (so LLVM can vectorise it), the
    first ``nfix`` Newton steps unrolled (one kernel per nfix), and a scalar pass continuing Newton for
    the rare particles whose convergence test failed.  Same operations in the same order as numpy."""
    import numba

    if GAS_GUESS.shape != (11,) or RAD_GUESS.shape != (7,):  # the kernel's Horner is unrolled for these
        raise ValueError("numba kernel expects first-guess polynomials of degree 10 and 6")
    gasfac_rg, inv_sqrt_a, cbound, rg, arad = GASFAC_RG, INV_SQRT_A, STEP_BOUND_C, Rg, radconst
    jit = numba.njit(cache=True, nogil=True, error_model="numpy")
    inl = numba.njit(cache=True, nogil=True, error_model="numpy", inline="always")

    @inl
    def guess(rho, u, m, gas_coef, rad_coef):
        t_gas = u * m / gasfac_rg
        t_rad = np.sqrt(np.sqrt(u) * np.sqrt(rho) * inv_sqrt_a)
        gas = t_gas <= t_rad
        t_ref = t_gas if gas else t_rad
        t_big = t_rad if gas else t_gas
        ratio = t_ref / t_big if t_big > 0.0 else 0.0
        r2 = ratio * ratio
        k = r2 * r2 if gas else 1.0
        s = 1.0 if gas else ratio
        # Horner unrolled by hand (a loop here would be an inner loop and stop vectorisation);
        # the same operations as _horner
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

    @inl
    def step(x, k, s):
        x3 = x * x * x
        dx = (s * x + k * (x3 * x) - 1.0) / (s + 4.0 * k * x3)
        return x - dx, dx

    @inl
    def finish(r, rho, u, m, temp, st, upres, uvel):
        pres = (rg * rho / m + arad * (temp * temp * temp) / 3.0) * temp
        gamma = 1.0 + pres / (u * rho)
        cs = np.sqrt(gamma * pres / rho)
        ponrho = (pres / upres) / r
        cs = cs / uvel
        bad = (st == 1) | (st == 2) | (st == 3) | (st == 4) | (st == 7)
        nan = np.nan
        return (nan if bad else ponrho), (nan if bad else cs), (nan if bad else temp), (nan if bad else gamma)

    @inl
    def classify(r, uu, rho, u, ok):
        # written as a chain of selects (no early returns) so that the main loop vectorises;
        # (x - x == 0) is False for nan and +-inf.  Precedence as classify_numpy.
        st = np.int8(0) if ok else np.int8(7)
        st = np.int8(6) if uu == 0.0 else st
        st = np.int8(5) if r == 0.0 else st
        st = np.int8(4) if not ((rho - rho == 0.0) & (u - u == 0.0)) else st
        st = np.int8(3) if r < 0.0 else st
        st = np.int8(2) if uu < 0.0 else st
        st = np.int8(1) if not ((r - r == 0.0) & (uu - uu == 0.0)) else st
        return st

    @inl
    def point(r, uu, m, udens, uergg, upres, uvel, gas_coef, rad_coef, rtol, nfix):
        rho = r * udens
        u = uu * uergg
        x, k, s, t_ref = guess(rho, u, m, gas_coef, rad_coef)
        x, dx = step(x, k, s)
        if nfix == 2:
            x, dx = step(x, k, s)
        adx = abs(dx)
        ok = (adx <= rtol * x) | (cbound * adx * adx <= rtol * x)  # '7' is provisional: see finish_unconverged
        st = classify(r, uu, rho, u, ok)
        t = 0.0 if ((st == 5) | (st == 6)) else x * t_ref
        ponrho, cs, temp, gamma = finish(r, rho, u, m, t, st, upres, uvel)
        it = nfix if ((st == 0) | (st == 7)) else 0
        return ponrho, cs, temp, gamma, it, st

    def make_main(nfix):
        @jit
        def main(rho_c, u_c, mu, mstride, udens, uergg, upres, uvel, gas_coef, rad_coef, rtol,
                 ponrho, cs, temp, gamma, iters, status):
            n = rho_c.shape[0]
            if mstride == 0:  # one mu for all: a separate loop, since a strided load would stop vectorisation
                m = mu[0]
                for i in range(n):
                    ponrho[i], cs[i], temp[i], gamma[i], iters[i], status[i] = point(
                        rho_c[i], u_c[i], m, udens, uergg, upres, uvel, gas_coef, rad_coef, rtol, nfix)
            else:
                for i in range(n):
                    ponrho[i], cs[i], temp[i], gamma[i], iters[i], status[i] = point(
                        rho_c[i], u_c[i], mu[i], udens, uergg, upres, uvel, gas_coef, rad_coef, rtol, nfix)
        return main

    main1 = make_main(1)
    main2 = make_main(2)

    @jit
    def finish_unconverged(rho_c, u_c, mu, mstride, udens, uergg, upres, uvel, gas_coef, rad_coef, rtol,
                           nfix, maxiter, ponrho, cs, temp, gamma, iters, status):
        for i in range(rho_c.shape[0]):
            if status[i] != 7:
                continue
            r = rho_c[i]
            uu = u_c[i]
            m = mu[i * mstride]
            rho = r * udens
            u = uu * uergg
            x, k, s, t_ref = guess(rho, u, m, gas_coef, rad_coef)
            it = 0
            st = 7
            while it < maxiter:
                x, dx = step(x, k, s)
                it += 1
                if it < nfix:
                    continue
                adx = abs(dx)
                if adx <= rtol * x or cbound * adx * adx <= rtol * x:
                    st = 0
                    break
            iters[i] = it
            status[i] = st
            ponrho[i], cs[i], temp[i], gamma[i] = finish(r, rho, u, m, x * t_ref, st, upres, uvel)

    return main1, main2, finish_unconverged


def _kernels():
    global _KERNELS, _NUMBA_ERROR
    if _KERNELS is None and _NUMBA_ERROR is None:
        try:
            _KERNELS = _build_kernels()
        except Exception as exc:  # pragma: no cover - numba is optional
            _NUMBA_ERROR = f"numba unavailable: {exc}"
    return _KERNELS


def numba_available() -> bool:
    return _kernels() is not None


def evaluate_numba(rho_code, u_code, mu, units, rtol: float = 1e-15, maxiter: int = MAXITER) -> dict:
    """Same algorithm and results as :func:`evaluate_numpy`, as a compiled loop."""
    kernels = _kernels()
    if kernels is None:
        raise RuntimeError(_NUMBA_ERROR or "numba unavailable")
    main1, main2, finish_unconverged = kernels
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
            units.unit_velocity, GAS_GUESS, RAD_GUESS, float(rtol))
    outs = (out["ponrho"], out["sound_speed"], out["temperature"], out["gamma"], iters, status)
    (main1 if nfix == 1 else main2)(*args, *outs)
    finish_unconverged(*args, nfix, int(maxiter), *outs)
    out["iterations"] = iters
    out["status"] = status
    return out


def evaluate(rho_code, u_code, mu, units, rtol: float = 1e-15, backend: str = "auto") -> dict:
    """Dispatch: ``backend`` 'numpy', 'numba', or 'auto' (numba for >= NUMBA_MIN_N particles if available)."""
    n = np.shape(rho_code)[0]
    if backend == "numba" or (backend == "auto" and n >= NUMBA_MIN_N and numba_available()):
        return evaluate_numba(rho_code, u_code, mu, units, rtol)
    return evaluate_numpy(rho_code, u_code, mu, units, rtol)


# ------------------------------------------------------------------------------ the model -----------------
@register(12, "ideal gas plus radiation pressure", needs=("u",), optional=("temperature",),
          yields=("pressure", "sound_speed", "temperature", "gamma"), parameters=(MU, EOS_RTOL),
          iterative=True, tolerance=1e-12)
def idealplusrad(state: EOSState, p, backend: str = "auto") -> dict:
    """eos.f90 case(12): T from (rho, u) in cgs, then P, cs, gamma; back to code units as Phantom does.
    ``state.temperature`` (Phantom's temp_in, only a Newton start there) is not needed."""
    out = evaluate(state.rho, state.u, p.mu, state.units, p.eos_rtol, backend)
    status = out.pop("status")
    out["converged"] = (status == ST_OK) | (status == ST_RHO_ZERO) | (status == ST_U_ZERO)
    out["flags"] = {reason: status == code for code, reason in STATUS_FLAGS.items()}
    return out
