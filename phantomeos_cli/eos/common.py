"""Pieces shared by the EOS families: Phantom's common parameters and small numeric helpers."""
from __future__ import annotations

import numpy as np

from .registry import ParamSpec


def _polyk_from_rk2(rk2: float) -> float:
    """Phantom's read_headeropts_eos: polyk = 2./3.*RK2 (2/3 folded first, as gfortran does)."""
    return (2.0 / 3.0) * float(rk2)


# -- parameters many families share (Phantom's names; defaults from eos.f90 module variables) ----
MU = ParamSpec("mu", 2.381, "mean molecular weight (Phantom's gmw); only in the .in file", infile_key="mu",
               minimum=0.0, aliases=("gmw",))
GAMMA = ParamSpec("gamma", None, "adiabatic index (header 'gamma')", header_key="gamma")
POLYK = ParamSpec("polyk", None, "sound speed squared / polytropic constant K, code units (header RK2 = 1.5 polyk)",
                  header_key="RK2", header_transform=_polyk_from_rk2)
POLYK2 = ParamSpec("polyk2", 0.0, "second polytropic constant (header 'polyk2')", header_key="polyk2")
QFACDISC = ParamSpec("qfacdisc", 0.75, "power-law index q of cs ~ r^-q (header 'qfacdisc')",
                     header_key="qfacdisc")
QFACDISC2 = ParamSpec("qfacdisc2", 0.75, "power-law index of the second temperature profile (header)",
                      header_key="qfacdisc2")
CS_MIN = ParamSpec("cs_min", 0.0, "sound-speed floor, code units: P/rho >= cs_min^2 (header 'cs_min')",
                   header_key="cs_min")
ISINK = ParamSpec("isink", 0, "sink the temperature profile is centred on (1-based; 0 means 1)",
                  header_key="isink", kind=int)
X_H = ParamSpec("X", 0.74, "hydrogen mass fraction (Phantom's X_in)", infile_key="X", minimum=0.0, maximum=1.0,
                aliases=("X_in",))
Z_METAL = ParamSpec("Z", 0.02, "metallicity (Phantom's Z_in)", infile_key="Z", minimum=0.0, maximum=1.0,
                    aliases=("Z_in",))


def temperature_from_ponrho(ponrho: np.ndarray, mu, units) -> np.ndarray:
    """T = temperature_coef * mu * P/rho [K], temperature_coef = unit_velocity^2/Rg (eos.f90).

    Evaluated in Phantom's order, (temperature_coef*mu)*ponrho."""
    return (units.temperature_coef * np.asarray(mu, dtype=float)) * ponrho


def fortran_max(a, b):
    """gfortran's ``max(a, b)``: b unless a > b, so ``max(nan, b)`` is b (numpy.maximum gives nan)."""
    a = np.asarray(a, dtype=float)
    return np.where(a > b, a, b)


def as_float_array(x, n: int | None = None) -> np.ndarray:
    """float64 array; a scalar is broadcast to length ``n`` when given."""
    arr = np.asarray(x, dtype=np.float64)
    if n is not None and arr.ndim == 0:
        arr = np.full(n, float(arr))
    return arr


def sqrt_nowarn(x):
    """sqrt giving nan for negative arguments without a RuntimeWarning (Fortran semantics)."""
    with np.errstate(invalid="ignore"):
        return np.sqrt(x)
