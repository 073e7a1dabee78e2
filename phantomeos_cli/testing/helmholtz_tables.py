"""A synthetic ``helm_data.tab`` in Phantom's format, from an analytic electron free energy.

The model (per unit mass in the table variable d = ye*rho, as Timmes' table is) is

    f(d, T) = -Nk T (1.5 ln T - ln d + C) + Kd d^(2/3) - B T^2 d^(-2/3)

with Nk = N_A k: a non-degenerate ideal electron gas (P = n_e k T), a non-relativistic degenerate
term (P = (2/3) Kd d^(5/3), Kd set from the electron mass so that P matches the Chandrasekhar NR
limit), and a Sommerfeld-like coupling term (P = (2/3) B T^2 d^(1/3)).  C is the ideal-gas
constant ln(2 (2 pi m_e k / h^2)^1.5 / N_A) + 1 plus an offset of 45 that keeps the electron
entropy positive over the whole grid (it changes neither P nor e).  Every derivative the table
holds is analytic, as are the sixth derivatives that bound the biquintic interpolation error.

Derived tables: dpdf = d(d^2 f_d)/dd and its derivatives; ef = eta = (f + d f_d)/(Nk T) (the
electron chemical potential over kT); xf = N_A d (electron number density).
"""
from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from .. import constants as K
from ..eos.helmholtz.table import ALL_NAMES, BLOCKS, IMAX, JMAX, HelmTable, make_grid, table_from_arrays

_C0 = math.log(2.0 * (2.0 * math.pi * K.mass_electron_cgs * K.kboltz / (K.planckh * K.planckh)) ** 1.5
               / K.avogadro)
# non-relativistic degenerate electrons: P = (3 pi^2)^(2/3) hbar^2 / (5 m_e) n_e^(5/3), n_e = N_A d
_KNR = (3.0 * math.pi ** 2) ** (2.0 / 3.0) * K.planckhbar ** 2 / (5.0 * K.mass_electron_cgs) \
    * K.avogadro ** (5.0 / 3.0)


def _ff(a: float, k: int) -> float:
    """Falling factorial a (a-1) ... (a-k+1): the k-th derivative factor of x^a."""
    r = 1.0
    for i in range(k):
        r *= a - i
    return r


@dataclass(frozen=True)
class AnalyticElectronGas:
    nk: float = K.avogadro * K.kboltz
    c: float = _C0 + 1.0 + 45.0
    kd: float = 1.5 * _KNR
    b: float = 1.0e-13

    # -- the free energy and its derivatives (d = ye*rho [g/cm^3], t = T [K]) ----------------------
    def derivatives(self, d: ArrayLike, t: ArrayLike) -> dict:
        """All 21 table quantities, plus fddd and fdddt, at (d, t) (broadcast)."""
        d = np.asarray(d, dtype=float)
        t = np.asarray(t, dtype=float)
        nk, kd, b = self.nk, self.kd, self.b
        lt, ld = np.log(t), np.log(d)
        d23, dm23 = d ** (2 / 3), d ** (-2 / 3)
        out = {
            "f": -nk * t * (1.5 * lt - ld + self.c) + kd * d23 - b * t * t * dm23,
            "fd": nk * t / d + (2 / 3) * kd * d23 / d + (2 / 3) * b * t * t * dm23 / d,
            "fdd": -nk * t / d ** 2 - (2 / 9) * kd * d23 / d ** 2 - (10 / 9) * b * t * t * dm23 / d ** 2,
            "fddd": 2 * nk * t / d ** 3 + (8 / 27) * kd * d23 / d ** 3 + (80 / 27) * b * t * t * dm23 / d ** 3,
            "ft": -nk * (1.5 * lt - ld + self.c) - 1.5 * nk - 2 * b * t * dm23,
            "ftt": -1.5 * nk / t - 2 * b * dm23 + 0 * d,
            "fdt": nk / d + (4 / 3) * b * t * dm23 / d,
            "fddt": -nk / d ** 2 - (20 / 9) * b * t * dm23 / d ** 2,
            "fdddt": 2 * nk / d ** 3 + (160 / 27) * b * t * dm23 / d ** 3,
            "fdtt": (4 / 3) * b * dm23 / d + 0 * t,
            "fddtt": -(20 / 9) * b * dm23 / d ** 2 + 0 * t,
        }
        f, fd, fdd, fddd = out["f"], out["fd"], out["fdd"], out["fddd"]
        ft, fdt, fddt, fdddt = out["ft"], out["fdt"], out["fddt"], out["fdddt"]
        out["dpdf"] = 2 * d * fd + d * d * fdd
        out["dpdfd"] = 2 * fd + 4 * d * fdd + d * d * fddd
        out["dpdft"] = 2 * d * fdt + d * d * fddt
        out["dpdfdt"] = 2 * fdt + 4 * d * fddt + d * d * fdddt
        nkt = nk * t
        g = f + d * fd  # d(d f)/dd
        gd = 2 * fd + d * fdd
        gt = ft + d * fdt
        gdt = 2 * fdt + d * fddt
        out["ef"] = g / nkt
        out["efd"] = gd / nkt
        out["eft"] = gt / nkt - g / (nkt * t)
        out["efdt"] = gdt / nkt - gd / (nkt * t)
        out["xf"] = K.avogadro * d + 0 * t
        out["xfd"] = K.avogadro + 0 * d * t
        out["xft"] = 0 * d * t
        out["xfdt"] = 0 * d * t
        return out

    def d6_density(self, d: ArrayLike, t: ArrayLike) -> np.ndarray:
        """|d^6 f / dd^6|."""
        d = np.asarray(d, dtype=float)
        t = np.asarray(t, dtype=float)
        v = (self.nk * t * (-120.0) / d ** 6 + self.kd * _ff(2 / 3, 6) * d ** (2 / 3 - 6)
             - self.b * t * t * _ff(-2 / 3, 6) * d ** (-2 / 3 - 6))
        return np.abs(v)

    def d6_temperature(self, d: ArrayLike, t: ArrayLike) -> np.ndarray:
        """|d^6 f / dT^6| (only the -1.5 Nk T ln T term contributes)."""
        t = np.asarray(t, dtype=float)
        return np.abs(-36.0 * self.nk / t ** 5) + 0 * np.asarray(d, dtype=float)

    # -- electron thermodynamics in Phantom's conventions (P = din^2 f_d, s = -ye f_t, ...) -------
    def electron_pressure(self, din: ArrayLike, t: ArrayLike) -> np.ndarray:
        return din * din * self.derivatives(din, t)["fd"]

    def electron_energy(self, din: ArrayLike, t: ArrayLike, ye: ArrayLike) -> np.ndarray:
        q = self.derivatives(din, t)
        return ye * q["f"] - t * q["ft"] * ye

    def electron_entropy(self, din: ArrayLike, t: ArrayLike, ye: ArrayLike) -> np.ndarray:
        return -self.derivatives(din, t)["ft"] * ye

    # -- tables --------------------------------------------------------------------------------
    def arrays(self, shape: tuple[int, int] = (IMAX, JMAX)) -> dict:
        grid = make_grid(*shape)
        dd, tt = np.meshgrid(grid.d, grid.t, indexing="ij")
        q = self.derivatives(dd, tt)
        return {k: np.ascontiguousarray(np.broadcast_to(q[k], dd.shape), dtype=float) for k in ALL_NAMES}

    def table(self, shape: tuple[int, int] = (IMAX, JMAX)) -> HelmTable:
        """The table in memory (no file), on Phantom's grid of the given size."""
        return table_from_arrays(self.arrays(shape), shape)


def write_helm_table(path: str | os.PathLike, model: AnalyticElectronGas | None = None,
                     shape: tuple[int, int] = (IMAX, JMAX),
                     fmt: str = "%.17e") -> Path:
    """Write ``helm_data.tab`` in Phantom's layout (a directory gets the file inside it)."""
    model = model or AnalyticElectronGas()
    path = Path(path)
    if path.is_dir() or path.suffix == "":
        path.mkdir(parents=True, exist_ok=True)
        path = path / "helm_data.tab"
    arrays = model.arrays(shape)
    with open(path, "w") as fh:
        for names, _nval in BLOCKS:
            # records run with density fastest, temperature slowest: [j, i] order
            block = np.column_stack([arrays[nm].T.ravel() for nm in names])
            np.savetxt(fh, block, fmt=fmt, delimiter="  ")
    return path
