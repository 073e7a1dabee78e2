"""HII-region two-temperature "equations of state": ieos 21 (isothermal build) and 22 (adiabatic).

Phantom's ``eos_HIIR`` module flips a particle between a neutral state and a photoionised state at
``Tion = 1e4 K`` with ``muion = 0.5``.  The ionisation itself is done elsewhere (``H2regions``): it
marks a particle ionised by setting its stored temperature to exactly ``Tion`` (ieos 21) or its u to
exactly ``uIon`` (ieos 22).  The EOS only *recognises* that mark.

Constants set by ``init_eos_HIIR`` (see :func:`hiir_constants`), with ``kb_on_mh`` (not Rg):

* ``polykion = (kb_on_mh*Tion/muion) / unit_velocity^2``, ``csion = sqrt(polykion)``
* ``uIon = (kb_on_mh*Tion) / (muion*(gamma-1)) / unit_velocity^2`` if gamma > 1, else ``1.5*polykion``
  -- from the *module* gamma at init, not a particle's gamma_local;
* ``Tcold = polyk*gmw*temperature_coef`` (reported only; the EOS itself never uses it).

**ieos 21** -- input ``temperature`` (needed).  Ionised iff ``|T_in - 1e4| < epsilon(1.0) = 2.22e-16``
(an absolute tolerance, far below the 1.8e-12 ulp of 1e4: effectively ``T_in == 10000.0``):
P/rho = polykion, T = 1e4.  Otherwise (including NaN or -1): P/rho = polyk, T = temperature_coef*mu*polyk.
cs = sqrt(P/rho).  u is not used.  In a dump, Phantom stores the temperature for ieos 21 and 22
(``eos_outputs_temp``: a ``temperature`` column, eos_vars(itemp)); H2regions writes exactly 1e4 K into
it for ionised particles (exact in float32 small dumps too).  The pipeline passes that column.
*Without a temperature we raise MissingInputError* rather than silently treating every particle as
neutral: the ionisation state lives only in that column, and an all-neutral answer would erase the HII
region (P/rho off by polykion/polyk) without a word.  To get Phantom's analysis-wrapper behaviour
(``get_temperature`` etc. pass tempi = -1, hence all neutral) pass ``temperature=-1`` explicitly.

**ieos 22** -- input ``u`` (needed).  gamma < tiny is fatal (checked first, even for ionised particles).
Ionised iff ``|u - uIon| < 2.22e-16`` *absolute*, in code units (so a few ulp of uIon for uIon ~ 0.3):
P/rho = polykion, cs = sqrt(polykion), T = 1e4 exactly.  Otherwise as ieos 2: u < 0 fatal (-0.0
passes), P/rho = (gamma-1) u, or 2/3 u when gamma <= 1.0001; cs = sqrt(gamma P/rho);
T = temperature_coef*mu*P/rho.  On the neutral side next to uIon, P/rho is continuous but cs and T
jump (T from 1e4 to ~4.7e4 K for gmw = 2.381, cs from sqrt(polykion) to sqrt(gamma polykion)): Phantom's
discontinuity, reproduced.  Phantom with no u (ISOTHERMAL build, its mode 2) dereferences the absent
argument and segfaults; we raise MissingInputError.  Inside a run Phantom passes a per-particle mu
(eos_vars(imu): muion, gmw, or a blend at the Stromgren edge) that dumps do not store, so from a dump the
neutral-branch T uses the run's ``mu`` (gmw) -- pass a per-particle ``mu`` array to do otherwise.

Each is one compiled pass (:func:`_hiir_iso`, :func:`_hiir_adiab`) doing everything per particle: rho from
h when the state carries h (``from_h``; rho only scales P), the ionisation test, P/rho, P, cs, T and a
status code; gamma, mu (and for ieos 22 the uIon derived from a per-particle gamma) may be per particle.
No transcendental function is involved, so the numpy statement of the same formulas, the test oracle
``tests/oracles/closed_forms.py``, gives the same bits (tested).
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from .. import constants
from ..errors import MissingInputError
from ..params import Params
from ..units import Units
from .backend import kernel
from .common import (
    GAMMA,
    MU,
    POLYK,
    block_size,
    check_types,
    density_args,
    density_block,
    density_of,
    first,
    flags_from_status,
    outputs,
    per_particle,
    scalar,
    unclean,
)
from .registry import EOSState, ParamSpec, read_only, register

#: Phantom's eos_HIIR parameters
TION = 10000.0
MUION = 0.5
#: gfortran's epsilon(1.0) for real(8)
EPSILON = float(np.finfo(np.float64).eps)
_TINY = float(np.finfo(np.float64).tiny)

FLAG_U_NEGATIVE = "u < 0 on the neutral branch (Phantom stops: 'utherm < 0'); set to NaN"
FLAG_GAMMA_UNSET = "gamma < tiny (Phantom stops: 'gamma not set for adiabatic eos'); set to NaN"
FLAG_POLYK_NEGATIVE = "polyk < 0: cs = sqrt(negative) is NaN in Phantom too"

#: uIon as a parameter: Phantom's module variable, normally derived by init from the module gamma
UION = ParamSpec("uIon", -1.0, "u marking an ionised particle, code units; default (any value < 0): "
                 "derived as init_eos_HIIR does from gamma and the units (set it only to pin uIon when "
                 "per-particle gamma_local differs from the run's gamma)")


def polykion_from(units: Units) -> float:
    """polykion = (kb_on_mh*Tion/muion)/unit_velocity^2; the numerator is a compile-time constant."""
    v = units.unit_velocity
    return ((constants.kb_on_mh * TION) / MUION) / (v * v)


def uion_from(gamma: ArrayLike, units: Units) -> np.ndarray | float:
    """init_eos_HIIR's uIon for module gamma (scalar or array): kb_on_mh*Tion/(muion(gamma-1))/v^2
    for gamma > 1, else 1.5*polykion."""
    v = units.unit_velocity
    g = np.asarray(gamma, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        adiabatic = ((constants.kb_on_mh * TION) / (MUION * (g - 1.0))) / (v * v)
    out = np.where(g > 1.0, adiabatic, 1.5 * polykion_from(units))
    return float(out) if out.ndim == 0 else out


def hiir_constants(gamma: float, polyk: float, gmw: float, units: Units) -> dict:
    """The module constants init_eos_HIIR sets: uIon, polykion, csion, Tcold (code units, K)."""
    polykion = polykion_from(units)
    return {"uIon": uion_from(gamma, units), "polykion": polykion, "csion": float(np.sqrt(polykion)),
            "Tcold": (polyk * gmw) * units.temperature_coef, "Tion": TION, "muion": MUION}


#: phantom-eos's own switch (not a Phantom option): where the ionisation state of ieos 21 comes from
HII_STORED_T = ParamSpec(
    "hii_stored_T", 1, "phantom-eos option, not Phantom's: 1 = ionised iff the temperature passed in is exactly "
    "1e4 K (Phantom's equationofstate; from a dump, its stored T: the state the run used, as cons2prim passes "
    "it); 0 = every particle enters with T = -1, as Phantom's analysis tools do (phantomanalysis, "
    "get_temperature): all neutral", kind=int, minimum=0, maximum=1)


ST_POLYK_NEGATIVE = 1
ST_U_NEGATIVE, ST_GAMMA_UNSET = 1, 2
_KB_TION = constants.kb_on_mh * TION


@kernel(inline=True)
def _iso_loop(from_h, ts, ms, d, t_in, polykion, polyk, mu, tcoef, o):
    dens, pres, cs, temp, status = o
    nflag = 0
    nbad_type = 0
    nunclean = 0
    cs_ion = np.sqrt(polykion)  # two sound speeds only: sqrt once each, not per particle
    cs_neutral = np.sqrt(polyk)
    mu0 = first(mu)
    n = pres.shape[0]
    step = block_size(from_h, n)
    for blk in range((n + step - 1) // step):  # blocks of particles, see common.density_block
        b0 = blk * step
        m = min(step, n - b0)
        nbad_type += density_block(from_h, d, dens, b0, m)
        for j in range(m):
            i = b0 + j
            r = density_of(i, from_h, d, dens)
            ionised = abs(t_in[i * ts] - TION) < EPSILON  # NaN compares False: neutral, as in Phantom
            ponrho = polykion if ionised else polyk
            P = ponrho * r
            c = cs_ion if ionised else cs_neutral
            T = TION if ionised else (tcoef * (mu0 if ms == 0 else mu[i * ms])) * ponrho
            pres[i] = P
            cs[i] = c
            temp[i] = T
            st = 1 if (not ionised) & (polyk < 0.0) else 0
            if st != 0:  # status is zeroed (calloc: untouched pages cost nothing)
                status[i] = st
            nflag += st
            nunclean += unclean(r, st, P, c, T)
    return nflag, nbad_type, nunclean


@kernel
def _hiir_iso(from_h, d, t_in, ts, polykion, polyk, mu, ms, tcoef, o):
    """ieos 21, every particle in one pass (``d``: common.density_args' tuple; ``o``: density, P, cs, T,
    status); returns (flagged particles, particles of unknown type)."""
    if from_h:
        return _iso_loop(True, ts, ms, d, t_in, polykion, polyk, mu, tcoef, o)
    if ts == 1 and ms == 0:  # a dump's T, one mu: the loop compiled with constant strides (measured faster)
        return _iso_loop(False, 1, 0, d, t_in, polykion, polyk, mu, tcoef, o)
    return _iso_loop(False, ts, ms, d, t_in, polykion, polyk, mu, tcoef, o)


@kernel(inline=True)
def _adiab_loop(from_h, d, u, gamma, gs, mu, ms, uion, us, derive, polykion, vv, tcoef, o):
    dens, pres, cs, temp, status = o
    nflag = 0
    nbad_type = 0
    nunclean = 0
    cs_ion = np.sqrt(polykion)
    g0 = first(gamma)
    mu0 = first(mu)
    ui0 = first(uion)
    n = pres.shape[0]
    step = block_size(from_h, n)
    for blk in range((n + step - 1) // step):  # blocks of particles, see common.density_block
        b0 = blk * step
        m = min(step, n - b0)
        nbad_type += density_block(from_h, d, dens, b0, m)
        for j in range(m):
            i = b0 + j
            r = density_of(i, from_h, d, dens)
            g = g0 if gs == 0 else gamma[i * gs]
            uu = u[i]
            if derive:  # init_eos_HIIR's uIon from this particle's gamma
                ui = (_KB_TION / (MUION * (g - 1.0))) / vv if g > 1.0 else 1.5 * polykion
            else:
                ui = ui0 if us == 0 else uion[i * us]
            ionised = abs(uu - ui) < EPSILON
            st = 1 if (not ionised) & (uu < 0.0) else 0
            st = 2 if g < _TINY else st
            if ionised:
                ponrho = polykion
                c = cs_ion
                t = TION
            else:
                ponrho = (g - 1.0) * uu if g > 1.0001 else (2.0 / 3.0) * uu
                c = np.sqrt(g * ponrho)
                t = (tcoef * (mu0 if ms == 0 else mu[i * ms])) * ponrho
            if st != 0:
                ponrho = np.nan
                c = np.nan
                t = np.nan
            P = ponrho * r
            pres[i] = P
            cs[i] = c
            temp[i] = t
            if st != 0:  # status is zeroed (calloc: untouched pages cost nothing)
                status[i] = st
            nflag += st != 0
            nunclean += unclean(r, st, P, c, t + (uu - uu))  # t + (u - u) is finite iff t and u are
    return nflag, nbad_type, nunclean


@kernel
def _hiir_adiab(from_h, d, u, gamma, gs, mu, ms, uion, us, derive, polykion, vv, tcoef, o):
    """ieos 22, every particle in one pass (``d``: common.density_args' tuple; ``o``: density, P, cs, T,
    status); returns (flagged particles, particles of unknown type)."""
    if from_h:
        return _adiab_loop(True, d, u, gamma, gs, mu, ms, uion, us, derive, polykion, vv, tcoef, o)
    if gs == 0 and ms == 0 and us == 0:  # one gamma, mu and uIon: constant strides (measured faster)
        return _adiab_loop(False, d, u, gamma, 0, mu, 0, uion, 0, derive, polykion, vv, tcoef, o)
    return _adiab_loop(False, d, u, gamma, gs, mu, ms, uion, us, derive, polykion, vv, tcoef, o)


@register(21, "HII region two-temperature, isothermal (ionised iff stored T == 1e4 K)",
          needs=("temperature",), yields=("pressure", "sound_speed", "temperature"),
          parameters=(POLYK, MU, HII_STORED_T), from_h=True, temperature_range=(2.7, 1e10), temperature_input="state")
def hiir_isothermal(state: EOSState, p: Params) -> dict:
    """eos.f90 case(21): get_eos_HIIR_iso.

    Decided: the temperature passed in decides, as in Phantom's equationofstate; from a dump that is the
    stored temperature, i.e. the ionisation state the run itself used (cons2prim passes eos_vars(itemp)).
    Phantom's analysis tools pass T = -1 instead, which makes every particle neutral: ``--set
    hii_stored_T=0`` reproduces that, with a warning counting the particles the run had ionised."""
    n, from_h, d, dens = density_args(state)
    out_warnings = []
    if int(p.get("hii_stored_T", 1)) == 0:
        if state.temperature is not None:
            n_ion = int(np.count_nonzero(np.abs(state.temperature - TION) < EPSILON))
            if n_ion:
                out_warnings.append(
                    f"ieos=21: {n_ion} particle(s) have stored T = 1e4 K (ionised in the run); evaluated as "
                    f"neutral (T = -1), as Phantom's analysis tools do, because hii_stored_T=0")
        t_in, ts = read_only(np.full(1, -1.0)), 0  # read-only as a given T is: one specialisation
    elif state.temperature is None:
        raise MissingInputError(
            "ieos=21 (HII region) needs each particle's stored temperature (the dump's 'temperature' column; "
            "T = 1e4 K marks ionised particles); none was given; --set hii_stored_T=0 treats every particle as "
            "neutral, as Phantom's analysis tools do")
    else:
        t_in, ts = np.ascontiguousarray(state.temperature, dtype=np.float64), 1
    mu, ms = per_particle(p.mu, n)
    pres, cs, temp = outputs(n, 3, state)
    status = np.zeros(n, dtype=np.uint8)
    polyk = scalar(p, "polyk", 21)
    nflag, nbad_type, nunclean = _hiir_iso(from_h, d, t_in, ts, polykion_from(state.units), polyk, mu, ms,
                                           state.units.temperature_coef, (dens, pres, cs, temp, status))
    check_types(nbad_type, state)
    out = {"pressure": pres, "sound_speed": cs, "temperature": temp,
           "flags": flags_from_status(status, nflag, {ST_POLYK_NEGATIVE: FLAG_POLYK_NEGATIVE}),
           "warnings": out_warnings, "nothing_to_flag": nunclean == 0}
    if from_h:
        out["density"] = dens
    return out


@register(22, "HII region two-temperature, adiabatic (ionised iff u == uIon)", needs=("u",),
          yields=("pressure", "sound_speed", "temperature"), parameters=(GAMMA, MU, UION), from_h=True,
          temperature_range=(2.7, 1e10))
def hiir_adiabatic(state: EOSState, p: Params) -> dict:
    """eos.f90 case(22): get_eos_HIIR_adiab (with u; Phantom segfaults without)."""
    if state.u is None:  # compute() already checks needs; kept for direct calls
        raise MissingInputError("ieos=22 (HII region, adiabatic) needs u; Phantom itself crashes without it")
    n, from_h, d, dens = density_args(state)
    u = np.ascontiguousarray(state.u, dtype=np.float64)
    gamma, gs = per_particle(p.gamma, n)
    mu, ms = per_particle(p.mu, n)
    pinned = np.ndim(p.uIon) == 0 and float(p.uIon) >= 0.0
    # Phantom derives uIon once from the module gamma; with per-particle gamma we can only use each
    # particle's own (identical to Phantom whenever gamma_local equals the run's gamma)
    derive = not pinned and gs == 1
    if pinned:
        uion = np.full(1, float(p.uIon))
    elif derive:
        uion = np.full(1, np.nan)  # formed per particle in the kernel
    else:
        uion = np.full(1, float(uion_from(float(gamma[0]), state.units)))
    v = state.units.unit_velocity
    pres, cs, temp = outputs(n, 3, state)
    status = np.zeros(n, dtype=np.uint8)
    nflag, nbad_type, nunclean = _hiir_adiab(from_h, d, u, gamma, gs, mu, ms, uion, 0, derive,
                                             polykion_from(state.units), v * v, state.units.temperature_coef,
                                             (dens, pres, cs, temp, status))
    check_types(nbad_type, state)
    out = {"pressure": pres, "sound_speed": cs, "temperature": temp,
           "flags": flags_from_status(status, nflag, {ST_GAMMA_UNSET: FLAG_GAMMA_UNSET,
                                                      ST_U_NEGATIVE: FLAG_U_NEGATIVE}),
           "nothing_to_flag": nunclean == 0}
    if from_h:
        out["density"] = dens
    return out
