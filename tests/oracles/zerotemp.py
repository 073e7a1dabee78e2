"""Oracle for ieos 25 (zero-temperature degenerate electron gas): the formula of
phantomeos_cli/eos/zerotemp.py in array form with numpy, Phantom's operation order, the module's
folded constants.

numpy's vectorised ``power``/``log`` differ from the C library's (which the kernel calls, as gfortran's
code does) in the last bit now and then: where the formula is well conditioned the two agree to
round-off; at low density, where P is the round-off difference of two O(x) terms, they give different
noise (only the kernel is bit-identical to Phantom there).
"""
from __future__ import annotations

import numpy as np

from phantomeos_cli.eos.zerotemp import _AMU, _H3, _MEC2, _P_PREF, _THIRD, _THREE_AMU, _X_DENOM


def zerotemp_cgs_numpy(rho_cgs: np.ndarray, mu_e: float, power=np.power, log=np.log):
    """(P [dyn/cm^2], cs [cm/s]) with numpy; Phantom's operation order.  ``power``/``log``: numpy's by
    default; pass the C library's (tests/oracles/closed_forms.LIBM) to get the kernel's bits."""
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):
        ne = rho_cgs / (mu_e * _AMU)
        x = power((3.0 * ne * _H3) / _X_DENOM, _THIRD)
        x2 = x * x
        sq = np.sqrt(1.0 + x2)
        f = x * (2.0 * x2 - 3.0) * sq + 3.0 * log(x + sq)
        pres = _P_PREF * f
        cs = np.where(rho_cgs <= 0.0, 0.0, np.sqrt((_MEC2 * x2) / (_THREE_AMU * mu_e * sq)))
    return pres, cs
