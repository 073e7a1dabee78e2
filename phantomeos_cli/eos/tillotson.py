"""Tillotson (1962) equation of state for solids: ieos 23 (Phantom's ``eos_tillotson``).

Everything is evaluated in cgs, as Phantom does: rho_cgs = rho*unit_density, u_cgs = u*unit_ergg,
and the branch is chosen on those cgs values:

* compressed or cold (``rho_cgs >= rho_0`` or ``u_cgs < u_iv``): P_c, c_c^2;
* intermediate (``rho_cgs < rho_0`` and ``u_iv <= u_cgs < u_cv``): P and c^2 both interpolated
  linearly in u between the compressed and expanded forms;
* expanded hot (``rho_cgs < rho_0`` and ``u_cgs >= u_cv``): P_e, c_e^2.

With eta = rho/rho_0, mu = eta - 1, nu = 1/eta - 1 (Kegerreis et al. 2019), omega = u/(u_0 eta^2) + 1:

    P_c = (a + b/omega) rho u + A mu + B mu^2
    P_e = a rho u + (b rho u/omega + A mu exp(-beta nu)) exp(-alpha nu^2)

The squared sound speed is floored at A/rho_0 (``cs = sqrt(A/rho_0)`` whenever c^2 < A/rho_0, so a
negative c^2 never gives NaN).  Phantom returns ``ponrho = P_cgs/(unit_pressure*rho)`` and
``cs = cs_cgs/unit_velocity``; the internal ``gamma = cs^2 rho/P`` is not returned and no temperature
is set (Phantom leaves ``tempi`` untouched), so this model yields pressure and sound speed only.

Decided behaviour on hard cases (all as Phantom):
* rho = 0: eta = 0, nu = inf, 0*inf terms give NaN -> P/rho = NaN; counted in the flags.
* u < 0: accepted, evaluated with the same formulas (Phantom does not check it).
* negative pressures (cold expanded states, eta < 1 and small u) are returned as they are.

Parameters: rho_0, aparam, bparam, A, B, alpha_t, beta_t, u_0 are Phantom's .in options (basalt
defaults, all with ``min=0`` in read_options).  u_iv and u_cv are hard-coded basalt values in Phantom
and *cannot* be set at run time there; we accept them through ``--set`` only (never from a .in file,
where Phantom would not read them), so other materials (granite, ice, iron) can be evaluated.

Implementation: one compiled pass (:func:`_tillotson`) does everything per particle: rho from h when the state
carries h (``from_h``), the cgs conversion, the branch, P and c^2 of the form(s) it needs, the floor, the
conversion back (P/rho = P_cgs/(unit_pressure rho), then P = P/rho*rho), cs and a status code (its speed, and
Phantom's loop timed in the same run: docs/performance.md, docs/benchmarks.md). exp is the C library's, as
gfortran's code calls it (an argument that underflows goes in as -inf, which libm answers with the same +0
without its slow underflow path: :func:`_exp`); numpy's vectorised exp, which the masked numpy version used
before this kernel (run below a size threshold) differs from libm in the last bit for a few percent of
arguments on AVX-512 machines. That numpy version is now the test oracle ``tests/oracles/closed_forms.py``,
with libm's exp the tests hold the two bit for bit equal; the kernel reproduces Phantom's reference table to
its tolerance.
Near P = 0 (cold expanded states, A mu cancelling (a + b/omega) rho u) relative errors against any
reference are large by nature; Phantom's float64 formula has the same.
"""
from __future__ import annotations

import numpy as np

from ..params import Params
from .backend import kernel
from .common import (
    block_size,
    check_types,
    density_args,
    density_block,
    density_of,
    flags_from_status,
    outputs,
    scalar,
    unclean,
)
from .registry import EOSState, ParamSpec, register

_MATERIAL = "material-dependent Tillotson parameter"

RHO_0 = ParamSpec("rho_0", 2.7, "reference (zero-pressure) density, g/cm^3 (basalt default)", infile_key="rho_0",
                  minimum=0.0)
APARAM = ParamSpec("aparam", 0.5, f"{_MATERIAL} a, dimensionless", infile_key="aparam", minimum=0.0)
BPARAM = ParamSpec("bparam", 1.5, f"{_MATERIAL} b, dimensionless", infile_key="bparam", minimum=0.0)
A_PARAM = ParamSpec("A", 2.67e11, f"{_MATERIAL} A, erg/cm^3 (also sets the cs floor sqrt(A/rho_0))",
                    infile_key="A", minimum=0.0)
B_PARAM = ParamSpec("B", 2.67e11, f"{_MATERIAL} B, erg/cm^3", infile_key="B", minimum=0.0)
ALPHA_T = ParamSpec("alpha_t", 5.0, f"{_MATERIAL} alpha, dimensionless (Phantom's module variable 'alpha')",
                    infile_key="alpha_t", minimum=0.0)
BETA_T = ParamSpec("beta_t", 5.0, f"{_MATERIAL} beta, dimensionless (Phantom's module variable 'beta')",
                   infile_key="beta_t", minimum=0.0)
U_0 = ParamSpec("u_0", 4.87e12, f"{_MATERIAL} u_0, erg/g", infile_key="u_0", minimum=0.0)
# Not run-time options in Phantom (hard-coded basalt values): --set only, no .in key on purpose.
U_IV = ParamSpec("u_iv", 4.72e10, "specific energy of incipient vaporisation, erg/g; fixed to basalt in Phantom "
                 "(not a .in option there); settable here with --set only", minimum=0.0)
U_CV = ParamSpec("u_cv", 1.82e11, "specific energy of complete vaporisation, erg/g; fixed to basalt in Phantom "
                 "(not a .in option there); settable here with --set only", minimum=0.0)

PARAMETERS = (RHO_0, APARAM, BPARAM, A_PARAM, B_PARAM, ALPHA_T, BETA_T, U_0, U_IV, U_CV)

FLAG_RHO_ZERO = "rho = 0 (Phantom gives P/rho = NaN: eta = 0, nu = inf)"


ST_RHO_ZERO = 1


#: exp(x) is +0 in float64 for every x below this: the exact value is under half the smallest subnormal
#: below -1075 ln 2 = -745.133...
EXP_ZERO = -746.0


@kernel(inline=True)
def _exp(x):
    """libm's exp(x), bit for bit, with arguments below EXP_ZERO passed as -inf: libm returns +0 for both, but
    for a finite argument through its underflow path, slower than an ordinary call, while -inf exits at once
    (``benchmarks/bench_libm_exp.py`` times the three). A select, not a branch: a branch around the call is
    vectorised into calls on every lane and a mask, the call made anyway. NaN (x < EXP_ZERO is False) goes to
    exp as it is. Strongly expanded states (eta below ~0.08 gives -alpha nu^2 below -746 with Phantom's basalt
    alpha) take this path in every particle."""
    return np.exp(-np.inf if x < EXP_ZERO else x)


@kernel(inline=True)
def _point(r, uu, udens, uergg, upres, uvel, rho_0, a, b, A, B, alpha, beta, u_0, u_iv, u_cv, cs2_min, denom):
    """(P, cs, status) in code units of one particle: equationofstate_tillotson in cgs, Phantom's order."""
    rho = r * udens
    u = uu * uergg
    eta = rho / rho_0
    mu = eta - 1.0
    nu = 1.0 / eta - 1.0
    omega = u / (u_0 * (eta * eta)) + 1.0
    # Phantom's branch tests, on cgs values (NaN fails every comparison -> compressed unless u < u_iv)
    compressed = (rho >= rho_0) or (u < u_iv)
    hybrid = (not compressed) and (rho < rho_0) and (u < u_cv)
    pc = 0.0
    cc2 = 0.0
    pe = 0.0
    ce2 = 0.0
    if compressed or hybrid:  # compressed/cold form (P_c, c_c^2)
        pc = (a + b / omega) * rho * u + A * mu + B * (mu * mu)
        pr_rho = pc / rho
        cc2 = (pr_rho * (1.0 + a + b / omega)
               + b * (omega - 1.0) / (omega * omega) * (2.0 * u - pr_rho)
               + 1.0 / rho * (A + B * (eta * eta - 1.0)))
    if not compressed:  # expanded-hot form (P_e, c_e^2)
        exp_alpha = _exp(-alpha * (nu * nu))
        exp_beta = _exp(-beta * nu)
        pe = a * rho * u + (b * rho * u / omega + A * mu * exp_beta) * exp_alpha
        pr_rho = pe / rho
        eta2 = eta * eta
        ce2 = (pr_rho * (1.0 + a + b / omega * exp_alpha)
               + (b * rho * u / ((omega * omega) * eta2)
                  * (1.0 / (u_0 * rho) * (2.0 * u - pr_rho) + 2.0 * alpha * nu * omega / rho_0)
                  + A / rho_0 * (1.0 + mu / eta2 * (beta + 2.0 * alpha * nu - eta)) * exp_beta) * exp_alpha)
    if compressed:
        pres = pc
        c2 = cc2
    elif hybrid:  # linear in u between the two forms
        wu = u - u_iv
        wc = u_cv - u
        pres = (wu * pe + wc * pc) * denom
        c2 = (wu * ce2 + wc * cc2) * denom
    else:
        pres = pe
        c2 = ce2
    c = np.sqrt(cs2_min if c2 < cs2_min else c2)  # Phantom's floor: strict '<' (a NaN c^2 stays NaN)
    ponrho = pres / (upres * r)
    return ponrho * r, c / uvel, (1 if r == 0.0 else 0)


@kernel(inline=True)
def _loop(from_h, d, u, units, material, o):
    dens, pres, cs, status = o
    udens, uergg, upres, uvel = units
    rho_0, a, b, A, B, alpha, beta, u_0, u_iv, u_cv = material
    cs2_min = A / rho_0
    denom = 1.0 / (u_cv - u_iv)
    nflag = 0
    nbad_type = 0
    nunclean = 0
    n = pres.shape[0]
    step = block_size(from_h, n)
    for blk in range((n + step - 1) // step):  # blocks of particles, see common.density_block
        b0 = blk * step
        m = min(step, n - b0)
        nbad_type += density_block(from_h, d, dens, b0, m)
        for j in range(m):
            i = b0 + j
            r = density_of(i, from_h, d, dens)
            uu = u[i]
            P, c, st = _point(r, uu, udens, uergg, upres, uvel, rho_0, a, b, A, B, alpha, beta, u_0, u_iv, u_cv,
                              cs2_min, denom)
            pres[i] = P
            cs[i] = c
            if st != 0:  # status is zeroed (calloc: untouched pages cost nothing)
                status[i] = st
            nflag += st
            nunclean += unclean(r, st, P, c, uu)
    return nflag, nbad_type, nunclean


@kernel
def _tillotson(from_h, d, u, units, material, o):
    """Every particle in one pass (``d``: common.density_args' tuple; ``units``: unit_density, unit_ergg,
    unit_pressure, unit_velocity; ``material``: rho_0, a, b, A, B, alpha, beta, u_0, u_iv, u_cv; ``o``:
    density, P, cs, status); returns (particles with rho = 0, particles of unknown type)."""
    if from_h:
        return _loop(True, d, u, units, material, o)
    return _loop(False, d, u, units, material, o)


@register(23, "Tillotson (1962) EOS for solids (basalt defaults)", needs=("u",),
          yields=("pressure", "sound_speed"), parameters=PARAMETERS, from_h=True)
def tillotson(state: EOSState, p: Params) -> dict:
    """eos.f90 case(23): Tillotson in cgs, back to code units as Phantom does."""
    n, from_h, d, dens = density_args(state)
    un = state.units
    pres, cs = outputs(n, 2, state)
    status = np.zeros(n, dtype=np.uint8)
    material = tuple(scalar(p, k, 23) for k in ("rho_0", "aparam", "bparam", "A", "B", "alpha_t", "beta_t", "u_0",
                                                 "u_iv", "u_cv"))
    nflag, nbad_type, nunclean = _tillotson(from_h, d, np.ascontiguousarray(state.u, dtype=np.float64),
                                            (un.unit_density, un.unit_ergg, un.unit_pressure, un.unit_velocity),
                                            material, (dens, pres, cs, status))
    check_types(nbad_type, state)
    out = {"pressure": pres, "sound_speed": cs,
           "flags": flags_from_status(status, nflag, {ST_RHO_ZERO: FLAG_RHO_ZERO}), "nothing_to_flag": nunclean == 0}
    if from_h:
        out["density"] = dens
    return out
