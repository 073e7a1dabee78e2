"""Phantom's Helmholtz free-energy table ``helm_data.tab`` (ieos 15): layout, grid and reader.

Layout (as ``eos_helmholtz.f90: eos_helmholtz_init`` reads it, list-directed, one record per line):

1. ``imax*jmax`` records of 9 numbers, temperature index j outermost, density index i innermost:
   f, fd, ft, fdd, ftt, fdt, fddt, fdtt, fddtt -- the electron-positron free energy per unit mass
   (in the variable ``din = ye*rho``) and its derivatives (d = density, t = temperature);
2. ``imax*jmax`` records of 4: dpdf, dpdfd, dpdft, dpdfdt (dP_e/d(din) and its derivatives);
3. ``imax*jmax`` records of 4: ef, efd, eft, efdt (electron chemical potential eta);
4. ``imax*jmax`` records of 4: xf, xfd, xft, xfdt (electron+positron number density).

Phantom fixes imax = 271, jmax = 101 at compile time and the grid limits in the code, not the
file: log10 T from tlo = 3 to thi = 13, log10 din from dlo = -12 to dhi = 15, equally spaced
(steps 0.1 for the standard size).  Other sizes Phantom mentions (211x71, 136x51, 541x201) keep
those limits; :func:`read_helm_table` accepts them through ``shape`` for grid-refinement studies.

A file whose first token is ``version`` is a git-lfs pointer, which Phantom refuses; so do we.
"""
from __future__ import annotations

import math
import os
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ...errors import MissingInputError

IMAX = 271
JMAX = 101
TLO, THI = 3.0, 13.0
DLO, DHI = -12.0, 15.0

FREE_NAMES = ("f", "fd", "ft", "fdd", "ftt", "fdt", "fddt", "fdtt", "fddtt")
DPDF_NAMES = ("dpdf", "dpdfd", "dpdft", "dpdfdt")
EF_NAMES = ("ef", "efd", "eft", "efdt")
XF_NAMES = ("xf", "xfd", "xft", "xfdt")
#: the four blocks in file order: (names, values per record)
BLOCKS = ((FREE_NAMES, 9), (DPDF_NAMES, 4), (EF_NAMES, 4), (XF_NAMES, 4))
ALL_NAMES = FREE_NAMES + DPDF_NAMES + EF_NAMES + XF_NAMES


@dataclass
class Grid:
    """The density/temperature grid exactly as Phantom builds it (1-based in Fortran, 0-based here)."""

    imax: int
    jmax: int
    tlo: float
    tstp: float
    tstpi: float
    dlo: float
    dstp: float
    dstpi: float
    t: np.ndarray  # (jmax,) K
    d: np.ndarray  # (imax,) g/cm^3 (in ye*rho)
    dt: np.ndarray  # (jmax-1,) t(j+1)-t(j)
    dt2: np.ndarray
    dti: np.ndarray
    dt2i: np.ndarray
    dd: np.ndarray  # (imax-1,)
    dd2: np.ndarray
    ddi: np.ndarray
    dd2i: np.ndarray

    @property
    def tempmin(self) -> float:
        return float(self.t[0])

    @property
    def tempmax(self) -> float:
        return float(self.t[-1])

    @property
    def rhomin(self) -> float:
        return float(self.d[0])

    @property
    def rhomax(self) -> float:
        return float(self.d[-1])


def make_grid(imax: int = IMAX, jmax: int = JMAX) -> Grid:
    """Phantom's grid: step = (hi-lo)/real(n-1), node k at 10**(lo + (k-1)*step), spacings and inverses."""
    if imax < 2 or jmax < 2:
        raise ValueError("the Helmholtz grid needs at least 2 points per axis")
    tstp = (THI - TLO) / float(jmax - 1)
    dstp = (DHI - DLO) / float(imax - 1)
    # node k: 10.0**(lo + (k-1)*step) through the C library's pow, as gfortran calls it; numpy's
    # SIMD np.power differs from it by 1 ulp at some nodes (13 of the 271 density nodes here),
    # which moves the in-cell coordinates of every particle in those cells off Phantom's
    t = np.array([math.pow(10.0, TLO + float(k) * tstp) for k in range(jmax)])
    d = np.array([math.pow(10.0, DLO + float(k) * dstp) for k in range(imax)])
    dt = t[1:] - t[:-1]
    dd = d[1:] - d[:-1]
    dt2 = dt * dt
    dd2 = dd * dd
    return Grid(imax, jmax, TLO, tstp, 1.0 / tstp, DLO, dstp, 1.0 / dstp, t, d,
                dt, dt2, 1.0 / dt, 1.0 / dt2, dd, dd2, 1.0 / dd, 1.0 / dd2)


@dataclass
class HelmTable:
    """The 21 tables, each (imax, jmax) indexed [density, temperature], plus the grid."""

    grid: Grid
    arrays: dict = field(default_factory=dict)
    path: str | None = None

    def __getattr__(self, name):
        arrays = self.__dict__.get("arrays", {})
        if name in arrays:
            return arrays[name]
        raise AttributeError(name)

    @property
    def shape(self) -> tuple:
        return (self.grid.imax, self.grid.jmax)


def table_from_arrays(arrays: dict, shape: tuple[int, int] = (IMAX, JMAX), path: str | None = None) -> HelmTable:
    """A table from in-memory arrays {name: (imax, jmax)} (all 21 names), on Phantom's grid of that shape."""
    grid = make_grid(*shape)
    out = {}
    for name in ALL_NAMES:
        a = np.asarray(arrays[name], dtype=np.float64)
        if a.shape != tuple(shape):
            raise ValueError(f"table {name} has shape {a.shape}, expected {tuple(shape)}")
        out[name] = a
    return HelmTable(grid, out, path)


_FORTRAN_EXP = re.compile(r"(?<=[0-9.])([+-][0-9]{2,3})$")


def _to_float(tok: str) -> float:
    """One list-directed real: accepts D exponents and Fortran's 'E'-less 1.234-100 form."""
    t = tok.replace("D", "E").replace("d", "e")
    try:
        return float(t)
    except ValueError:
        t2 = _FORTRAN_EXP.sub(r"E\1", t)
        return float(t2)  # raises ValueError for real garbage


class _Records:
    """Sequential list-directed reads of n values, each read starting on a fresh line."""

    def __init__(self, lines, where: str):
        self.lines = lines
        self.pos = 0
        self.where = where

    def read_block(self, nrec: int, nval: int, label: str) -> np.ndarray:
        lines = self.lines
        start = self.pos
        stop = start + nrec
        # fast path: one record per line with at least nval numbers (extras on a line are ignored)
        if stop <= len(lines):
            chunk = lines[start:stop]
            try:
                rows = [ln.split()[:nval] for ln in chunk]
                if all(len(r) == nval for r in rows):
                    try:
                        arr = np.array(rows, dtype=np.float64)
                    except ValueError:
                        arr = np.array([[_to_float(x) for x in r] for r in rows], dtype=np.float64)
                    self.pos = stop
                    return arr
            except ValueError:
                pass
        # general path: a record may continue over several lines (blank lines skipped)
        out = np.empty((nrec, nval))
        pos = start
        for k in range(nrec):
            vals = []
            while len(vals) < nval:
                if pos >= len(lines):
                    raise MissingInputError(
                        f"{self.where}: ends inside the {label} block after {k} of {nrec} records "
                        f"(Phantom needs {nrec} records of {nval} numbers there; truncated or wrong size table)")
                toks = lines[pos].replace(",", " ").split()
                pos += 1
                try:
                    vals.extend(_to_float(x) for x in toks[:nval - len(vals)])
                except ValueError:
                    raise MissingInputError(
                        f"{self.where}: line {pos} is not numeric in the {label} block; "
                        f"not a Helmholtz table (helm_data.tab)") from None
            out[k] = vals
        self.pos = pos
        return out


def read_helm_table(path: str | os.PathLike, shape: tuple[int, int] = (IMAX, JMAX)) -> HelmTable:
    """Read ``helm_data.tab`` as Phantom does; ``shape`` = (imax, jmax) (Phantom: 271 x 101)."""
    path = Path(path)
    imax, jmax = int(shape[0]), int(shape[1])
    text = path.read_text(errors="replace")
    first = text.split(None, 1)[0] if text.strip() else ""
    if first[:7] == "version":
        raise MissingInputError(f"{path}: is a git-lfs pointer, not the table (Phantom: 'full datafile not "
                                f"present'); fetch the real helm_data.tab (git lfs pull, or Phantom's download)")
    lines = text.splitlines()
    rec = _Records(lines, str(path))
    nrec = imax * jmax
    arrays = {}
    for names, nval in BLOCKS:
        block = rec.read_block(nrec, nval, names[0])
        # file order: j outer, i inner -> reshape (jmax, imax) then transpose to [i, j]
        for k, name in enumerate(names):
            arrays[name] = np.ascontiguousarray(block[:, k].reshape(jmax, imax).T)
    return table_from_arrays(arrays, (imax, jmax), str(path))


def load_phantom_table(path: str | os.PathLike) -> HelmTable:
    """Loader for :func:`phantomeos_cli.tables.cached`: Phantom's standard 271 x 101 table."""
    return read_helm_table(path, (IMAX, JMAX))
