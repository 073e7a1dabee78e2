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
sound speed reaches the stdin read, is bit-identical too.  The whole of eos_shen_nl3 has a numpy
reference and a compiled numba loop (:mod:`._shen_numba`, used for >= NUMBA_MIN particles), held
bit-identical by the tests.

Deviation on purpose: Phantom only reads 328 x 109 x 53 tables.  A file with fewer records (a small
synthetic test table) is accepted here with its dimensions inferred from the axis values; the
Y_p-boundary test that Phantom hard-codes as 53-1 becomes ny-1 (identical for Phantom's table).
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import tables
from ...errors import MissingInputError
from ..common import compiled_backend
from ..registry import EOSState, register

# -- Phantom's grid and constants (eos_shen.f90) -----------------------------------------------
NR, NT, NY = 328, 109, 53
FILENAME = "eos_binary_table.dat"
SUBDIR = "shen"
YP = 0.05  # eos.f90 case 16 passes yin = 0.05

MEVTOK = 1.1604 * 1.0e10
AMU = 1.660538921 * 1.0e-24
FMTOCM = 1.0e-13
MEVTOERG = 1.60217733 * 1.0e-6
FM3 = FMTOCM * FMTOCM * FMTOCM  # gfortran folds fmtocm**3 correctly rounded; this product is the same double
AMU_FM3 = AMU / FM3  # amu/(fmtocm**3): g/cm^3 per fm^-3
FM3_AMU = FM3 / AMU  # (fmtocm**3)/amu
MEV_FM3 = MEVTOERG / FM3  # Mevtoerg/(fmtocm**3)
# bounds of cubic_readeos
TUP, TLOW, YUP, YLOW, RUP, RLOW = 74.989, 0.0, 0.56, 0.0, 1.496, 0.00000001
# densities of the low-density extension (constant products, folded by the compiler)
R_EDGE1 = 1.000001 * 1.0e-8
R_EDGE2 = 1.000002 * 1.0e-8
R_IDEAL = 1.0001 * 1.0e-8
LOG_EDGE1_CGS = None  # set below (log10(1.000001e-8*(amu/fm^3)))
KB_SHEN = 1.38 * 1.0e-16  # ideal_eos's own kb and mh
MH_SHEN = 1.67 * 1.0e-24
C_LIGHT = 3.0e10


# -- log10 and 10**x as gfortran computes them (glibc libm) ------------------------------------------
# numpy's SIMD log10 differs from libm in the last bit for ~2% of inputs.  That would not matter,
# except that Phantom's low-density extension differentiates the table over dn/n = 1e-6, which turns
# one ulp into ~1e-9 relative in P.  numba's math.log10 / ** call libm, so they are used when numba
# is importable (numpy otherwise: the same function to within one ulp).
_LIBM = None


def _libm():
    global _LIBM
    if _LIBM is None:
        try:
            import math

            import numba

            @numba.vectorize(["float64(float64)"], nopython=True)
            def _l10(x):
                return math.log10(x)

            @numba.vectorize(["float64(float64)"], nopython=True)
            def _p10(x):
                return 10.0 ** x

            _LIBM = (_l10, _p10)
        except Exception:  # pragma: no cover - numba absent
            _LIBM = (np.log10, lambda x: np.power(10.0, x))
    return _LIBM


def log10(x):
    """libm log10 (gfortran's log10) for arrays."""
    with np.errstate(divide="ignore", invalid="ignore"):
        return _libm()[0](np.asarray(x, dtype=float))


def pow10(x):
    """libm pow(10, x) (gfortran's 10**x with a real exponent) for arrays."""
    with np.errstate(over="ignore", invalid="ignore"):
        return _libm()[1](np.asarray(x, dtype=float))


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


def read_shen_table(path) -> dict:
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


def load_shen(path) -> ShenTable:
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


def find_table(tables_dir=None) -> Path:
    """The eos_binary_table.dat to use; TableNotFoundError (one line) otherwise."""
    d = tables.find_tables(16, [FILENAME], SUBDIR, tables_dir=tables_dir,
                           extra_dirs=[os.environ.get("PHANTOM_DIR"), os.getcwd()])
    return d / FILENAME


# ------------------------------------------------------------------------------------------------
# interpolation (cubic_interpolator, Cint, linear_interpolator_one_d)
# ------------------------------------------------------------------------------------------------
def cint(v0, v1, v2, v3, u):
    """Phantom's Cint (Catmull-Rom), its operation order kept."""
    a = ((-v0 + 3.0 * v1) - 3.0 * v2) + v3
    b = ((2.0 * v0 - 5.0 * v1) + 4.0 * v2) - v3
    return (0.5 * ((a * u + b) * u + (-v0 + v2))) * u + v1


def lin(v0, v1, u):
    """Phantom's linear_interpolator_one_d."""
    return (1.0 - u) * v0 + u * v1


OK, BAD_T, BAD_RHO, NO_CELL = 0, 1, 3, 4


def _interp(tab: ShenTable, V: np.ndarray, i0, k0, grho, gtem, gye, force_general=False):
    """cubic_interpolator for cells (i0, k0) (0-based) at the fixed Y_p cell of the table."""
    nt, nr = tab.nt, tab.nr
    flat = V.reshape(-1)
    rbnd = (k0 == 0) | (k0 == nr - 2)
    tbnd = (i0 == 0) | (i0 == nt - 2)
    kk = [np.clip(k0 + d, 0, nr - 1) for d in (-1, 0, 1, 2)]
    ii = [np.clip(i0 + d, 0, nt - 1) for d in (-1, 0, 1, 2)]
    if tab.collapsed and not force_general:
        slots = [1]
    else:
        slots = [1, 2] if tab.ybnd else [0, 1, 2, 3]
    tvals = {}
    for s in slots:
        r = []
        for i in ii:
            base = (s * nt + i) * nr
            v = [flat[base + k] for k in kk]
            r.append(np.where(rbnd, lin(v[1], v[2], grho), cint(v[0], v[1], v[2], v[3], grho)))
        tvals[s] = np.where(tbnd, lin(r[1], r[2], gtem), cint(r[0], r[1], r[2], r[3], gtem))
    if len(slots) == 1:
        return tvals[1]
    if tab.ybnd:
        return lin(tvals[1], tvals[2], gye)
    return cint(tvals[0], tvals[1], tvals[2], tvals[3], gye)


def lookup(tab: ShenTable, tin, rin, fields=("p",), force_general=False):
    """cubic_readeos at (T [MeV], Y_p = 0.05, n_B [fm^-3]) for arrays.

    Returns ({field: array}, code) with code OK, BAD_T, BAD_RHO or NO_CELL per point (values NaN
    where code != OK).  ``fields`` from p, f, s, e (e = F + T S)."""
    tin = np.asarray(tin, dtype=float)
    rin = np.broadcast_to(np.asarray(rin, dtype=float), tin.shape)
    code = np.full(tin.shape, OK, dtype=np.int8)
    bad_t = (tin >= TUP) | (tin < TLOW)
    code[bad_t] = BAD_T
    # Y_p = 0.05 always passes Phantom's proton-fraction check
    bad_r = ~bad_t & ((rin >= RUP) | (rin < RLOW))
    code[bad_r] = BAD_RHO
    i0 = np.searchsorted(tab.t_axis, tin, side="right") - 1
    k0 = np.searchsorted(tab.d_axis, rin, side="right") - 1
    no_cell = (i0 < 0) | (i0 > tab.nt - 2) | (k0 < 0) | (k0 > tab.nr - 2) | (tab.j0 < 0)
    code[(code == OK) & no_cell] = NO_CELL
    good = code == OK
    out = {f: np.full(tin.shape, np.nan) for f in fields}
    if not np.any(good):
        return out, code
    t, r = tin[good], rin[good]
    i0, k0 = i0[good], k0[good]
    nr, nt = tab.nr, tab.nt
    c0 = (1 * nt + i0) * nr + k0  # cell (kff, iff, jff)
    D2 = tab.D2.reshape(-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        grho = (log10(r) - D2[c0]) / (D2[c0 + 1] - D2[c0])
        Tf, T2 = tab.T.reshape(-1), tab.T2.reshape(-1)
        first = i0 == 0
        gtem = np.where(first, (t - Tf[c0]) / (Tf[c0 + nr] - Tf[c0]),
                        (log10(t) - T2[c0]) / (T2[c0 + nr] - T2[c0]))
    gye = tab.gye.reshape(-1)[i0 * nr + k0]
    need = set(fields)
    vals = {}
    for name, arr in (("p", tab.P), ("f", tab.F), ("s", tab.S)):
        if name in need or ("e" in need and name in "fs"):
            vals[name] = _interp(tab, arr, i0, k0, grho, gtem, gye, force_general)
    if "e" in need:
        vals["e"] = vals["f"] + t * vals["s"]
    for f in fields:
        out[f][good] = vals[f]
    return out, code


# ------------------------------------------------------------------------------------------------
# eos_shen_NL3 and its helpers
# ------------------------------------------------------------------------------------------------
class _Codes:
    """Worst lookup code per particle (any failure poisons the particle)."""

    def __init__(self, n):
        self.code = np.zeros(n, dtype=np.int8)

    def add(self, sel, code):
        idx = np.flatnonzero(sel) if sel.dtype == bool else sel
        cur = self.code[idx]
        self.code[idx] = np.where(cur == OK, code, cur)


def _ideal_eos(tab, rin, tin, force_general=False):
    """ideal_eos: ideal gas with the mu that matches the table at n_B = 1.0001e-8 fm^-3."""
    res, code = lookup(tab, tin, np.full(tin.shape, R_IDEAL), ("p",), force_general)
    pre = res["p"]
    mu = (((R_IDEAL * AMU_FM3) * KB_SHEN) * (tin * MEVTOK)) / (((pre * MEVTOERG) / FM3) * MH_SHEN)
    rin_tmp = rin * AMU_FM3
    tin_tmp = tin * MEVTOK
    pre_tmp = ((rin_tmp * KB_SHEN) * tin_tmp) / (mu * MH_SHEN)
    return pre_tmp / MEV_FM3, code


def _sound_speed_clas(tab, rin, tin, force_general=False):
    rin_r1 = rin * 1.0001
    a, ca = lookup(tab, tin, rin, ("p",), force_general)
    b, cb = lookup(tab, tin, rin_r1, ("p",), force_general)
    pa = (a["p"] * MEVTOERG) / FM3
    pb = (b["p"] * MEVTOERG) / FM3
    par = (pa - pb) / (rin * AMU_FM3 - rin_r1 * AMU_FM3)
    return np.sqrt(np.abs(par)), np.maximum(ca, cb)


def _sound_speed_rel(tab, rin, tin, force_general=False):
    rin_r1 = rin * 1.0001
    a, ca = lookup(tab, tin, rin, ("p", "e"), force_general)
    b, cb = lookup(tab, tin, rin_r1, ("p", "e"), force_general)
    pa = (a["p"] * MEVTOERG) / FM3
    pb = (b["p"] * MEVTOERG) / FM3
    ea = (a["e"] * MEVTOERG) / AMU
    eb = (b["e"] * MEVTOERG) / AMU
    c2 = C_LIGHT * C_LIGHT
    e = (rin * AMU_FM3) * (c2 + ea)
    e_r1 = (rin_r1 * AMU_FM3) * (c2 + eb)
    par = (pa - pb) / (e - e_r1)
    return np.sqrt(np.abs(c2 * par)), np.maximum(ca, cb)


# below this many particles "auto" uses the numpy reference (no compile/cache load for a handful)
NUMBA_MIN = 256


def _numba_module(kernel: str):
    """The compiled module for kernel 'numba'/'auto' (None: the numpy reference)."""
    return compiled_backend(kernel, "shen.kernels")


def eos_shen_nl3(tab: ShenTable, rho_cgs, temp_K, force_general=False, kernel: str = "auto"):
    """eos_shen_NL3(rin_cgs, tin_cgs, 0.05): (P [dyn/cm^2], cs [cm/s], code) for arrays.

    ``kernel``: 'numpy' (the readable reference below), 'numba' (compiled per-particle loop,
    bit-identical, :mod:`._shen_numba`) or 'auto' (numba when importable and at least NUMBA_MIN
    particles).  ``force_general`` (the full Y_p interpolation even where it collapses) is numpy-only."""
    nbk = None if force_general else _numba_module(kernel)
    rho_cgs = np.asarray(rho_cgs, dtype=float)
    if nbk is not None and rho_cgs.ndim == 1 and (kernel == "numba" or rho_cgs.shape[0] >= NUMBA_MIN):
        t = np.broadcast_to(np.asarray(temp_K, dtype=float), rho_cgs.shape)
        return nbk.eos_shen_nl3(tab, rho_cgs, t)
    return eos_shen_nl3_numpy(tab, rho_cgs, temp_K, force_general)


def eos_shen_nl3_numpy(tab: ShenTable, rho_cgs, temp_K, force_general=False):
    """The numpy reference of :func:`eos_shen_nl3`."""
    rho_cgs = np.asarray(rho_cgs, dtype=float)
    temp_K = np.asarray(temp_K, dtype=float)
    n = rho_cgs.shape[0]
    codes = _Codes(n)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        rin = rho_cgs / AMU_FM3
        tin = temp_K / MEVTOK
        p = np.zeros(n)
        inside = rin > 1.0e-8
        if np.any(inside):
            res, c = lookup(tab, tin[inside], rin[inside], ("p",), force_general)
            p[inside] = res["p"]
            codes.add(inside, c)
        low = rin <= 1.0e-8  # NaN is neither: p stays 0 (and the sound speed fails)
        if np.any(low):
            il = np.flatnonzero(low)
            rl, tl = rin[il], tin[il]
            logr = log10(rl * AMU_FM3)
            tp = (log10(tl) + 2.373) / 0.331 + 2
            c1 = (logr < tp) & (LOG_EDGE1_CGS < tp)
            c2 = ~c1 & (logr < tp)
            c3 = ~c1 & ~c2
            if np.any(c1):
                t1 = tl[c1]
                a, ca = lookup(tab, t1, np.full(t1.shape, R_EDGE1), ("p",), force_general)
                b, cb = lookup(tab, t1, np.full(t1.shape, R_EDGE2), ("p",), force_general)
                dp = (a["p"] - b["p"]) / (R_EDGE1 - R_EDGE2)
                p[il[c1]] = a["p"] + (rl[c1] - R_EDGE1) * dp
                codes.add(il[c1], np.maximum(ca, cb))
            if np.any(c2):
                t2, tp2 = tl[c2], tp[c2]
                x = pow10(tp2)
                pa, ca = _ideal_eos(tab, x * FM3_AMU, t2, force_general)
                pb, _ = _ideal_eos(tab, (x * FM3_AMU) * 1.000001, t2, force_general)  # same lookup
                dp = (pb - pa) / ((x * 1.000001) - x) * 0.9
                p[il[c2]] = pa - (x - rl[c2] * AMU_FM3) * dp
                codes.add(il[c2], ca)
            if np.any(c3):
                pc, cc = _ideal_eos(tab, rl[c3], tl[c3], force_general)
                p[il[c3]] = pc
                codes.add(il[c3], cc)
        # sound_speed_comb (its turning point has no +2)
        cs = np.full(n, np.nan)
        tp0 = (log10(tin) + 2.373) / 0.331
        rel = rin > 1.0e-1
        clas = ~rel & (log10(rin * AMU_FM3) > tp0)
        clas_tp = ~rel & ~clas
        if np.any(rel):
            cs[rel], c = _sound_speed_rel(tab, rin[rel], tin[rel], force_general)
            codes.add(rel, c)
        if np.any(clas):
            cs[clas], c = _sound_speed_clas(tab, rin[clas], tin[clas], force_general)
            codes.add(clas, c)
        if np.any(clas_tp):
            r_tp = pow10(tp0[clas_tp]) * FM3_AMU
            cs[clas_tp], c = _sound_speed_clas(tab, r_tp, tin[clas_tp], force_general)
            codes.add(clas_tp, c)
        p_cgs = (p * MEVTOERG) / FM3
    bad = codes.code != OK
    p_cgs[bad] = np.nan
    cs[bad] = np.nan
    return p_cgs, cs, codes.code


LOG_EDGE1_CGS = __import__("math").log10(R_EDGE1 * AMU_FM3)  # libm, as gfortran


def get_table(tables_dir=None) -> ShenTable:
    return tables.cached(find_table(tables_dir), load_shen)


@register(16, "Shen (2012) NL3 nuclear EOS (neutron stars; table; u slot holds T [K])",
          optional=("u", "tables"), yields=("pressure", "sound_speed", "temperature"), tolerance=1e-12)
def shen_nl3(state: EOSState, p) -> dict:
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
