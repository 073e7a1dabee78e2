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
  C = 4) bounds the error left below rtol.  Particles failing the test keep iterating (a second
  pass over just those; none in practice), up to MAXITER, and are NaN and flagged if they still
  fail.  The scaled residuals are O(1), so nothing stalls above round-off even at rtol = 1e-16.

The result does not depend on any initial guess, so ``temperature`` (Phantom's temp_in) is not used.
``eos_rtol`` (default 1e-15, Phantom's own tolerance) is a phantom-eos solver setting, not a Phantom
option.  The one implementation is the compiled kernel in :mod:`.kernels` (one fused loop that LLVM
vectorises, for every N); its speed, and Phantom's own loop timed in the same run, are in
docs/performance.md and docs/benchmarks.md (benchmarks/bench_idealplusrad.py, bench_vs_phantom.py).
The readable numpy statement of the same algorithm, the same operations in the same order, is the test
oracle ``tests/oracles/idealplusrad.py`` (held bit-for-bit equal to the kernel by the tests).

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

from ...params import Params
from ..common import MU
from ..registry import EOSState, ParamSpec, register
from .kernels import ST_CGS, ST_OK, ST_RHO_NEG, ST_RHO_ZERO, ST_U_NEG, ST_U_ZERO, ST_UNCONVERGED, evaluate  # noqa: F401

EOS_RTOL = ParamSpec("eos_rtol", 1e-15, "phantom-eos temperature solver relative tolerance (not a Phantom option; "
                     "Phantom's own eos_idealplusrad tolerance is 1e-15)", minimum=1e-16, maximum=0.1)

FLAG_U_NEG = "u < 0: no non-negative temperature solves the gas+radiation energy (Phantom iterates to garbage); NaN"
FLAG_U_ZERO = "u = 0: T = 0, P = 0, gamma = 1+0/0 and cs are NaN (as Phantom)"
FLAG_RHO_ZERO = "rho = 0: P/rho = 0/0, cs and gamma NaN (as Phantom), T = 0"
FLAG_RHO_NEG = "rho < 0: no physical temperature; NaN"
FLAG_CGS = "rho*unit_density or u*unit_ergg not finite (overflow); NaN"
FLAG_UNCONVERGED = "temperature iteration did not converge; NaN"

STATUS_FLAGS = {ST_U_NEG: FLAG_U_NEG, ST_RHO_NEG: FLAG_RHO_NEG, ST_CGS: FLAG_CGS, ST_RHO_ZERO: FLAG_RHO_ZERO,
                ST_U_ZERO: FLAG_U_ZERO, ST_UNCONVERGED: FLAG_UNCONVERGED}


def outputs_from(out: dict) -> dict:
    """The model's result from :func:`.kernels.evaluate`'s: ``status`` becomes ``converged`` and flags."""
    out = dict(out)
    status = out.pop("status")
    out["converged"] = (status == ST_OK) | (status == ST_RHO_ZERO) | (status == ST_U_ZERO)
    out["flags"] = {reason: status == code for code, reason in STATUS_FLAGS.items()}
    return out


@register(12, "ideal gas plus radiation pressure", needs=("u",), optional=("temperature",),
          yields=("pressure", "sound_speed", "temperature", "gamma"), parameters=(MU, EOS_RTOL),
          iterative=True, tolerance=1e-12, temperature_range=(2.7, 1e10), temperature_input="unused")
def idealplusrad(state: EOSState, p: Params) -> dict:
    """eos.f90 case(12): T from (rho, u) in cgs, then P, cs, gamma; back to code units as Phantom does.
    ``state.temperature`` (Phantom's temp_in, only a Newton start there) is not needed."""
    return outputs_from(evaluate(state.rho, state.u, p.mu, state.units, p.eos_rtol))
