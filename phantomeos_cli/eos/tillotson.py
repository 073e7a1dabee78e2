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

Implementation: :func:`tillotson_cgs` (numpy, masked per branch) is the readable reference; from
NUMBA_MIN_N particles a numba loop with the same operations is used when numba is importable
(~20-30 ns/particle against ~200 for numpy and Phantom's ~55-78; benchmarks/cases_tillotson.py).
Both reproduce Phantom's reference table bit-for-bit in P/rho; they agree with each other to round-off
(exp may differ in the last bit).  Near P = 0 (cold expanded states, A mu cancelling (a + b/omega) rho u)
relative errors against any reference are large by nature; Phantom's float64 formula has the same.
"""
from __future__ import annotations

import numpy as np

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


def _compressed(rho, u, mu, omega, eta, a, b, A, B):
    """Compressed/cold form (P_c, c_c^2), operations in Phantom's order."""
    pr = (a + b / omega) * rho * u + A * mu + B * (mu * mu)
    pr_rho = pr / rho
    cs2 = (pr_rho * (1.0 + a + b / omega)
           + b * (omega - 1.0) / (omega * omega) * (2.0 * u - pr_rho)
           + 1.0 / rho * (A + B * (eta * eta - 1.0)))
    return pr, cs2


def _expanded(rho, u, mu, omega, eta, nu, a, b, A, alpha, beta, rho_0, u_0):
    """Expanded-hot form (P_e, c_e^2), operations in Phantom's order."""
    exp_alpha = np.exp(-alpha * (nu * nu))
    exp_beta = np.exp(-beta * nu)
    pr = a * rho * u + (b * rho * u / omega + A * mu * exp_beta) * exp_alpha
    pr_rho = pr / rho
    eta2 = eta * eta
    cs2 = (pr_rho * (1.0 + a + b / omega * exp_alpha)
           + (b * rho * u / ((omega * omega) * eta2)
              * (1.0 / (u_0 * rho) * (2.0 * u - pr_rho) + 2.0 * alpha * nu * omega / rho_0)
              + A / rho_0 * (1.0 + mu / eta2 * (beta + 2.0 * alpha * nu - eta)) * exp_beta) * exp_alpha)
    return pr, cs2


def tillotson_cgs(rho, u, *, rho_0=2.7, aparam=0.5, bparam=1.5, A=2.67e11, B=2.67e11, alpha_t=5.0, beta_t=5.0,
                  u_0=4.87e12, u_iv=4.72e10, u_cv=1.82e11):
    """Pressure [erg/cm^3] and sound speed [cm/s] from cgs rho [g/cm^3] and u [erg/g] (arrays).

    Parameters are scalars (or arrays broadcastable to rho).  Only the particles that need the
    expanded form evaluate it."""
    rho = np.asarray(rho, dtype=np.float64)
    u = np.asarray(u, dtype=np.float64)
    rho, u = np.broadcast_arrays(rho, u)
    n = rho.shape
    with np.errstate(divide="ignore", invalid="ignore", over="ignore", under="ignore"):
        eta = rho / rho_0
        mu = eta - 1.0
        nu = 1.0 / eta - 1.0
        omega = u / (u_0 * (eta * eta)) + 1.0
        cs2_min = A / rho_0
        # Phantom's branch tests, on cgs values (NaN fails every comparison -> compressed unless u < u_iv)
        compressed = (rho >= rho_0) | (u < u_iv)
        hybrid = ~compressed & (rho < rho_0) & (u < u_cv)
        expanded_only = ~compressed & ~hybrid
        need_c = compressed | hybrid
        need_e = ~compressed

        pres = np.empty(n)
        cs2 = np.empty(n)
        if need_c.all():  # the common case (a body near rho_0): no gather/scatter needed
            pc, cc2 = _compressed(rho, u, mu, omega, eta, aparam, bparam, A, B)
        else:
            pc = np.full(n, np.nan)
            cc2 = np.full(n, np.nan)
            c = need_c
            pc[c], cc2[c] = _compressed(rho[c], u[c], mu[c], omega[c], eta[c], aparam, bparam, A, B)
        pres[compressed] = pc[compressed]
        cs2[compressed] = cc2[compressed]
        if need_e.any():
            pe = np.full(n, np.nan)
            ce2 = np.full(n, np.nan)
            pe[need_e], ce2[need_e] = _expanded(rho[need_e], u[need_e], mu[need_e], omega[need_e], eta[need_e],
                                                nu[need_e], aparam, bparam, A, alpha_t, beta_t, rho_0, u_0)
            pres[expanded_only] = pe[expanded_only]
            cs2[expanded_only] = ce2[expanded_only]
            if hybrid.any():
                h = hybrid
                denom = 1.0 / (u_cv - u_iv)
                wu = u[h] - u_iv
                wc = u_cv - u[h]
                pres[h] = (wu * pe[h] + wc * pc[h]) * denom
                cs2[h] = (wu * ce2[h] + wc * cc2[h]) * denom
        # Phantom's floor: strict '<' (a NaN cs^2 stays NaN)
        cs = np.sqrt(np.where(cs2 < cs2_min, cs2_min, cs2))
    return pres, cs


# ------------------------------------------------------------------------------ numba kernel --------------
#: below this many particles the numpy version is used (call overhead / JIT not worth it)
NUMBA_MIN_N = 2000
_KERNEL = None
_NUMBA_ERROR: str | None = None


def _build_kernel():
    """One compiled loop doing what tillotson_cgs does, per particle, with the same operations in the
    same order (np.exp may differ from numpy's in the last bit, so results agree to round-off, not
    bit-for-bit; tests hold them to that).  ~5x faster than the masked numpy version."""
    import numba

    @numba.njit(cache=True, nogil=True, error_model="numpy")
    def kernel(rho_c, u_c, udens, uergg, upres, uvel, rho_0, a, b, A, B, alpha, beta, u_0, u_iv, u_cv,
               ponrho, cs):
        cs2_min = A / rho_0
        denom = 1.0 / (u_cv - u_iv)
        for i in range(rho_c.shape[0]):
            r = rho_c[i]
            rho = r * udens
            u = u_c[i] * uergg
            eta = rho / rho_0
            mu = eta - 1.0
            nu = 1.0 / eta - 1.0
            omega = u / (u_0 * (eta * eta)) + 1.0
            compressed = (rho >= rho_0) or (u < u_iv)
            hybrid = (not compressed) and (rho < rho_0) and (u < u_cv)
            pc = 0.0
            cc2 = 0.0
            pe = 0.0
            ce2 = 0.0
            if compressed or hybrid:
                pc = (a + b / omega) * rho * u + A * mu + B * (mu * mu)
                pr_rho = pc / rho
                cc2 = (pr_rho * (1.0 + a + b / omega)
                       + b * (omega - 1.0) / (omega * omega) * (2.0 * u - pr_rho)
                       + 1.0 / rho * (A + B * (eta * eta - 1.0)))
            if not compressed:
                exp_alpha = np.exp(-alpha * (nu * nu))
                exp_beta = np.exp(-beta * nu)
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
            elif hybrid:
                wu = u - u_iv
                wc = u_cv - u
                pres = (wu * pe + wc * pc) * denom
                c2 = (wu * ce2 + wc * cc2) * denom
            else:
                pres = pe
                c2 = ce2
            c = np.sqrt(cs2_min if c2 < cs2_min else c2)
            ponrho[i] = pres / (upres * r)
            cs[i] = c / uvel

    return kernel


def numba_available() -> bool:
    global _KERNEL, _NUMBA_ERROR
    if _KERNEL is None and _NUMBA_ERROR is None:
        try:
            _KERNEL = _build_kernel()
        except Exception as exc:  # pragma: no cover - numba is optional
            _NUMBA_ERROR = f"numba unavailable: {exc}"
    return _KERNEL is not None


def tillotson_code_numba(rho, u, units, p):
    """(ponrho, cs) in code units from code rho, u via the numba kernel."""
    if not numba_available():
        raise RuntimeError(_NUMBA_ERROR or "numba unavailable")
    rho = np.ascontiguousarray(rho, dtype=np.float64)
    u = np.ascontiguousarray(u, dtype=np.float64)
    ponrho = np.empty(rho.shape[0])
    cs = np.empty(rho.shape[0])
    _KERNEL(rho, u, units.unit_density, units.unit_ergg, units.unit_pressure, units.unit_velocity,
            float(p.rho_0), float(p.aparam), float(p.bparam), float(p.A), float(p.B), float(p.alpha_t),
            float(p.beta_t), float(p.u_0), float(p.u_iv), float(p.u_cv), ponrho, cs)
    return ponrho, cs


def tillotson_code_numpy(rho, u, units, p):
    """(ponrho, cs) in code units from code rho, u: the numpy reference."""
    cgsrho = rho * units.unit_density
    cgsu = u * units.unit_ergg
    pres_cgs, cs_cgs = tillotson_cgs(cgsrho, cgsu, rho_0=p.rho_0, aparam=p.aparam, bparam=p.bparam, A=p.A, B=p.B,
                                     alpha_t=p.alpha_t, beta_t=p.beta_t, u_0=p.u_0, u_iv=p.u_iv, u_cv=p.u_cv)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        return pres_cgs / (units.unit_pressure * rho), cs_cgs / units.unit_velocity


@register(23, "Tillotson (1962) EOS for solids (basalt defaults)", needs=("u",),
          yields=("pressure", "sound_speed"), parameters=PARAMETERS)
def tillotson(state: EOSState, p, backend: str = "auto") -> dict:
    """eos.f90 case(23): Tillotson in cgs, back to code units as Phantom does
    (numba kernel from NUMBA_MIN_N particles when available, else the numpy reference)."""
    rho = state.rho
    use_numba = backend == "numba" or (backend == "auto" and rho.shape[0] >= NUMBA_MIN_N and numba_available())
    impl = tillotson_code_numba if use_numba else tillotson_code_numpy
    ponrho, cs = impl(rho, state.u, state.units, p)
    return {"ponrho": ponrho, "sound_speed": cs, "flags": {FLAG_RHO_ZERO: rho == 0.0}}
