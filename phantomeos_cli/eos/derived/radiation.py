"""beta_rad = P_rad/P = (a T^4/3)/P, with physcon's radiation constant (cgs in)."""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ...constants import radconst
from ..backend import kernel


@kernel
def beta_rad_cgs(temp, pres, out):
    for i in range(temp.shape[0]):
        t = temp[i]
        t2 = t * t
        out[i] = radconst * (t2 * t2) / 3.0 / pres[i]


def beta_rad(temp: ArrayLike, pres_cgs: ArrayLike) -> np.ndarray:
    """(a T^4/3)/P for T [K] and P [dyn/cm^2]."""
    t = np.ascontiguousarray(temp, dtype=np.float64)
    out = np.empty(t.shape[0])
    beta_rad_cgs(t, np.ascontiguousarray(pres_cgs, dtype=np.float64), out)
    return out
