"""Synthetic Stamatellos/Lombardi tables (ieos 24) in Phantom's ``eos_lom.dat`` format.

Format (eos_stamatellos.f90 read_optab): ASCII; comment lines (``#`` first, or containing ``::``)
and blank lines before the line ``nx ny``; then nx*ny rows, density index outer and temperature
index inner, of rho [g/cm^3], T [K], u [erg/g], mu, kappa_bar, kappa_part [cm^2/g].

The analytic model (:class:`PowerLawGas`) on a (rho, T) grid, both log-spaced:
mu(rho) = mu0 + a_mu log10(rho);  u = cv kB T (T/T0)^beta / (mu m_H);
kappa_bar = k_b (rho/rho0)^x_b (T/T0)^y_b;  kappa_part = k_p (rho/rho0)^x_p (T/T0)^y_p.
Its exact inverse T(rho, u) is :meth:`PowerLawGas.temperature`.
"""
from __future__ import annotations

import os
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..constants import kb_on_mh


@dataclass(frozen=True)
class PowerLawGas:
    mu0: float = 2.6
    a_mu: float = 0.01
    cv: float = 2.5
    beta: float = 0.1
    T0: float = 100.0
    rho0: float = 1e-10
    k_b: float = 0.1
    x_b: float = 0.2
    y_b: float = 2.0
    k_p: float = 0.05
    x_p: float = 0.1
    y_p: float = 1.5

    def mu(self, rho: ArrayLike, T: ArrayLike | None = None) -> np.ndarray:
        return self.mu0 + self.a_mu * np.log10(rho)

    def energy(self, rho: ArrayLike, T: ArrayLike) -> np.ndarray:
        return self.cv * kb_on_mh * T * (T / self.T0) ** self.beta / self.mu(rho)

    def temperature(self, rho: ArrayLike, u: ArrayLike) -> np.ndarray:
        """The exact inverse of :meth:`energy` at fixed rho."""
        q = np.asarray(u) * self.mu(rho) / (self.cv * kb_on_mh) * self.T0 ** self.beta
        return q ** (1.0 / (1.0 + self.beta))

    def kappa_bar(self, rho: ArrayLike, T: ArrayLike) -> np.ndarray:
        return self.k_b * (rho / self.rho0) ** self.x_b * (T / self.T0) ** self.y_b

    def kappa_part(self, rho: ArrayLike, T: ArrayLike) -> np.ndarray:
        return self.k_p * (rho / self.rho0) ** self.x_p * (T / self.T0) ** self.y_p


def lombardi_grid(model: PowerLawGas | None = None, nx: int = 25, ny: int = 31,
                  logrho: tuple[float, float] = (-24.0, 0.0), logT: tuple[float, float] = (0.6, 4.0)) -> np.ndarray:
    """(nx, ny, 6) table: rho, T, u, mu, kappa_bar, kappa_part."""
    model = model or PowerLawGas()
    rho = 10.0 ** np.linspace(logrho[0], logrho[1], nx)
    T = 10.0 ** np.linspace(logT[0], logT[1], ny)
    R, TT = np.meshgrid(rho, T, indexing="ij")
    return np.stack([R, TT, model.energy(R, TT), model.mu(R, TT), model.kappa_bar(R, TT),
                     model.kappa_part(R, TT)], axis=-1)


def write_lombardi_table(path: str | os.PathLike, table: np.ndarray | None = None,
                         comments: Iterable[str] = ("# synthetic Lombardi-format table",
                                                   "# rho  T  u  mu  kappa_bar  kappa_part :: cgs"),
                         **kw: Any) -> Path:
    """Write ``table`` (default :func:`lombardi_grid` with ``kw``) as Phantom reads it."""
    table = table if table is not None else lombardi_grid(**kw)
    nx, ny, _ = table.shape
    path = Path(path)
    if path.is_dir() or path.suffix == "":
        path.mkdir(parents=True, exist_ok=True)
        path = path / "eos_lom.dat"
    with open(path, "w") as fh:
        for c in comments:
            fh.write(c + "\n")
        fh.write(f"{nx} {ny}\n")
        np.savetxt(fh, table.reshape(-1, 6), fmt="%.17e")
    return path
