"""MESA tabulated EOS: Phantom's ieos 10 (eos_mesa.f90, eos_mesa_microphysics.f90).

What Phantom does, and what this module reproduces:

* **Files.** init_eos_mesa(X_in, Z_in) reads 15 tables ``output_DE_z{Z}x{X}.bindata`` (Z = 0.00,
  0.02, 0.04; X = 0.00, 0.20, ..., 0.80; names written with Fortran's F4.2) from
  ``data/eos/mesa``.  Format: see :mod:`phantomeos_cli.testing.mesa_tables` (gfortran
  unformatted, 4-byte record markers, int32 ``ne, nv, nvar2``, float64 ``logV(nv)``,
  ``logE(ne)``, then nv x ne records of nvar2 float64, V outer / E inner).  Phantom also opens
  ``opacs.bindata`` at init; opacities play no part in P, T, cs, so we do not require it
  (a deliberate deviation).  The grid axes are those of the *last* file Phantom reads
  (z0.04x0.80): each read overwrites them.
* **Composition.** One table is built once, at init, as the bilinear combination (in the stored
  log values) of four files: Z pair (0.00, 0.02) if Z <= 0.02 else (0.02, 0.04); X pair the first
  with X(j) > X, else the last pair (0.60, 0.80) -- both extrapolate linearly outside the grid.
  Per-particle X/Z are ignored by Phantom's case(10) (use_var_comp is an init error); we accept
  per-particle arrays only if they are constant.
  *Quirk:* for X < 0.2 Phantom tests ``mesa_eos_data_exists(i, 0)``, an out-of-bounds read whose
  row ``i`` is the Z loop's leftover index (2 if Z <= 0.02, else 3).  With gfortran and glibc
  malloc that word is the low (non-zero) or the high (zero) half of the heap chunk's size field,
  so for Z > 0.02 and X < 0.2 Phantom switches to the (0.20, 0.40) pair and extrapolates down in
  X.  We reproduce that (``DATA_EXISTS_QUIRK``; checked against Phantom's routines compiled with
  gfortran on glibc).
* **Lookup** (getvalue_mesa), in cgs: loge = log10(u), logv = 20 + log10(rho) - 0.7 loge; cell
  indices ne = 1 + int((loge - logE(1))/dE), likewise nv, clamped to [1, n-1].  Strictly inside
  (1 < ne < n_e-1 and 1 < nv < n_v-1) a two-stage cubic (Catmull-Rom-type: slopes by centred
  differences, first along E for 4 V rows, then along V); otherwise bilinear in the cell, which
  *linearly extrapolates* off the table, and Phantom warns 'extrapolating off tables' (ierr=1) --
  also for points inside the table's outermost cells.  Columns 2-4 (logP, logPgas, logT) are
  exponentiated, column 11 (Gamma1) is not.
* **Outputs** (eos.f90 case(10)): P = 10^logP / unit_pressure, P/rho, cs = sqrt(Gamma1 P/rho),
  T = 10^logT, gamma = Gamma1, mu = 1/(Pgas/(rho Rg T)) with Rg = 8.31446261815324e7.

One path: the lookup runs in the numba kernel of :mod:`.kernels` (~4.8 M particles/s, bit-identical
to Phantom built with gfortran on our synthetic tables).  A numpy re-statement, within an ulp of the
kernel (tested), is the tests' oracle: tests/oracles/mesa.py.

Decided behaviours: the 'extrapolating off tables' warning is counted in two disjoint flags
(beyond the table's range / in its outermost cells), values are Phantom's extrapolated ones.
u <= 0 or rho <= 0 (log10 undefined; Phantom silently gets NaN/garbage) -> NaN and a flag.
X < 0, Z < 0 or X + Z > 1 makes Phantom's init fail -> ParameterError.  A negative
Gamma1*P/rho from extrapolation gives cs = NaN (as Phantom's sqrt), flagged.
"""
from __future__ import annotations

import os
import threading
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ...errors import MissingInputError, ParameterError
from ...params import Params
from .. import tables
from ..common import X_H, Z_METAL, sqrt_nowarn
from ..registry import EOSState, register
from . import kernels

#: Phantom's composition grid (get_eos_constants_mesa: repeated addition of dz, dh)
MESA_Z = (0.0, 0.02, 0.04)
MESA_X = (0.0, 0.2, 0.4, 0.6000000000000001, 0.8)
PREFIX = "output_DE_"
SUBDIR = "mesa"
#: reproduce the out-of-bounds mesa_eos_data_exists(i,0) read as gfortran+glibc builds do
DATA_EXISTS_QUIRK = True
#: gas constant get_1overmu_mesa uses (a local parameter there)
RG_MESA = 8.31446261815324e7
#: 0-based table columns we need: logP, logPgas, logT, Gamma1
COLUMNS = (1, 2, 3, 10)
#: 0-based column of log10(S/(k_B N_A)), Phantom's ivout 9 (eos::entropy's ientropy 3), read only for -q entropy
ENTROPY_COLUMN = 8

FLAG_BAD_INPUT = "u <= 0 or rho <= 0 (log10 undefined in Phantom's table lookup); set to NaN"
FLAG_BEYOND = ("beyond the table's (logE, logV) range: linearly extrapolated, as Phantom does "
               "(Phantom warns 'extrapolating off tables')")
FLAG_EDGE = ("in the table's outermost cells: bilinear instead of cubic, as Phantom does "
             "(Phantom warns 'extrapolating off tables' here too)")
FLAG_CS_NAN = "Gamma1*P/rho < 0 from extrapolation: sound speed NaN (sqrt of a negative, as in Phantom)"


def table_filenames() -> list:
    """The 15 files Phantom opens, in its order (Z outer, X inner)."""
    return [f"{PREFIX}z{z:4.2f}x{x:4.2f}.bindata" for z in MESA_Z for x in MESA_X]


# ---------------------------------------------------------------------------------------------
# reading one file
# ---------------------------------------------------------------------------------------------
@dataclass
class MesaFile:
    """One ``output_DE_*.bindata`` file: the grid and the records (memory-mapped)."""

    path: Path
    ne: int
    nv: int
    nvar: int
    logV: np.ndarray
    logE: np.ndarray
    #: (nv, ne, nvar) view of the record payloads (V outer, E inner, as stored)
    data: np.ndarray


def _bad(path, why: str) -> MissingInputError:
    return MissingInputError(f"{path}: not a Phantom MESA EOS table ({why}); expected gfortran unformatted records "
                             f"ne,nv,nvar2 / logV / logE / nv*ne records of nvar2 reals")


def read_header(path: str | os.PathLike) -> tuple:
    """(endian, ne, nv, nvar2) from the first record, checking the file's size."""
    path = Path(path)
    with open(path, "rb") as fh:
        head = fh.read(20)
    if len(head) < 20:
        raise _bad(path, "file shorter than its first record")
    for endian in ("<", ">"):
        m1, ne, nv, nvar, m2 = np.frombuffer(head, dtype=endian + "i4")
        if m1 == 12 and m2 == 12:
            break
    else:
        raise _bad(path, "first record is not 3 integers with 4-byte record markers")
    ne, nv, nvar = int(ne), int(nv), int(nvar)
    if ne < 4 or nv < 4 or nvar < 11:
        raise _bad(path, f"ne={ne}, nv={nv}, nvar2={nvar}: need ne, nv >= 4 and nvar2 >= 11")
    expected = 20 + (8 + 8 * nv) + (8 + 8 * ne) + nv * ne * (8 + 8 * nvar)
    size = path.stat().st_size
    if size != expected:
        raise _bad(path, f"size {size} bytes, expected {expected} for ne={ne}, nv={nv}, nvar2={nvar}")
    return endian, ne, nv, nvar


def read_mesa_file(path: str | os.PathLike) -> MesaFile:
    """Parse one table; the nv x ne records are memory-mapped, markers checked."""
    path = Path(path)
    endian, ne, nv, nvar = read_header(path)
    i4, f8 = endian + "i4", endian + "f8"
    mm = np.memmap(path, dtype=np.uint8, mode="r")
    off = 20

    def axis(n):
        nonlocal off
        m1 = int(mm[off:off + 4].view(i4)[0])
        vals = np.array(mm[off + 4:off + 4 + 8 * n].view(f8), dtype=np.float64)
        m2 = int(mm[off + 4 + 8 * n:off + 8 + 8 * n].view(i4)[0])
        if m1 != 8 * n or m2 != 8 * n:
            raise _bad(path, f"record of {n} reals has markers {m1}, {m2}")
        off += 8 + 8 * n
        return vals

    logV = axis(nv)
    logE = axis(ne)
    rec_t = np.dtype([("m1", i4), ("v", f8, (nvar,)), ("m2", i4)])
    rec = np.memmap(path, dtype=rec_t, mode="r", offset=off, shape=(nv, ne))
    if np.any(rec["m1"] != 8 * nvar) or np.any(rec["m2"] != 8 * nvar):
        raise _bad(path, f"a data record's markers are not {8 * nvar}")
    return MesaFile(path, ne, nv, nvar, logV, logE, rec["v"])


def _load(path) -> MesaFile:
    return tables.cached(path, read_mesa_file)


# ---------------------------------------------------------------------------------------------
# composition: which four files, with which weights (read_eos_mesa)
# ---------------------------------------------------------------------------------------------
def composition_weights(X: float, Z: float, quirk: bool | None = None) -> tuple:
    """((iz1, iz2, dz), (ix1, ix2, dx)), 0-based indices into MESA_Z / MESA_X, as Phantom picks them.

    ``quirk``: reproduce the out-of-bounds read (default: the module's ``DATA_EXISTS_QUIRK``)."""
    if quirk is None:
        quirk = DATA_EXISTS_QUIRK
    nz, nh = len(MESA_Z), len(MESA_X)
    # Z: the first of z(2..nz-1) with z >= Z, else the last; i is the loop's leftover (1-based)
    nz2, i = nz, nz
    for k in range(2, nz):
        if MESA_Z[k - 1] >= Z:
            nz2, i = k, k
            break
    nz1 = nz2 - 1
    dz = (Z - MESA_Z[nz1 - 1]) / (MESA_Z[nz2 - 1] - MESA_Z[nz1 - 1])
    # X: the first j >= 2 with h(j) > X, or j = nh
    nx2 = nh
    for j in range(2, nh + 1):
        if MESA_X[j - 1] > X or j == nh:
            nx2 = j
            # data_exists(i, 0) read out of bounds: zero (the high half of glibc's chunk size) when
            # i = nz = 3, non-zero (the low half) when i = 2.  data_exists(i, nh-1) is always 1.
            if j == 2 and quirk and i == nz:
                nx2 = 3
            break
    nx1 = nx2 - 1
    dx = (X - MESA_X[nx1 - 1]) / (MESA_X[nx2 - 1] - MESA_X[nx1 - 1])
    return (nz1 - 1, nz2 - 1, dz), (nx1 - 1, nx2 - 1, dx)


@dataclass
class MesaTable:
    """The composition-interpolated table Phantom keeps as ``mesa_de_data``, our columns only."""

    logE: np.ndarray  # (ne,)
    logV: np.ndarray  # (nv,)
    data: np.ndarray  # (ne, nv, 4): logP, logPgas, logT, Gamma1 (E index first, as Phantom)
    X: float
    Z: float
    files: tuple  # the four files combined


_combined: dict = {}
_combined_lock = threading.Lock()


def build_table(directory: str | os.PathLike, X: float, Z: float, columns: tuple = COLUMNS) -> MesaTable:
    """Phantom's init_eos_mesa(X, Z) for the tables in ``directory`` (cached per process); ``columns``
    (0-based) of the records kept (default :data:`COLUMNS`; ``(ENTROPY_COLUMN,)`` for the entropy)."""
    directory = Path(directory)
    names = table_filenames()
    paths = [directory / n for n in names]
    stats = tuple((str(p.resolve()), p.stat().st_size, p.stat().st_mtime_ns) for p in paths)
    key = (stats, float(X), float(Z), DATA_EXISTS_QUIRK, tuple(columns))
    with _combined_lock:
        if key in _combined:
            return _combined[key]
    # every file's header must agree with the first (Phantom allocates from the first one)
    dims = [read_header(p)[1:] for p in paths]
    for p, d in zip(paths, dims):
        if d != dims[0]:
            raise MissingInputError(f"{p}: table size ne,nv,nvar2={d} differs from {paths[0].name}'s {dims[0]}; "
                                    f"Phantom needs all MESA tables on one grid")
    (iz1, iz2, dz), (ix1, ix2, dx) = composition_weights(X, Z)
    nh = len(MESA_X)

    def cols(iz, ix):
        f = _load(paths[iz * nh + ix])
        # stored (nv, ne, nvar) -> (ne, nv, len(columns))
        return np.ascontiguousarray(np.asarray(f.data[:, :, list(columns)]).transpose(1, 0, 2))

    a11, a21, a12, a22 = cols(iz1, ix1), cols(iz2, ix1), cols(iz1, ix2), cols(iz2, ix2)
    # Phantom's expression and evaluation order, weights included even when zero
    data = ((1.0 - dx) * (1.0 - dz) * a11 + dz * (1.0 - dx) * a21) + dx * (1.0 - dz) * a12 + dx * dz * a22
    last = _load(paths[-1])  # each file read overwrites the axes: the last one's are used
    table = MesaTable(last.logE.copy(), last.logV.copy(), np.ascontiguousarray(data), float(X), float(Z),
                      tuple(paths[k] for k in (iz1 * nh + ix1, iz2 * nh + ix1, iz1 * nh + ix2, iz2 * nh + ix2)))
    with _combined_lock:
        if len(_combined) > 8:
            _combined.clear()
        _combined[key] = table
    return table


def find_table_dir(tables_dir: str | os.PathLike | None = None) -> Path:
    """The folder holding all 15 files; TableNotFoundError naming them otherwise.

    Phantom's own search (find_phantom_datafile) looks in $PHANTOM_DIR/data/eos/mesa, so that is
    searched after --tables and $PHANTOM_EOS_TABLES."""
    return tables.find_tables(10, table_filenames(), SUBDIR, tables_dir=tables_dir,
                              extra_dirs=[os.environ.get("PHANTOM_DIR")])


# ---------------------------------------------------------------------------------------------
# the lookup (getvalue_mesa, eos_cubic_spline_mesa, cubic_spline_mesa)
# ---------------------------------------------------------------------------------------------
def lookup(tab: MesaTable, rho_cgs: np.ndarray, u_cgs: np.ndarray) -> dict:
    """P, Pgas, T [cgs, K], Gamma1 and the lookup's diagnostics at (rho, u) in cgs, 1-D arrays:
    getvalue_mesa in the compiled kernel (:func:`.kernels.lookup_kernel`)."""
    rho_cgs = np.ascontiguousarray(rho_cgs, dtype=float)
    u_cgs = np.ascontiguousarray(u_cgs, dtype=float)
    n = rho_cgs.size
    vals = np.empty((n, len(COLUMNS)))
    interior = np.empty(n, dtype=bool)
    beyond = np.empty(n, dtype=bool)
    kernels.lookup_kernel(tab.data, tab.logE, tab.logV, rho_cgs, u_cgs, vals, interior, beyond)
    return {"P": vals[:, 0], "Pgas": vals[:, 1], "T": vals[:, 2], "Gamma1": vals[:, 3],
            "interior": interior, "beyond": beyond}


def entropy_cgs(directory: str | os.PathLike, X: float, Z: float, rho_cgs: np.ndarray, u_cgs: np.ndarray
                ) -> np.ndarray:
    """eos::entropy(rho, P, mu, 3, eint_in=u) [erg g^-1 K^-1]: getvalue_mesa(rho, u, 9) times k_B N_A in
    Phantom's order ((s kboltz) avogadro), the table's ivout 9 exponentiated as getvalue_mesa does."""
    from ...constants import avogadro, kboltz

    tab = build_table(directory, X, Z, (ENTROPY_COLUMN,))
    s = np.empty(rho_cgs.shape[0])
    kernels.lookup_column_kernel(np.ascontiguousarray(tab.data[:, :, 0]), tab.logE, tab.logV,
                                 np.ascontiguousarray(rho_cgs, dtype=float), np.ascontiguousarray(u_cgs, dtype=float),
                                 s)
    s = s * kboltz * avogadro
    s[~((rho_cgs > 0.0) & (u_cgs > 0.0))] = np.nan  # as the EOS's outputs (FLAG_BAD_INPUT)
    return s


def _scalar_composition(val, name: str) -> float:
    arr = np.asarray(val, dtype=float)
    if arr.ndim == 0:
        return float(arr)
    if arr.size and np.all(arr == arr.flat[0]):
        return float(arr.flat[0])
    raise ParameterError(f"ieos=10 (MESA) takes a single composition {name} (Phantom: 'variable composition not "
                         f"supported from MESA EoS'); got per-particle values from {np.nanmin(arr)} to "
                         f"{np.nanmax(arr)}")


def check_composition(X: float, Z: float) -> None:
    """init_eos_mesa's test: ierr=-1 (init_eos fails) if X + Z > 1, X < 0 or Z < 0."""
    if (X + Z > 1.0) or (X < 0.0) or (Z < 0.0):
        raise ParameterError(f"ieos=10: X={X}, Z={Z} is not a composition (need X >= 0, Z >= 0, X + Z <= 1); "
                             f"Phantom's init_eos_mesa fails with ierr=-1; set X and Z in the .in file or --set")


@register(10, "MESA tabulated EOS (gas + radiation + ionisation)", needs=("u", "tables"),
          yields=("pressure", "sound_speed", "temperature", "gamma", "mu"), parameters=(X_H, Z_METAL),
          temperature_range=(2.7, 1e10),
          # a one-off developer check against Phantom's own routines gave <= 6e-16 (not part of the repo)
          tolerance=1e-14)
def mesa_eos(state: EOSState, p: Params) -> dict:
    """eos.f90 case(10): P, T, Gamma1 from the MESA (rho, u) tables at composition (X, Z)."""
    X = _scalar_composition(p.X, "X")
    Z = _scalar_composition(p.Z, "Z")
    check_composition(X, Z)
    tab = build_table(find_table_dir(state.extra.get("tables")), X, Z)
    units = state.units
    rho = state.rho
    cgsrho = rho * units.unit_density
    cgsu = state.u * units.unit_ergg
    nonfinite = ~(np.isfinite(cgsrho) & np.isfinite(cgsu))  # NaN out; compute() counts these itself
    bad = ~((cgsrho > 0.0) & (cgsu > 0.0)) & ~nonfinite
    res = lookup(tab, cgsrho, cgsu)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        presi = res["P"] / units.unit_pressure
        ponrho = presi / rho
        gam1 = res["Gamma1"]
        cs = sqrt_nowarn(gam1 * ponrho)
        rmu = res["Pgas"] / ((cgsrho * RG_MESA) * res["T"])
        mu = 1.0 / rmu
    temp = res["T"]
    outs = [presi, ponrho, cs, temp, gam1, mu]
    for a in outs:
        a[bad | nonfinite] = np.nan
    good = ~bad & ~nonfinite
    beyond = res["beyond"] & good
    edge = ~res["interior"] & ~res["beyond"] & good
    ierr = np.where(good & ~res["interior"], 1, 0)
    return {"pressure": presi, "ponrho": ponrho, "sound_speed": cs, "temperature": temp, "gamma": gam1, "mu": mu,
            "mesa_ierr": ierr,
            "flags": {FLAG_BAD_INPUT: bad, FLAG_BEYOND: beyond, FLAG_EDGE: edge,
                      FLAG_CS_NAN: good & np.isnan(cs) & ~np.isnan(ponrho)}}
