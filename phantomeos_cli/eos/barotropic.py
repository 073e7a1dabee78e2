"""Barotropic EOS for star formation: ieos 8 (Phantom's ``eos_barotropic``, Bate, Bonnell & Bromm 2003).

P/rho is a prescribed function of density alone, piecewise in code-unit density:

    rho < rhocritT             polyk2                                   (warm medium, gamma 1)
    rhocritT <= rho < rhocrit0 10^(log10 polyk2 + slope (log10 rhocritT - log10 rho))   (transition, gamma 1)
    rhocrit0 <= rho < rhocrit1 polyk                                    (gamma 1)
    rhocrit1 <= rho < rhocrit2 polyk (rho/rhocrit1)^(gamma1-1)
    rhocrit2 <= rho < rhocrit3 fac2  (rho/rhocrit2)^(gamma2-1)
    rhocrit3 <= rho < rhocrit4 fac3  (rho/rhocrit3)^(gamma3-1)
    rhocrit4 <= rho            fac4  (rho/rhocrit4)^(gamma4-1)

cs = sqrt(gamma P/rho) with the local gamma of the branch, T = temperature_coef mu P/rho.

What Phantom's ``init_eos_barotropic`` does once, reproduced by :func:`barotropic_setup`:

* thresholds are converted to code units once, ``rhocritNcgs/unit_density``, and compared with strict ``<``
  (a density exactly at a threshold takes the upper branch);
* fac2 = polyk (rhocrit2/rhocrit1)^(gamma1-1), fac3 = fac2 (rhocrit3/rhocrit2)^(gamma2-1),
  fac4 = fac3 (rhocrit4/rhocrit3)^(gamma3-1) (gamma3, which makes P continuous at rhocrit4; a comment in
  Phantom's get_eos_barotropic says gamma2, the code uses gamma3);
* rhocritT = rhocrit0 (1 - drhocrit0) and slope = (log10 polyk - log10 polyk2)/(log10 rhocritT - log10 rhocrit0);
* if polyk or polyk2 < tiny, drhocrit0 := 0; with drhocrit0 = 0 the transition band is removed by moving
  rhocritT to rhocrit0 and setting rhocrit0 = 0, so P/rho jumps from polyk2 to polyk at the original rhocrit0
  (a designed discontinuity);
* if rhocrit0cgs > 0 but polyk2 < tiny (the default polyk2 = 0) Phantom warns and resets rhocritT = rhocrit0 = 0:
  no warm medium at all;
* thresholds out of order (rhocrit_i > rhocrit_{i+1}, checked in code units before the resets) make init_eos
  fail in Phantom; here they raise :class:`ParameterError`.

Outputs: pressure, sound speed, temperature as Phantom returns them.  ``gamma`` is phantom-eos's own
addition: Phantom's equationofstate computes the branch gamma internally but does not return it (the
reference ``gamma_out`` merely echoes gamma_local); ours is the value Phantom's ``gamma_barotropic(rho)`` gives.

The setup above is plain Python, once per call. Then one compiled pass (:func:`_barotropic`) does everything
per particle: rho from h when the state carries h (``from_h``), the branch (the chain of strict ``<`` tests,
in order, evaluated without branches; NaN fails every test and takes the last branch), P/rho, P, cs, gamma, T
and a status code; mu may be per particle. Powers and log10 are the C library's, as gfortran's code calls them
(numpy's vectorised power and log10, which the numpy code before this kernel used, differ from libm in the
last bit for ~1% of arguments on AVX-512 machines). The numpy statement of the same formulas (branches found
with searchsorted) is the test oracle ``tests/oracles/closed_forms.py``; the tests hold the two bit for bit
equal.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError
from ..params import Params
from .backend import kernel
from .common import (
    BLOCK,
    MU,
    POLYK,
    POLYK2,
    check_types,
    density_args,
    density_block,
    density_of,
    first,
    flags_from_status,
    outputs,
    per_particle,
    unclean,
)
from .registry import EOSState, ParamSpec, register

_TINY = np.finfo(np.float64).tiny

# Phantom's eos_barotropic module defaults; .in option names as write_options_eos_barotropic writes them
DRHOCRIT0 = ParamSpec("drhocrit0", 0.50, "width of the warm-to-cold transition below rhocrit0, as a fraction of "
                      "rhocrit0 (.in 'drhocrit')", infile_key="drhocrit", minimum=0.0, maximum=1.0)
RHOCRIT0 = ParamSpec("rhocrit0cgs", 1.e-18, "critical density 0 [g/cm^3] (.in 'rhocrit0')", infile_key="rhocrit0",
                     minimum=0.0)
RHOCRIT1 = ParamSpec("rhocrit1cgs", 1.e-14, "critical density 1 [g/cm^3] (.in 'rhocrit1')", infile_key="rhocrit1",
                     minimum=0.0)
RHOCRIT2 = ParamSpec("rhocrit2cgs", 1.e-10, "critical density 2 [g/cm^3] (.in 'rhocrit2')", infile_key="rhocrit2",
                     minimum=0.0)
RHOCRIT3 = ParamSpec("rhocrit3cgs", 1.e-3, "critical density 3 [g/cm^3] (.in 'rhocrit3')", infile_key="rhocrit3",
                     minimum=0.0)
RHOCRIT4 = ParamSpec("rhocrit4cgs", 1.e-1, "critical density 4 [g/cm^3] (.in 'rhocrit4')", infile_key="rhocrit4",
                     minimum=0.0)
GAMMA1 = ParamSpec("gamma1", 1.4, "adiabatic index between rhocrit1 and rhocrit2", infile_key="gamma1", minimum=1.0)
GAMMA2 = ParamSpec("gamma2", 1.1, "adiabatic index between rhocrit2 and rhocrit3", infile_key="gamma2", minimum=1.0)
GAMMA3 = ParamSpec("gamma3", 5.0 / 3.0, "adiabatic index between rhocrit3 and rhocrit4", infile_key="gamma3",
                   minimum=1.0)
GAMMA4 = ParamSpec("gamma4", 1.1, "adiabatic index above rhocrit4", infile_key="gamma4", minimum=1.0)

WARN_NO_WARM = ("warm medium defined by rhocrit0 but polyk2 = 0: Phantom's init_eos resets rhocrit0 = 0 "
                "(no warm phase)")
FLAG_TRANSITION_NAN = "drhocrit0 = 1: Phantom's transition formula gives 0*inf = NaN (rhocritT = 0)"


@dataclass(frozen=True)
class BarotropicSetup:
    """What init_eos_barotropic leaves in the module, code units."""

    rhocritT: float
    rhocrit: tuple  # rhocrit0 (possibly reset to 0), rhocrit1..4
    drhocrit0: float
    fac: tuple  # fac2, fac3, fac4
    log10polyk2: float
    log10rhocritT: float
    slope: float
    warm_medium_reset: bool

    def thresholds(self) -> np.ndarray:
        """The seven-branch thresholds in test order: rhocritT, rhocrit0..rhocrit4."""
        return np.array((self.rhocritT,) + tuple(self.rhocrit), dtype=float)


def cpow(a: float, b: float) -> float:
    """Scalar ``a**b`` with the C library's pow, as gfortran calls it (numpy's vectorised power may use a
    different implementation, an ulp away); IEEE results (inf, nan) instead of Python's exceptions."""
    try:
        return math.pow(a, b)
    except (ValueError, OverflowError):
        with np.errstate(all="ignore"):
            return float(np.power(np.float64(a), np.float64(b)))


def clog10(a: float) -> float:
    """Scalar log10 from the C library; -inf for 0 and nan for negatives, as in Fortran."""
    try:
        return math.log10(a)
    except ValueError:
        return -math.inf if a == 0.0 else math.nan


def barotropic_setup(p: Params, unit_density: float) -> BarotropicSetup:
    """Phantom's init_eos_barotropic (module state after init), with its resets and order checks."""
    if not unit_density > 0.0:
        raise ParameterError(f"ieos=8: unit_density = {unit_density} must be > 0 (Phantom's init_eos ierr=3)")
    polyk, polyk2 = float(p.polyk), float(p.polyk2)
    rc = [float(c) / unit_density for c in (p.rhocrit0cgs, p.rhocrit1cgs, p.rhocrit2cgs, p.rhocrit3cgs,
                                            p.rhocrit4cgs)]
    g1, g2, g3 = float(p.gamma1), float(p.gamma2), float(p.gamma3)
    with np.errstate(all="ignore"):
        fac2 = polyk * cpow(_div(rc[2], rc[1]), g1 - 1.0)
        fac3 = fac2 * cpow(_div(rc[3], rc[2]), g2 - 1.0)
        fac4 = fac3 * cpow(_div(rc[4], rc[3]), g3 - 1.0)
    bad = [i for i in range(4) if rc[i] > rc[i + 1]]
    if bad:
        pairs = ", ".join(f"rhocrit{i}cgs > rhocrit{i + 1}cgs" for i in bad)
        raise ParameterError(f"ieos=8: incorrect ordering of rhocrit ({pairs}); Phantom's init_eos fails")
    drho = float(p.drhocrit0)
    if polyk < _TINY or polyk2 < _TINY:
        drho = 0.0
    with np.errstate(all="ignore"):
        if drho > 0.0:
            rhocritT = rc[0] * (1.0 - drho)
            log10polyk2 = clog10(polyk2)
            log10rhocritT = clog10(rhocritT)
            slope = _div(clog10(polyk) - log10polyk2, log10rhocritT - clog10(rc[0]))
        else:
            rhocritT = rc[0]
            rc[0] = 0.0
            log10polyk2 = log10rhocritT = slope = 0.0
    reset = float(p.rhocrit0cgs) > 0.0 and polyk2 < _TINY
    if reset:  # Phantom prints a warning and removes the warm medium
        drho = 0.0
        rhocritT = 0.0
        rc[0] = 0.0
    return BarotropicSetup(rhocritT, tuple(rc), drho, (fac2, fac3, fac4), log10polyk2, log10rhocritT, slope, reset)


def _div(a: float, b: float) -> float:
    """a/b with IEEE results for b = 0 (Python raises ZeroDivisionError)."""
    with np.errstate(all="ignore"):
        return float(np.float64(a) / np.float64(b))


ST_TRANSITION_NAN = 1


@kernel(inline=True)
def branch(r, bounds):
    """Index of the first threshold t_i with r < t_i (len if none), as a chain of strict
    ``if (r < t_i) ... elseif`` tests gives it (NaN fails every test), without branches: ``bounds`` is
    the thresholds' running maximum (np.maximum.accumulate), which has the same first match and is
    sorted, so the index is the number of bounds r is not below.  (Data-dependent branches cost ~10
    ns/particle in mispredictions on densities spread over several pieces.)"""
    b = 0
    for k in range(len(bounds)):
        b += not (r < bounds[k])
    return b


@kernel(inline=True)
def _loop(from_h, ms, d, tables, mu, tcoef, o):
    """Blocks of particles in phases, so that the pow calls run in a tight loop of their own and the rest
    vectorises: (1) the branch, rho/rho_ref and gamma-1 of it, and the list of particles whose exponent is
    not 0; (2) the power for those (x**0 = 1 for the others, exactly what pow gives); (3) the transition
    formula for the (rare) branch-1 particles; (4) P/rho = coef*power, P, cs, gamma, T, status.
    ``o`` ends with the block's scratch arrays (BLOCK elements each), made by the caller: an allocation
    inside a kernel makes loading it from numba's cache import numba's array module."""
    dens, pres, cs, gamma, temp, status, bi, xb, eb, pb, todo = o
    want_gamma = gamma.shape[0] > 0
    bounds, coef, ref, gam, log10polyk2, slope, log10rhocritT = tables
    nflag = 0
    nbad_type = 0
    nunclean = 0
    mu0 = first(mu)  # see common.first
    n = pres.shape[0]
    for blk in range((n + BLOCK - 1) // BLOCK):
        b0 = blk * BLOCK
        m = min(BLOCK, n - b0)
        nbad_type += density_block(from_h, d, dens, b0, m)
        ntrans = 0
        k = 0
        for j in range(m):
            r = density_of(b0 + j, from_h, d, dens)
            b = branch(r, bounds)
            bi[j] = b
            xb[j] = r / ref[b]
            e = gam[b] - 1.0
            eb[j] = e
            pb[j] = 1.0  # x**0 = 1 exactly for every x but a signalling NaN: gamma = 1 branches need no pow
            todo[k] = j
            k += (e != 0.0) | (r != r)
            ntrans += b == 1
        for q in range(k):  # the pow calls, for the particles that need one, in a loop of their own
            j = todo[q]
            pb[j] = xb[j] ** eb[j]
        if ntrans:
            for j in range(m):
                if bi[j] == 1:  # the warm-to-cold transition
                    r = density_of(b0 + j, from_h, d, dens)
                    pb[j] = 10.0 ** (log10polyk2 + slope * (log10rhocritT - math.log10(r)))
        for j in range(m):
            i = b0 + j
            r = density_of(i, from_h, d, dens)
            b = bi[j]
            g = gam[b]
            trans = b == 1
            ponrho = pb[j] if trans else coef[b] * pb[j]
            st = 1 if trans & (ponrho != ponrho) else 0
            P = ponrho * r
            c = np.sqrt(g * ponrho)
            T = (tcoef * (mu0 if ms == 0 else mu[i * ms])) * ponrho
            pres[i] = P
            cs[i] = c
            if want_gamma:  # loop-invariant: gamma is written only when asked for
                gamma[i] = g
            temp[i] = T
            if st != 0:  # status is zeroed (calloc: untouched pages cost nothing)
                status[i] = st
            nflag += st
            nunclean += unclean(r, st, P, c, T + (g - g))  # T + (g - g) is finite iff T and gamma are
    return nflag, nbad_type, nunclean


def _scratch() -> tuple:
    """The kernel's block scratch: branch, rho/rho_ref, exponent, power, the particles needing a pow."""
    return (np.empty(BLOCK, dtype=np.int64), np.empty(BLOCK), np.empty(BLOCK), np.empty(BLOCK),
            np.empty(BLOCK, dtype=np.int64))


@kernel
def _barotropic(from_h, d, tables, mu, ms, tcoef, o):
    """Every particle in one pass (``d``: common.density_args' tuple; ``tables``: the thresholds' running
    maximum (see :func:`branch`) and the
    per-branch coefficient, reference density, gamma, then the transition's constants; ``o``: density,
    P, cs, gamma, T, status); returns (NaN transition particles, particles of unknown type)."""
    if ms == 0:
        if from_h:
            return _loop(True, 0, d, tables, mu, tcoef, o)
        return _loop(False, 0, d, tables, mu, tcoef, o)
    if from_h:
        return _loop(True, ms, d, tables, mu, tcoef, o)
    return _loop(False, ms, d, tables, mu, tcoef, o)


@register(8, "barotropic (star formation)", yields=("pressure", "sound_speed", "temperature", "gamma"),
          parameters=(POLYK, POLYK2, DRHOCRIT0, RHOCRIT0, RHOCRIT1, RHOCRIT2, RHOCRIT3, RHOCRIT4,
                      GAMMA1, GAMMA2, GAMMA3, GAMMA4, MU), from_h=True, temperature_range=(2.7, 1e10))
def barotropic(state: EOSState, p: Params) -> dict:
    """eos.f90 case(8): get_eos_barotropic after init_eos_barotropic."""
    s = barotropic_setup(p, state.units.unit_density)
    if s.warm_medium_reset and WARN_NO_WARM not in p.warnings:  # Phantom: a warning from init_eos
        p.warnings.append(WARN_NO_WARM)
    n, from_h, d, dens = density_args(state)
    mu, ms = per_particle(p.mu, n)
    polyk, polyk2 = float(p.polyk), float(p.polyk2)
    fac2, fac3, fac4 = s.fac
    rc = s.rhocrit
    # per branch: coefficient, reference density, gamma.  Branches 0 and 2 are the constants polyk2 and
    # polyk (exponent 0); branch 1 (transition) has its own formula in the kernel.
    coef = np.array((polyk2, 0.0, polyk, polyk, fac2, fac3, fac4))
    ref = np.array((1.0, 1.0, 1.0, rc[1], rc[2], rc[3], rc[4]))
    gam = np.array((1.0, 1.0, 1.0, float(p.gamma1), float(p.gamma2), float(p.gamma3), float(p.gamma4)))
    pres, cs, temp = outputs(n, 3, state)
    gamma = np.empty(n if "gamma" in state.quantities else 0)  # (gamma is phantom-eos's own extra output)
    status = np.zeros(n, dtype=np.uint8)
    tables = (np.maximum.accumulate(s.thresholds()), coef, ref, gam, float(s.log10polyk2), float(s.slope),
              float(s.log10rhocritT))
    nflag, nbad_type, nunclean = _barotropic(from_h, d, tables, mu, ms, state.units.temperature_coef,
                                             (dens, pres, cs, gamma, temp, status, *_scratch()))
    check_types(nbad_type, state)
    out = {"pressure": pres, "sound_speed": cs, "temperature": temp,
           "flags": flags_from_status(status, nflag, {ST_TRANSITION_NAN: FLAG_TRANSITION_NAN}),
           "nothing_to_flag": nunclean == 0}
    if "gamma" in state.quantities:
        out["gamma"] = gamma
    if from_h:
        out["density"] = dens
    return out
