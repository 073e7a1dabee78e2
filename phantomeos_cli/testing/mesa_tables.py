"""Synthetic MESA EOS tables (Phantom's ieos 10) in exactly the format Phantom reads.

Phantom's ``read_eos_mesa`` opens, for every Z in (0.00, 0.02, 0.04) and X in (0.00, 0.20, ...,
0.80), the file ``output_DE_z{Z:4.2f}x{X:4.2f}.bindata``: a gfortran *unformatted sequential*
file (``-frecord-marker=4``, native little-endian, ``-fdefault-real-8``).  Each record is
``int32 nbytes | payload | int32 nbytes``.  The records are

1. ``ne, nv, nvar2`` (three int32);
2. ``logV(1:nv)`` (float64), with logV = 20 + log10(rho) - 0.7 log10(u) (cgs);
3. ``logE(1:ne)`` (float64), logE = log10(u);
4. then, for each V (outer loop) and each E (inner loop), one record of ``nvar2`` float64:
   1 logRho, 2 logP, 3 logPgas, 4 logT, 5 dlnP/dlnrho|e, 6 dlnP/dlne|rho, 7 dlnT/dlnrho|e,
   8 dlnT/dlne|rho, 9 logS, 10 dlnT/dlnP|S, 11 Gamma1, 12 gamma.

The analytic model is a fully ionised ideal gas plus radiation with a fixed mean molecular
weight per file, ``P = rho Rg T/mu + a T^4/3``, ``u = 3/2 Rg T/mu + a T^4/rho``, with Phantom's
``Rg`` (the value ``get_1overmu_mesa`` uses) and ``radconst``.  Column 12 is written as
cp/cv = Gamma1/chi_rho; column 9 as log10 of a Sackur-Tetrode-like entropy; Phantom's ieos 10
reads neither.
"""
from __future__ import annotations

import os
from collections.abc import Callable, Iterable
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from .. import constants

RG = 8.31446261815324e7  # Phantom's get_1overmu_mesa constant (= physcon Rg)
ARAD = constants.radconst

NVAR = 12


def _repeated_sum(first: float, step: float, n: int) -> tuple:
    """Phantom builds its X and Z grids by repeated addition (h(i) = h(i-1) + dh)."""
    out = [first]
    for _ in range(n - 1):
        out.append(out[-1] + step)
    return tuple(out)


#: the compositions Phantom's init_eos_mesa reads (mesa_eos_z1=0, dz=0.02, nz=3; h1=0, dh=0.2, nh=5)
PHANTOM_Z = _repeated_sum(0.0, 0.02, 3)
PHANTOM_X = _repeated_sum(0.0, 0.2, 5)


def mesa_filename(z: float, x: float, prefix: str = "output_DE_") -> str:
    """Phantom's name for one table: prefix//'z'//F4.2(Z)//'x'//F4.2(X)//'.bindata'."""
    return f"{prefix}z{z:4.2f}x{x:4.2f}.bindata"


def phantom_filenames() -> list:
    """All the files Phantom opens, in its reading order (Z outer, X inner)."""
    return [mesa_filename(z, x) for z in PHANTOM_Z for x in PHANTOM_X]


def mu_ionised(X: float, Z: float) -> float:
    """Mean molecular weight of fully ionised H, He, metals: 1/(2X + 3Y/4 + Z/2)."""
    Y = 1.0 - X - Z
    return 1.0 / (2.0 * X + 0.75 * Y + 0.5 * Z)


# ---------------------------------------------------------------------------------------------
# the analytic model
# ---------------------------------------------------------------------------------------------
def temperature(rho: ArrayLike, u: ArrayLike, mu: float) -> np.ndarray:
    """T solving 3/2 Rg T/mu + a T^4/rho = u (Newton from above; converges monotonically)."""
    rho = np.asarray(rho, dtype=float)
    u = np.asarray(u, dtype=float)
    c1 = 1.5 * RG / mu
    c4 = ARAD / rho
    T = np.minimum(u / c1, np.sqrt(np.sqrt(u / c4)))
    for _ in range(200):
        f = c1 * T + c4 * T ** 4 - u
        dT = f / (c1 + 4.0 * c4 * T ** 3)
        T = T - dT
        if np.all(np.abs(dT) <= 1e-15 * T):
            break
    return T


def model(rho: ArrayLike, u: ArrayLike, mu: float) -> dict:
    """Every quantity of the model at (rho, u) [cgs]: P, Pgas, T, Gamma1, and the table columns."""
    rho = np.asarray(rho, dtype=float)
    u = np.asarray(u, dtype=float)
    T = temperature(rho, u, mu)
    pgas = rho * RG * T / mu
    prad = ARAD * T ** 4 / 3.0
    p = pgas + prad
    beta = pgas / p
    ugas = 1.5 * RG * T / mu
    urad = ARAD * T ** 4 / rho
    utot = ugas + urad
    chi_rho = beta  # dlnP/dlnrho at fixed T
    chi_t = 4.0 - 3.0 * beta  # dlnP/dlnT at fixed rho
    dlnT_dlnrho_e = urad / (ugas + 4.0 * urad)
    dlnT_dlne_rho = utot / (ugas + 4.0 * urad)
    gamma3m1 = (2.0 / 3.0) * (4.0 - 3.0 * beta) / (beta + 12.0 * (2.0 / 3.0) * (1.0 - beta))
    gamma1 = beta + (4.0 - 3.0 * beta) * gamma3m1
    nabla_ad = gamma3m1 / gamma1
    s = (1.0 / mu) * (np.log(T ** 1.5 / rho) + 20.0) + 4.0 * ARAD * T ** 3 / (3.0 * rho * RG)
    return {
        "logRho": np.log10(rho), "logP": np.log10(p), "logPgas": np.log10(pgas), "logT": np.log10(T),
        "dlnP_dlnrho_e": chi_rho + chi_t * dlnT_dlnrho_e, "dlnP_dlne_rho": chi_t * dlnT_dlne_rho,
        "dlnT_dlnrho_e": dlnT_dlnrho_e, "dlnT_dlne_rho": dlnT_dlne_rho, "logS": np.log10(s),
        "nabla_ad": nabla_ad, "Gamma1": gamma1, "gamma": gamma1 / chi_rho,
        "P": p, "Pgas": pgas, "T": T, "mu": np.full_like(T, mu),
    }


COLUMN_ORDER = ("logRho", "logP", "logPgas", "logT", "dlnP_dlnrho_e", "dlnP_dlne_rho", "dlnT_dlnrho_e",
                "dlnT_dlne_rho", "logS", "nabla_ad", "Gamma1", "gamma")


def rho_from_logs(logV: ArrayLike, logE: ArrayLike) -> np.ndarray:
    """rho [g/cm^3] at (logV, logE): log rho = logV + 0.7 logE - 20."""
    return 10.0 ** (np.asarray(logV) + 0.7 * np.asarray(logE) - 20.0)


def model_on_grid(logE: np.ndarray, logV: np.ndarray, mu: float) -> np.ndarray:
    """(nv, ne, 12) column values in the file's record order (V outer, E inner)."""
    LV, LE = np.meshgrid(logV, logE, indexing="ij")
    m = model(rho_from_logs(LV, LE), 10.0 ** LE, mu)
    return np.stack([m[c] for c in COLUMN_ORDER], axis=-1)


# ---------------------------------------------------------------------------------------------
# writing
# ---------------------------------------------------------------------------------------------
def _record(payload: bytes, endian: str) -> bytes:
    marker = np.array([len(payload)], dtype=endian + "i4").tobytes()
    return marker + payload + marker


def write_table(path: str | os.PathLike, logE: ArrayLike, logV: ArrayLike, data: ArrayLike, endian: str = "<") -> Path:
    """Write one file: ``data`` is (nv, ne, nvar2), V outer / E inner, as Phantom reads it."""
    logE = np.asarray(logE, dtype=float)
    logV = np.asarray(logV, dtype=float)
    data = np.asarray(data, dtype=float)
    nv, ne, nvar = data.shape
    if logE.shape != (ne,) or logV.shape != (nv,):
        raise ValueError(f"data shape {data.shape} does not match logV ({logV.size}) x logE ({logE.size})")
    f8, i4 = endian + "f8", endian + "i4"
    rec = np.zeros((nv, ne), dtype=[("m1", i4), ("v", f8, (nvar,)), ("m2", i4)])
    rec["m1"] = rec["m2"] = 8 * nvar
    rec["v"] = data
    path = Path(path)
    with open(path, "wb") as fh:
        fh.write(_record(np.array([ne, nv, nvar], dtype=i4).tobytes(), endian))
        fh.write(_record(logV.astype(f8).tobytes(), endian))
        fh.write(_record(logE.astype(f8).tobytes(), endian))
        fh.write(rec.tobytes())
    return path


def default_grid(refine: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """A coarse (logE, logV) grid covering gas- and radiation-dominated regimes.

    logE = 12..16 in steps of 0.2/refine, logV = 0..14 in steps of 0.5/refine.
    """
    ne = 20 * refine + 1
    nv = 28 * refine + 1
    return np.linspace(12.0, 16.0, ne), np.linspace(0.0, 14.0, nv)


def write_synthetic_tables(directory: str | os.PathLike, logE: np.ndarray | None = None, logV: np.ndarray | None = None,
                           *, mu_of: Callable[[float, float], float] = mu_ionised, zs: Iterable[float] = PHANTOM_Z,
                           xs: Iterable[float] = PHANTOM_X, endian: str = "<") -> Path:
    """Write one file per (Z, X) of ``zs`` x ``xs`` (default: every file Phantom opens).

    Each file tabulates the ideal gas + radiation model with mu = ``mu_of(X, Z)``.  Returns the
    directory.
    """
    if logE is None or logV is None:
        logE, logV = default_grid()
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    for z in zs:
        for x in xs:
            write_table(directory / mesa_filename(z, x), logE, logV, model_on_grid(logE, logV, mu_of(x, z)),
                        endian=endian)
    return directory


def write_uniform_tables(directory: str | os.PathLike, logE: np.ndarray | None = None, logV: np.ndarray | None = None,
                         mu: float = 0.6, endian: str = "<") -> Path:
    """Every file Phantom opens, all with one composition (mu): one file written, the others
    symbolic links to it (copies where links are not possible).  Composition interpolation then
    changes nothing, so only the (logE, logV) interpolation is left to test."""
    import shutil

    if logE is None or logV is None:
        logE, logV = default_grid()
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    names = phantom_filenames()
    first = write_table(directory / names[0], logE, logV, model_on_grid(logE, logV, mu), endian=endian)
    for name in names[1:]:
        target = directory / name
        if target.exists() or target.is_symlink():
            target.unlink()
        try:
            target.symlink_to(first.name)
        except OSError:
            shutil.copyfile(first, target)
    return directory
