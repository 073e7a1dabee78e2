"""HORMONE's fitted ionisation model (Phantom's ``ionization_mod``): its constants and eion.

Everything here is cgs.  The four "species" are, in Phantom's order, H2 dissociation, H
ionisation, He first and He second ionisation.  The ionised fraction of species k is
``0.5*(rapid_tanh(arg_k) + 1)`` with ``arg_k = (log10 T - Ttra_k)/width_k``, where the transition
temperature and width depend on ``logQ = max(-14, log10 rho) - 2 log10 T + 12`` (Hirai et al. 2020,
appendix C).  The fit is evaluated by the compiled kernels in :mod:`.kernels` (the only run-time
path); its readable numpy statement is the test oracle ``tests/oracles/gasradrec.py``.

Phantom's quirks kept on purpose (they define its answers):

* ``rapid_tanh`` is a [7/6] rational approximation, glued at ``tanh_edge`` (found by one
  Newton step from 3.646738: Phantom's loop ``do while (corr/x > tol)`` stops as soon as the
  correction is negative) to ``sign(1,x) - tanh_c/x``; tanh_c is ~2e-15, not 0, so a saturated
  fraction is ~1e-15/|arg|, never exactly 0 or 1.
* ``rapid_sigm`` (molecular-hydrogen heat capacity) is a rational fit, not x/(1+|x|^n)^(1/n).
* ``dxion`` (Phantom's dx/dT, used by its sound speed and by its Newton iteration) lacks the
  1/ln(10) of d(log10 T)/dT; ``dcveffdlnT`` is a forward difference in ln T with
  ``dlog = 1e-4`` holding the fractions fixed; ``dimurecdlnd`` a forward difference in
  *log10* rho, divided by the same dlog.  The kernels' sound speed reproduces all of that.
* irecomb zeroes eion(1), eion(1:2) or eion(1:4) *after* logeion has been computed, so the
  transition temperatures never change with irecomb, only the energies.

For the temperature solve the kernels also use the *true* derivative of the energy.  Expressions
are written in Fortran's evaluation order (left to right, no re-association, integer powers as
products) so that values agree with gfortran to round-off.
"""
from __future__ import annotations

import math

import numpy as np

from ...constants import Rg

LN10 = math.log(10.0)

# ---- fit constants (ionization_setup) ------------------------------------------------------
EION0 = (4.36e12, 1.312e13, 2.3723e13, 5.2505e13)  # [erg/mol]: H2, HI, HeI, HeII
LOGEION = tuple(math.log10(e / Rg) for e in EION0)  # computed before irecomb zeroes any eion
FREC = 0.005
AREC = (math.log10(3500.0) / LOGEION[0], 0.821, 0.829, 0.846)  # arec1c(1) for H2 at logd < edge
AREC1_HI = 0.753  # arec1c(2): H2 at logd >= edge
BREC = (0.0, 0.055, 0.055, 0.055)  # brec1c(1)=0 for H2 at logd < edge
BREC1_HI = 0.055  # brec1c(2)
CREC = (0.02, 0.025, 0.015, 0.015)
DREC = (0.05, 0.05, 0.05, 0.05)
EDGE = -9.4  # log10(rho) switching the H2 fit
TROT = math.log(130.0)
TVIB = math.log(2000.0)
SIGROT = 0.7
SIGVIB = 0.7
SIGM_EDGE = 1.43713233658279
DLOG = 1.0e-4


def _solve_tanh_edge() -> float:
    """Phantom's solve_tanh_edge, including its loop test (stops once corr/x <= 1e-16)."""
    x = 3.646738
    corr = math.inf
    while corr / x > 1.0e-16:
        x2 = x * x
        num = 1.0 - (((x2 + 105.0) * x2 + 945.0) * x) / (((x2 + 28.0) * x2 + 63.0) * 15.0)
        b = (x2 + 28.0) * x2 + 63.0
        den = -((((x2 - 21.0) * x2 + 420.0) * x2 - 6615.0) * x2 + 59535.0) / (15.0 * (b * b))
        corr = num / den
        x = x - corr
    return x


TANH_EDGE = _solve_tanh_edge()
_x = TANH_EDGE
TANH_C = _x * (1.0 - ((_x * _x + 105.0) * _x * _x + 945.0) * _x / (((_x * _x + 28.0) * _x * _x + 63.0) * 15.0))
_b = (_x * _x + 28.0) * _x * _x + 63.0
DTANH_C = _x * _x * ((((_x * _x - 21.0) * _x * _x + 420.0) * _x * _x - 6615.0) * _x * _x + 59535.0) / (15.0 * (_b * _b))
del _x, _b


def eion_for(irecomb: int) -> np.ndarray:
    """eion(1:4) after init_eos_gasradrec: irecomb 1 drops H2, 2 drops H2+H, 3 drops all."""
    e = np.array(EION0, dtype=float)
    if irecomb == 1:
        e[0] = 0.0
    elif irecomb == 2:
        e[:2] = 0.0
    elif irecomb == 3:
        e[:] = 0.0
    elif irecomb != 0:
        raise ValueError(f"irecomb must be 0..3 (Phantom's init_eos sets ierr=1), got {irecomb}")
    return e
