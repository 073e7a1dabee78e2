"""The dump's density and masses, in one place: which rows are gas, each row's particle mass
(``massoftype(itype)``) and rho = m (hfact/|h|)^3 as Phantom's ``rhoh`` forms it, times the gas
fraction in one-fluid dust dumps.  The plan, ``info``, the plots and ``--select rho`` read them here;
the ``from_h`` kernels form the same rho in their compiled pass (bit for bit, tested)."""
from __future__ import annotations

import re

import numpy as np

from .errors import DumpReadError, MissingInputError
from .io.dump import IBOUNDARY, IGAS, Dump


def check_types(dump: Dump, itype: np.ndarray | None) -> None:
    """One-line errors for particle types the header has no (positive) mass for, checked with a
    count per type (cheap: no per-particle mass array is formed)."""
    _, mot = check_density_header(dump)
    if itype is None or itype.size == 0:
        bad = [] if mot[0] > 0 else [1]
        if bad and itype is None:
            raise DumpReadError(f"{dump.path}: header massoftype is 0 for particle type(s) 1, so rho = m (hfact/h)^3 "
                                f"would be 0; the header is corrupt or incomplete (re-copy or re-convert the dump)")
        return
    lo, hi = int(itype.min()), int(itype.max())
    if lo < 1 or hi > mot.size:
        raise DumpReadError(f"{dump.path}: header massoftype has {mot.size} types but the particles have types "
                            f"{', '.join(str(int(t)) for t in np.unique(itype))}; the dump is corrupt")
    present = np.flatnonzero(np.bincount(np.asarray(itype, dtype=np.int64), minlength=hi + 1)[1:]) + 1
    massless = [int(t) for t in present if mot[t - 1] <= 0]
    if massless:
        raise DumpReadError(f"{dump.path}: header massoftype is 0 for particle type(s) "
                            f"{', '.join(map(str, massless))}, so rho = m (hfact/h)^3 would be 0; "
                            f"the header is corrupt or incomplete (re-copy or re-convert the dump)")


def gas_rows(itype: np.ndarray | None, h: np.ndarray) -> np.ndarray:
    """Rows Phantom's EOS handles: itype 1 or 3 (isgas in get_partinfo) and not h <= 0 (Phantom's
    accreted/dead particles).  h = NaN or inf is kept (and flagged by the plan): Phantom drops only
    h <= 0, and a dump with NaN h is a damaged dump that must not look smaller than it is."""
    keep = ~(h <= 0)
    if itype is not None:
        it = np.asarray(itype)
        keep &= (it == IGAS) | (it == IBOUNDARY)
    return keep


def gas_mask(dump: Dump) -> np.ndarray:
    """:func:`gas_rows` over the dump's whole-array view (``dump.index`` order)."""
    return gas_rows(dump.columns["itype"] if "itype" in dump.columns else None, np.asarray(dump.column("h")))


def check_density_header(dump: Dump) -> tuple[float, np.ndarray]:
    """(hfact, massoftype) from the header; a one-line error where rho cannot be formed."""
    if "hfact" not in dump.header:
        raise DumpReadError(f"{dump.path}: header has no 'hfact'; cannot compute density from h "
                            f"(is this a complete Phantom dump?)")
    mot = dump.massoftype()
    if mot.size == 0:
        raise DumpReadError(f"{dump.path}: header has no massoftype (Phantom's read_dump stops: 'ERROR reading "
                            f"massoftype'); cannot compute density from h; give a complete Phantom dump")
    return float(dump.header["hfact"]), mot


def particle_mass(dump: Dump, itype: np.ndarray | None, n: int) -> np.ndarray:
    """massoftype(itype) per row; one-line errors for types the header has no (positive) mass for."""
    _, mot = check_density_header(dump)
    if itype is None:
        it = np.ones(n, dtype=np.int64)
    else:
        it = np.asarray(itype, dtype=np.int64)
    if it.size and (it.min() < 1 or it.max() > mot.size):
        raise DumpReadError(f"{dump.path}: header massoftype has {mot.size} types but the particles have types "
                            f"{', '.join(str(int(t)) for t in np.unique(it))}; the dump is corrupt")
    pmass = mot[it - 1]
    massless = np.unique(it[pmass <= 0])
    if massless.size:
        raise DumpReadError(f"{dump.path}: header massoftype is 0 for particle type(s) "
                            f"{', '.join(str(int(t)) for t in massless)}, so rho = m (hfact/h)^3 would be 0; "
                            f"the header is corrupt or incomplete (re-copy or re-convert the dump)")
    return pmass


def rho_from_h(pmass: np.ndarray, hfact: float, h: np.ndarray) -> np.ndarray:
    """rho = m (hfact/|h|)^3 (part.F90: rhoh), from the stored float32 h in float64; the cube is
    x*x*x as gfortran evaluates ``**3``."""
    x = hfact / np.abs(np.asarray(h, dtype=np.float64))
    return pmass * (x * x * x)


def row_masses(massoftype: np.ndarray, itype: np.ndarray | None) -> np.ndarray | float:
    """massoftype(itype) of each row (one float when every row is type 1: ``itype`` None), unchecked
    (:func:`check_types` checks the types first)."""
    return massoftype[np.asarray(itype, dtype=np.int64) - 1] if itype is not None else massoftype[0]


def gas_density(pmass: np.ndarray | float, hfact: float, h: np.ndarray, dust: np.ndarray | None = None) -> np.ndarray:
    """:func:`rho_from_h` times the gas fraction ``1 - dust`` (``dust``: the summed small-grain dustfrac
    of one-fluid dust dumps, cons2prim's gasfrac; None: no dust)."""
    rho = rho_from_h(pmass, hfact, h)
    return rho if dust is None else rho * (1.0 - dust)


def density_from_h(dump: Dump, mask: np.ndarray) -> np.ndarray:
    """rho of the rows ``mask`` selects in the whole-array view; the gas density rho (1 - sum of
    the small grains' dustfrac) in one-fluid dust dumps (cons2prim's gasfrac)."""
    hfact, _ = check_density_header(dump)
    itype = dump.columns["itype"][mask] if "itype" in dump.columns else None
    pmass = particle_mass(dump, itype, int(np.count_nonzero(mask)))
    h = np.asarray(dump.column("h"))[mask]
    total = None
    cols = small_grain_dustfrac_columns(dump) if dump.is_one_fluid_dust() else []
    if cols:
        total = np.zeros(h.shape[0])
        for c in cols:
            total = total + np.asarray(dump.column(c), dtype=np.float64)[mask]
    return gas_density(pmass, hfact, h, total)


_DUSTFRAC_NAME = re.compile(r"^dustfrac(?:_?(\d+))?$")


def small_grain_dustfrac_columns(dump: Dump) -> list[str]:
    """The dustfrac columns cons2prim sums, in species order: ``sum(dustfrac(1:ndustsmall))``.

    Phantom writes one 'dustfrac' array per dust species (small grains first, then large ones);
    the readers name them dustfrac, dustfrac_2, ... (native) or dustfrac1, dustfrac2, ... (HDF5).
    Only the first ``ndustsmall`` (header) enter the gas fraction; without that key all are used."""
    found = []
    for c in dump.dustfrac_columns():
        m = _DUSTFRAC_NAME.match(c)
        if m:
            found.append((int(m.group(1)) if m.group(1) else 1, c))
    cols = [c for _, c in sorted(found)]
    nsmall = dump.header.get("ndustsmall")
    if nsmall is not None:
        nsmall = max(int(nsmall), 0)
        if len(cols) < nsmall:
            # phantom2hdf5 writes each particle array under its tag; the ndustsmall arrays all have
            # the tag 'dustfrac', so the HDF5 twin keeps only the first of them (the others fail
            # with 'name already exists').  The gas fraction cannot be formed: refuse, do not guess.
            hint = (" (phantom2hdf5 keeps only the first of the repeated 'dustfrac' arrays); "
                    "recompute from the native dump instead" if dump.format == "hdf5" else "")
            raise MissingInputError(
                f"{dump.path}: one-fluid dust with ndustsmall = {nsmall} needs {nsmall} dustfrac arrays "
                f"but the file has {len(cols)}{hint}")
        cols = cols[:nsmall]
    return cols
