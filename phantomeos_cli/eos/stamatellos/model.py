"""Stamatellos/Lombardi tabulated EOS with opacities: ieos 24 (eos_stamatellos.f90, eos.f90 case 24).

Table: ``EOS_file`` (the .in option written by cooling_radapprox; module variable ``eos_file``,
default ``eos_lom.dat``, a character(len=25) so longer names are cut to 25 characters as Phantom
does), searched in Phantom's data/eos/lombardi.  ASCII: blank lines, lines containing ``::`` and
lines starting with ``#`` are skipped until the line ``nx ny``; then nx*ny rows (density index
outer, temperature index inner) of rho [g/cm^3], T [K], u [erg/g], mu, kappa_bar, kappa_part
[cm^2/g], read list-directed (values may wrap over lines; anything after the sixth value of a row
is ignored).

Lookup (getopac_opdep), everything in cgs: a binary search (Phantom's search_table: bisection
with an equality shortcut; the index is always in 1..n-1, so points off the table are *linearly
extrapolated* from the edge cell) for rho in the first-temperature column, then for u in the u
column of row irho and, separately, of row irho+1; T, mu, kappa_bar, kappa_part are linear in u on
each of the two rows (Phantom's slope/intercept form m*u + c) and then linear in rho (not log rho).
Then P = kb_on_mh rho T / mu (kB/m_H, not Rg), gamma = 1 + P/(rho u), cs = sqrt(gamma P/rho).

Hard cases: u < 0 is fatal in Phantom (NaN + flag; -0.0 passes).  Off-table points are extrapolated
as in Phantom, values kept, and counted with Phantom's own warnings: rho above / below the table, or
(only when rho is in range) u outside [u(1,1), u(1,ny)] -- the u range of the *lowest-density row*,
which is what Phantom checks.  A further flag counts u outside the bracketing rows' own u range
(extrapolated too; Phantom does not warn).  u = +0 gives gamma = +inf and cs = +inf, u = -0 gamma = -inf and
cs = NaN, exactly as compiled
Phantom does (values kept, counted under a flag of their own).
Phantom's equationofstate does not hand mu back through mu_local for ieos 24; the mu returned here
is the interpolated table mu that enters P.  Opacities are extra outputs ``kappa_bar``,
``kappa_part`` (cm^2/g).

Checked against Phantom's own eos_stamatellos.f90 compiled with gfortran (Phantom's flags) on tables
from :mod:`phantomeos_cli.testing.lombardi_tables` (including wrapped rows, ``D`` exponents and
``::`` lines), in range, off the table on every side, at table nodes (the search's equality
shortcut), u = +-0, NaN and inf: P, cs, T, mu and both opacities bit-identical, and the warnings
on the same particles.  One path: the lookups run in the numba kernels of :mod:`.kernels`, for any
number of particles; their numpy re-statement is the tests' oracle (tests/oracles/stamatellos.py),
held bit-identical to them.
"""
from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import ArrayLike

from ... import constants
from ...errors import MissingInputError
from ...params import Params
from .. import tables
from ..registry import EOSState, ParamSpec, register
from . import kernels

SUBDIR = "lombardi"
DEFAULT_FILE = "eos_lom.dat"
EOS_FILE = ParamSpec("eos_file", DEFAULT_FILE, "tabulated EOS/opacity file (Phantom's data/eos/lombardi)",
                     infile_key="EOS_file", kind=str)

FLAG_U_NEGATIVE = "u < 0 (Phantom stops: 'utherm < 0'); NaN"
FLAG_RHO_ABOVE = "rho above the table (Phantom warns 'rhoi above range of EOS table.' and extrapolates)"
FLAG_RHO_BELOW = "rho below the table (Phantom warns 'rhoi below range of EOS table.' and extrapolates)"
FLAG_U_OUT = ("u outside the table's u range at its lowest density (Phantom warns 'ui out of range' "
              "and extrapolates)")
FLAG_U_ROWS = "u outside the bracketing density rows' u range (extrapolated; Phantom does not warn)"
FLAG_U_ZERO = ("u = 0: gamma = 1 + P/(rho u) is infinite; cs = +inf for u = +0 and NaN for u = -0, as "
               "compiled Phantom gives (values kept)")


@dataclass
class LombardiTable:
    """optable(nx, ny, 6) as an (nx, ny, 6) array: rho, T, u, mu, kappa_bar, kappa_part."""

    nx: int
    ny: int
    data: np.ndarray

    @property
    def rho(self) -> np.ndarray:
        return self.data[:, 0, 0]


def _tokens(line: str) -> list:
    return line.replace(",", " ").split()


def _to_float(tok: str) -> float:
    return float(tok.replace("D", "e").replace("d", "e"))


def read_optab(path: str | os.PathLike) -> LombardiTable:
    """read_optab: parse the file as Phantom does; a one-line error where Phantom would misread it."""
    path = Path(path)
    lines = path.read_text(errors="replace").splitlines()
    nx = ny = None
    start = None
    for n, raw in enumerate(lines):
        junk = raw[:120].strip()  # read as (A120), then adjustl
        if not junk:
            continue
        if "::" in junk or junk.startswith("#"):
            continue
        toks = _tokens(junk)
        try:
            nx, ny = int(toks[0]), int(toks[1])
        except (IndexError, ValueError):
            raise MissingInputError(f"{path}: line {n + 1} {junk[:40]!r} should hold the table size 'nx ny' "
                                    f"(Phantom's read_optab would read garbage)") from None
        start = n + 1
        break
    if start is None:
        raise MissingInputError(f"{path}: no 'nx ny' line before the end of the file; not a Lombardi EOS table")
    if nx < 2 or ny < 2:
        raise MissingInputError(f"{path}: table size nx={nx}, ny={ny}; need at least 2 x 2 to interpolate")
    need = nx * ny
    body = [ln for ln in lines[start:] if ln.strip()]
    rows = body[:need]
    try:
        if len(rows) == need and all(len(_tokens(r)) == 6 for r in rows):  # the common layout, fast
            text = " ".join(rows).replace(",", " ").replace("D", "e").replace("d", "e")
            vals = np.array(text.split(), dtype=float)
        else:  # list-directed: a row may wrap; the rest of the line holding its 6th value is dropped
            out, it = [], iter(body)
            for _ in range(need):
                row = []
                while len(row) < 6:
                    row.extend(_tokens(next(it)))
                out.extend(_to_float(t) for t in row[:6])
            vals = np.array(out, dtype=float)
    except StopIteration:
        raise MissingInputError(f"{path}: unexpected end of data (header says {nx} x {ny} rows); Phantom stops "
                                f"reading with ierr=3 and runs on a partly filled table") from None
    except ValueError as exc:
        raise MissingInputError(f"{path}: non-numeric value in the data rows ({exc}); Phantom's read would "
                                f"fail silently") from None
    if vals.size < need * 6:
        raise MissingInputError(f"{path}: unexpected end of data (header says {nx} x {ny} rows); Phantom stops "
                                f"reading with ierr=3 and runs on a partly filled table")
    return LombardiTable(nx, ny, np.ascontiguousarray(vals[: need * 6].reshape(nx, ny, 6)))


def table_path(eos_file: str = DEFAULT_FILE, tables_dir: str | os.PathLike | None = None) -> Path:
    """Where Phantom's find_phantom_datafile would find ``eos_file`` (name cut to 25 characters)."""
    name = str(eos_file)[:25].strip()  # character(len=25) :: eos_file
    given = Path(name).expanduser()
    if given.parent != Path(".") and given.is_file():
        return given
    d = tables.find_tables(24, [given.name], SUBDIR, tables_dir=tables_dir,
                           extra_dirs=[os.environ.get("PHANTOM_DIR"), os.getcwd()])
    return d / given.name


def get_table(eos_file: str = DEFAULT_FILE, tables_dir: str | os.PathLike | None = None) -> LombardiTable:
    return tables.cached(table_path(eos_file, tables_dir), read_optab)


# ------------------------------------------------------------------------------------------------
# getopac_opdep and getintenerg_opdep: the kernels
# ------------------------------------------------------------------------------------------------
def getopac_opdep(tab: LombardiTable, u_cgs: ArrayLike, rho_cgs: ArrayLike) -> dict:
    """getopac_opdep for arrays (broadcast against each other): {'T', 'mu', 'kappa_bar', 'kappa_part',
    'flags'} (cgs), the lookup in the compiled kernel (:func:`.kernels.interpolate`)."""
    u, rho = np.broadcast_arrays(np.asarray(u_cgs, dtype=float), np.asarray(rho_cgs, dtype=float))
    shape = u.shape
    u, rho = u.reshape(-1), rho.reshape(-1)
    D = tab.data
    above = rho > D[tab.nx - 1, 0, 0]
    below = ~above & (rho < D[0, 0, 0])
    u_out = ~above & ~below & ((u > D[0, tab.ny - 1, 2]) | (u < D[0, 0, 2]))
    out = {}
    out["T"], out["mu"], out["kappa_bar"], out["kappa_part"], irho = kernels.interpolate(D, u, rho)
    U = D[:, :, 2]
    rows_lo = np.minimum(U[irho, 0], U[irho + 1, 0])
    rows_hi = np.maximum(U[irho, -1], U[irho + 1, -1])
    u_rows = ~above & ~below & ((u < rows_lo) | (u > rows_hi))
    out = {k: v.reshape(shape) for k, v in out.items()}
    out["flags"] = {k: v.reshape(shape) for k, v in
                    {FLAG_RHO_ABOVE: above, FLAG_RHO_BELOW: below, FLAG_U_OUT: u_out, FLAG_U_ROWS: u_rows}.items()}
    return out


def getintenerg_opdep(tab: LombardiTable, T: ArrayLike, rho_cgs: ArrayLike) -> np.ndarray:
    """getintenerg_opdep for arrays (broadcast): u [erg/g] from (T [K], rho), the inverse lookup Phantom
    uses in calc_temp_and_ene (search in T on rows irho and irho+1, linear in T, then linear in rho),
    in the compiled kernel (:func:`.kernels.intenerg`)."""
    T, rho = np.broadcast_arrays(np.asarray(T, dtype=float), np.asarray(rho_cgs, dtype=float))
    return kernels.intenerg(tab.data, T.reshape(-1), rho.reshape(-1)).reshape(T.shape)


@register(24, "Stamatellos/Lombardi tabulated EOS with opacities (table)", needs=("u",), optional=("tables",),
          yields=("pressure", "sound_speed", "temperature", "mu"), parameters=(EOS_FILE,), tolerance=1e-13,
          temperature_range=(2.7, 1e10), extra_outputs={"kappa_bar": "opacity", "kappa_part": "opacity"})
def stamatellos(state: EOSState, p: Params) -> dict:
    """eos.f90 case(24): T, mu, opacities from the (rho, u) table; P = kB rho T/(mu m_H)."""
    tab = get_table(p.eos_file, state.extra.get("tables"))
    units = state.units
    rho, eni = state.rho, state.u
    bad_u = eni < 0.0  # Phantom: fatal; -0.0 passes
    cgsrho = rho * units.unit_density
    cgsu = eni * units.unit_ergg
    res = getopac_opdep(tab, cgsu, cgsrho)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        T, mu = res["T"], res["mu"]
        cgspres = ((constants.kb_on_mh * cgsrho) * T) / mu
        presi = cgspres / units.unit_pressure
        ponrho = presi / rho
        gammai = 1.0 + presi / (eni * rho)
        cs = np.sqrt(gammai * ponrho)
    out = {"ponrho": ponrho, "pressure": presi, "sound_speed": cs, "temperature": T, "mu": mu,
           "kappa_bar": res["kappa_bar"], "kappa_part": res["kappa_part"]}
    for k in out:
        out[k] = np.where(bad_u, np.nan, out[k])
    flags = {FLAG_U_NEGATIVE: bad_u, FLAG_U_ZERO: eni == 0.0}
    flags.update({k: v & ~bad_u for k, v in res["flags"].items()})
    out["flags"] = flags
    return out
