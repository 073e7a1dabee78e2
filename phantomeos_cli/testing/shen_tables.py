"""Synthetic Shen NL3 tables (ieos 16) in Phantom's ``eos_binary_table.dat`` format.

Format (eos_shen.f90 read_binary_table): gfortran sequential unformatted, one record per grid point,
4-byte little-endian record markers around 6 float64: T [MeV], Y_p, n_B [fm^-3], F [MeV], P [MeV fm^-3],
S [k_B]; n_B runs fastest, then Y_p, then T.  Phantom's own grid is 328 x 53 x 109 (nr, ny, nt); the
axes here follow Shen's layout (T[0] = 0 then uniform in log10 T up to 10^1.875 MeV; Y_p = 0, then
0.05 ... 0.56 uniformly; n_B uniform in log10 from 1e-8 to 10^0.175 fm^-3) on any coarser grid.

The analytic model (:class:`PolytropePlusIdeal`) is a cold polytrope plus an ideal nucleon gas:
P = K n^Gamma + n T, E/baryon = K n^(Gamma-1)/(Gamma-1) + 1.5 T, S/baryon = 1.5 ln(1 + T/T_s) + s0,
F = E - T S, all scaled by (1 + a (Y_p - 0.05)) so that the Y_p slices differ.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

NR, NT, NY = 328, 109, 53
_REC = np.dtype([("m1", "<i4"), ("v", "<f8", (6,)), ("m2", "<i4")])


@dataclass(frozen=True)
class PolytropePlusIdeal:
    K: float = 200.0  # MeV fm^(3 Gamma - 3)
    Gamma: float = 2.5
    T_s: float = 0.1  # MeV
    s0: float = 1.0
    a_y: float = 0.5

    def yfac(self, y: ArrayLike) -> np.ndarray:
        return 1.0 + self.a_y * (np.asarray(y, dtype=float) - 0.05)

    def pressure(self, n: ArrayLike, T: ArrayLike, y: ArrayLike = 0.05) -> np.ndarray:
        """MeV fm^-3."""
        return (self.K * np.power(n, self.Gamma) + n * T) * self.yfac(y)

    def entropy(self, n: ArrayLike, T: ArrayLike, y: ArrayLike = 0.05) -> np.ndarray:
        return (1.5 * np.log1p(T / self.T_s) + self.s0) * self.yfac(y) + 0.0 * n

    def energy(self, n: ArrayLike, T: ArrayLike, y: ArrayLike = 0.05) -> np.ndarray:
        """MeV per baryon (E = F + T S)."""
        return (self.K * np.power(n, self.Gamma - 1.0) / (self.Gamma - 1.0) + 1.5 * T) * self.yfac(y)

    def free_energy(self, n: ArrayLike, T: ArrayLike, y: ArrayLike = 0.05) -> np.ndarray:
        return self.energy(n, T, y) - T * self.entropy(n, T, y)


def shen_axes(nr: int = 34, nt: int = 28, ny: int = 6, logn: tuple[float, float] = (-8.0, 0.175),
              logt: tuple[float, float] = (-0.8, 1.875),
              yp: tuple[float, float] = (0.05, 0.56)) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(T, Y_p, n_B) axes laid out as Shen's: T[0] = 0, Y_p[0] = 0."""
    t = np.concatenate([[0.0], 10.0 ** np.linspace(logt[0], logt[1], nt - 1)])
    y = np.concatenate([[0.0], np.linspace(yp[0], yp[1], ny - 1)])
    d = 10.0 ** np.linspace(logn[0], logn[1], nr)
    d[0] = 1.0e-8 if logn[0] == -8.0 else d[0]  # exactly Phantom's rlow, as in Shen's table
    y[1] = 0.05  # exactly the Y_p Phantom asks for
    return t, y, d


def shen_grid(model: PolytropePlusIdeal | None = None, nr: int = 34, nt: int = 28, ny: int = 6,
              **axes: tuple[float, float]) -> dict[str, np.ndarray]:
    """Arrays t, y, d, f, p, s indexed [i_T, j_Y, k_rho] from the analytic model."""
    model = model or PolytropePlusIdeal()
    t, y, d = shen_axes(nr, nt, ny, **axes)
    T, Y, D = np.meshgrid(t, y, d, indexing="ij")
    return {"t": T, "y": Y, "d": D, "f": model.free_energy(D, T, Y), "p": model.pressure(D, T, Y),
            "s": model.entropy(D, T, Y)}


def write_shen_table(path: str | os.PathLike, grid: dict | None = None, **kw: Any) -> Path:
    """Write ``grid`` (default: :func:`shen_grid` with ``kw``) as eos_binary_table.dat records."""
    grid = grid if grid is not None else shen_grid(**kw)
    cols = ("t", "y", "d", "f", "p", "s")
    n = grid["p"].size
    rec = np.empty(n, dtype=_REC)
    rec["m1"] = 48
    rec["m2"] = 48
    rec["v"] = np.stack([np.asarray(grid[c], dtype="<f8").reshape(-1) for c in cols], axis=1)
    path = Path(path)
    if path.is_dir() or path.suffix == "":
        path.mkdir(parents=True, exist_ok=True)
        path = path / "eos_binary_table.dat"
    rec.tofile(path)
    return path
