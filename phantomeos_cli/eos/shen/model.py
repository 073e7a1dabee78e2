"""Shen (2012) NL3 nuclear equation of state for neutron stars: ieos 16 (eos_shen.f90, eos.f90 case 16).

Table: ``eos_binary_table.dat`` (Phantom's data/eos/shen), gfortran sequential unformatted, 4-byte
record markers, one record of 6 float64 per grid point: T [MeV], Y_p, n_B [fm^-3], F [MeV/baryon],
P [MeV fm^-3], S [k_B/baryon] (Phantom's comment calls S "energy per baryon"; it enters only as
E = F + T S).  Records run with n_B fastest, then Y_p, then T: Phantom's grid is 328 n_B x 53 Y_p x
109 T (compile-time constants nr, ny, nt).  In Shen's grid T[0] = 0 and log10 T, log10 n_B are
uniform; Y_p = 0, 0.05, 0.06, ..., 0.56.

What the model needs.  Phantom passes the *energy slot* ``eni`` as the temperature in K ("eni is
actually tempi"): a dump made with ieos 16 evolves T, so the column our pipeline hands over as u
(``state.u``) is taken as T [K] with no unit conversion.  Without it Phantom stops (fatal); here
every particle gets NaN and a flag.  Y_p is fixed at 0.05 by eos.f90.  Outputs: pressure, sound
speed (from finite differences of the interpolated pressure, as Phantom does), temperature = eni.

The lookup reproduces cubic_readeos: the cell is the first i, j, k with axis[i-1] <= x < axis[i],
weights linear in log10 n_B, in T for the first T cell and in log10 T above it, linear in Y_p;
then Catmull-Rom cubics (Phantom's ``Cint``) along n_B, then T, then Y_p, falling back to linear
interpolation in the first and last cell of each axis.  The low-density extension (n_B <= 1e-8
fm^-3: linear extrapolation from the table edge, or Phantom's ideal-gas continuation with its
"turning point"), and the choice between classical and relativistic sound speeds, follow
eos_shen_NL3 / sound_speed_comb, including their inconsistent turning points (+2 in one, not the
other) and hard-coded constants (kb = 1.38e-16, m_H = 1.67e-24, c = 3e10).

Hard cases (NaN plus a flag; Phantom has no usable answer there):
* T >= 74.989 MeV or T < 0 at a lookup: Phantom prints "Invalid ... Temperature" and returns with
  the values unset (P stays 0, the sound speed is stack garbage);
* a lookup density outside [1e-8, 1.496) fm^-3 (e.g. n_B*1.0001 above the top, or the classical
  sound speed below the table at low T): Phantom prints "Invalid density" and then *reads stdin*
  (``read(5,*)``), which blocks or, with stdin at EOF, stops the run;
* a point no table cell brackets (non-finite inputs): values unset in Phantom (compiled, a NaN T
  at an in-table density returns P = 0, p's initial value, and a NaN sound speed, with no message).
Consequence worth knowing: below the table (n_B <= 1e-8) only the edge extrapolation with
T >= ~1.04 MeV gets a sound speed; Phantom's ideal-gas continuations (T < 0.226 MeV, or rho above
the turning point) always reach the invalid-density stdin read in the classical sound speed.

Checked against Phantom's own eos_shen.f90 compiled with gfortran (Phantom's flags) on full-size
tables from :mod:`phantomeos_cli.testing.shen_tables` (Y_p = 0.05 on a node, inside a cubic Y_p
cell, and in the linear first cell), every pressure and sound-speed branch, table nodes, the edge
cells, off-table T and densities: P, cs and T bit-identical wherever Phantom has a value, and
Phantom's "Invalid ..." messages on exactly the particles flagged here (the only difference is the
NaN-T case above).  The pressure of the ideal-gas continuations, which Phantom computes before its
sound speed reaches the stdin read, is bit-identical too.  One path: eos_shen_nl3 runs in the numba
kernel of :mod:`.kernels`, for any number of particles; its numpy re-statement is the tests' oracle
(tests/oracles/shen.py), held bit-identical to it.

Deviation on purpose: Phantom only reads 328 x 109 x 53 tables.  A file with fewer records (a small
synthetic test table) is accepted here with its dimensions inferred from the axis values; the
Y_p-boundary test that Phantom hard-codes as 53-1 becomes ny-1 (identical for Phantom's table).
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from ...errors import MissingInputError
from ...params import Params
from .. import tables
from ..registry import EOSState, register
from . import kernels
from .constants import (  # noqa: F401
    AMU,
    AMU_FM3,
    BAD_RHO,
    BAD_T,
    C_LIGHT,
    FM3,
    FM3_AMU,
    FMTOCM,
    KB_SHEN,
    LOG_EDGE1_CGS,
    MEV_FM3,
    MEVTOERG,
    MEVTOK,
    MH_SHEN,
    NO_CELL,
    OK,
    R_EDGE1,
    R_EDGE2,
    R_IDEAL,
    RLOW,
    RUP,
    TLOW,
    TUP,
    YLOW,
    YP,
    YUP,
)
from .kernels import log10

# -- Phantom's grid (eos_shen.f90); its constants are in .constants, shared with the kernel ----------
NR, NT, NY = 328, 109, 53
FILENAME = "eos_binary_table.dat"
SUBDIR = "shen"

_REC = np.dtype([("m1", "<i4"), ("v", "<f8", (6,)), ("m2", "<i4")])
_COLS = ("t", "y", "d", "f", "p", "s")

FLAG_NO_ENI = ("no eni (temperature) passed: Phantom stops ('tried to call NL3 eos without passing "
               "temperature'); pass T [K] as u")
FLAG_T_RANGE = ("T outside the Shen table (T >= 74.989 MeV or T < 0): Phantom prints 'Invalid ... "
                "Temperature' and leaves P/cs unset; NaN")
FLAG_RHO_RANGE = ("a table lookup density outside 1e-8 <= n_B < 1.496 fm^-3: Phantom prints 'Invalid density' "
                  "and reads stdin (blocks or stops); NaN")
FLAG_NO_CELL = "no table cell brackets the point (Phantom leaves the value unset); NaN"


# ------------------------------------------------------------------------------------------------
# reading the table
# ------------------------------------------------------------------------------------------------
def _records(path: Path) -> np.ndarray:
    """The file as a memory-mapped array of records, markers checked (first and last)."""
    size = path.stat().st_size
    if size == 0 or size % _REC.itemsize:
        raise MissingInputError(f"{path}: not a Shen eos_binary_table.dat (size {size} is not a multiple of "
                                f"{_REC.itemsize}-byte records of 6 float64 with 4-byte markers)")
    rec = np.memmap(path, dtype=_REC, mode="r")
    for r in (rec[0], rec[-1]):
        if r["m1"] != 48 or r["m2"] != 48:
            raise MissingInputError(f"{path}: record markers are {int(r['m1'])}/{int(r['m2'])}, expected 48 "
                                    f"(gfortran unformatted, little-endian, 6 float64 per record)")
    return rec


def _dims(rec: np.ndarray, path: Path) -> tuple:
    """(nr, nt, ny): Phantom's when the file holds at least that many records, else inferred."""
    n = rec.shape[0]
    if n >= NR * NT * NY:
        return NR, NT, NY
    v = rec["v"]
    t, y = v[:, 0], v[:, 1]
    change = np.flatnonzero((t != t[0]) | (y != y[0]))
    nr = int(change[0]) if change.size else n
    tblock = np.flatnonzero(t[::nr] != t[0])
    ny = int(tblock[0]) if tblock.size else n // nr
    nt = n // (nr * ny) if nr * ny else 0
    if nr < 2 or ny < 2 or nt < 2 or nr * ny * nt != n:
        raise MissingInputError(f"{path}: {n} records do not form a T x Y_p x n_B grid "
                                f"(Phantom reads exactly {NR}x{NT}x{NY} = {NR * NT * NY})")
    return nr, nt, ny


def read_shen_table(path: str | os.PathLike) -> dict:
    """The whole table as arrays indexed [i_T, j_Y, k_rho]: t, y, d, f, p, s (plus nr, nt, ny)."""
    path = Path(path)
    rec = _records(path)
    nr, nt, ny = _dims(rec, path)
    v = np.asarray(rec["v"][: nr * nt * ny]).reshape(nt, ny, nr, 6)
    out = {c: np.ascontiguousarray(v[..., i]) for i, c in enumerate(_COLS)}
    out.update(nr=nr, nt=nt, ny=ny)
    return out


@dataclass
class ShenTable:
    """What the lookup at Y_p = 0.05 needs: the axes and the (up to) four Y_p slices around it.

    Slice arrays have shape (4, nt, nr), slot s holding Y index j0-1+s (NaN where absent)."""

    nr: int
    nt: int
    ny: int
    t_axis: np.ndarray  # t1(1,i,1)
    y_axis: np.ndarray  # y1(1,1,j)
    d_axis: np.ndarray  # d1(k,1,1)
    j0: int  # 0-based jff for yin = YP (-1: none)
    ybnd: bool  # jff == 1 or jff == ny-1 (1-based): linear in Y_p
    T: np.ndarray
    T2: np.ndarray  # log10 T (row 0 unused)
    D2: np.ndarray  # log10 n_B
    gye: np.ndarray  # (nt, nr): Y_p weight per (T, n_B) cell
    F: np.ndarray
    P: np.ndarray
    S: np.ndarray
    collapsed: bool  # gye == 0 everywhere and slices finite: the Y_p cubic returns slot 1 exactly


def _first_bracket(axis: np.ndarray, x: float) -> int:
    """0-based lower index of the first cell with axis[i] <= x < axis[i+1]; -1 if none."""
    for i in range(axis.size - 1):  # a loop over a table axis
        if axis[i] <= x < axis[i + 1]:
            return i
    return -1


def load_shen(path: str | os.PathLike) -> ShenTable:
    """Loader for tables.cached: reads only the Y_p slices needed at Y_p = 0.05 (memory-mapped)."""
    path = Path(path)
    rec = _records(path)
    nr, nt, ny = _dims(rec, path)
    v = rec["v"][: nr * nt * ny].reshape(nt, ny, nr, 6)
    t_axis = np.array(v[:, 0, 0, 0])
    y_axis = np.array(v[0, :, 0, 1])
    d_axis = np.array(v[0, 0, :, 2])
    for name, ax in (("T", t_axis), ("n_B", d_axis)):
        if not np.all(np.diff(ax) > 0):
            raise MissingInputError(f"{path}: the {name} axis is not strictly increasing; not a Shen table")
    j0 = _first_bracket(y_axis, YP)
    slabs = np.full((4, nt, nr, 6), np.nan)
    if j0 >= 0:
        for s in range(4):
            j = j0 - 1 + s
            if 0 <= j < ny:
                slabs[s] = v[:, j, :, :]
    ybnd = j0 == 0 or j0 == ny - 2
    with np.errstate(divide="ignore", invalid="ignore"):
        T = np.ascontiguousarray(slabs[..., 0])
        T2 = log10(T)
        D2 = log10(slabs[..., 2])
        gye = (YP - slabs[1, :, :, 1]) / (slabs[2, :, :, 1] - slabs[1, :, :, 1])
    F, P, S = (np.ascontiguousarray(slabs[..., c]) for c in (3, 4, 5))
    used = [1, 2] if ybnd else [0, 1, 2, 3]
    collapsed = bool(j0 >= 0 and np.all(gye == 0.0)
                     and all(np.all(np.isfinite(a[used])) for a in (F, P, S)))
    return ShenTable(nr, nt, ny, t_axis, y_axis, d_axis, j0, ybnd, T, T2, D2, gye, F, P, S, collapsed)


def find_table(tables_dir: str | os.PathLike | None = None) -> Path:
    """The eos_binary_table.dat to use; TableNotFoundError (one line) otherwise."""
    d = tables.find_tables(16, [FILENAME], SUBDIR, tables_dir=tables_dir,
                           extra_dirs=[os.environ.get("PHANTOM_DIR"), os.getcwd()])
    return d / FILENAME


# ------------------------------------------------------------------------------------------------
# eos_shen_NL3 (cubic_readeos, the low-density extension, sound_speed_comb): the kernel
# ------------------------------------------------------------------------------------------------
def eos_shen_nl3(tab: ShenTable, rho_cgs: ArrayLike,
                 temp_K: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """eos_shen_NL3(rin_cgs, tin_cgs, 0.05): (P [dyn/cm^2], cs [cm/s], code) for arrays (broadcast),
    in the compiled kernel (:func:`.kernels.eos_shen_nl3`); code OK, BAD_T, BAD_RHO or NO_CELL."""
    return kernels.eos_shen_nl3(tab, rho_cgs, temp_K)


def get_table(tables_dir: str | os.PathLike | None = None) -> ShenTable:
    return tables.cached(find_table(tables_dir), load_shen)


@register(16, "Shen (2012) NL3 nuclear EOS (neutron stars; table; u slot holds T [K])",
          optional=("u", "tables"), yields=("pressure", "sound_speed", "temperature"), tolerance=1e-12,
          temperature_range=(2.7, 8.7e11))
def shen_nl3(state: EOSState, p: Params) -> dict:
    """eos.f90 case(16): P and cs from the Shen NL3 table at Y_p = 0.05, with T [K] = eni."""
    rho = state.rho
    n = rho.shape[0]
    units = state.units
    tab = get_table(state.extra.get("tables"))  # Phantom's init_eos fails without the table
    if state.u is None:  # Phantom: fatal
        nan = np.full(n, np.nan)
        return {"ponrho": nan, "pressure": nan.copy(), "sound_speed": nan.copy(), "temperature": nan.copy(),
                "flags": {FLAG_NO_ENI: np.ones(n, dtype=bool)}}
    eni = state.u
    p_cgs, cs_cgs, code = eos_shen_nl3(tab, rho * units.unit_density, eni)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        presi = p_cgs / units.unit_pressure
        ponrho = presi / rho
    out = {"ponrho": ponrho, "pressure": presi, "sound_speed": cs_cgs / units.unit_velocity,
           "temperature": np.where(code == OK, eni, np.nan),
           "flags": {FLAG_T_RANGE: code == BAD_T, FLAG_RHO_RANGE: code == BAD_RHO, FLAG_NO_CELL: code == NO_CELL}}
    return out
