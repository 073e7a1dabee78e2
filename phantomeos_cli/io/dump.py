"""The plain container every reader yields, :class:`Dump`, and the header checks they share.

A Dump knows nothing of equations of state: it holds arrays, the header, sinks, units and the
path.  The readers are :mod:`.native` (Fortran binary dumps, array by array on demand),
:mod:`.hdf5` (``phantom2hdf5`` files) and :mod:`.sarracen_reader` (sarracen's reader, the reference the
native one is tested against); :func:`phantomeos_cli.io.read.read_dump` picks one from the content.

Particles with h <= 0 (accreted or dead) are not returned (sarracen drops them too); ``index``
holds each returned particle's 1-based position in the dump, so rows can be matched to the file.
"""
from __future__ import annotations

import math
import os
import re
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..errors import DumpReadError
from ..units import Units

HDF5_MAGIC = b"\x89HDF\r\n\x1a\n"

IGAS = 1
IBOUNDARY = 3
IDUST = 7


class LazyColumns(Mapping):
    """name -> array, loaded on first access from a loader (so unneeded columns are never read)."""

    def __init__(self, loaders: Mapping[str, Callable[[], np.ndarray]]):
        self._loaders = dict(loaders)
        self._arrays: dict[str, np.ndarray] = {}

    def __getitem__(self, name: str) -> np.ndarray:
        if name not in self._arrays:
            if name not in self._loaders:
                raise KeyError(name)
            self._arrays[name] = self._loaders[name]()
        return self._arrays[name]

    def __iter__(self):
        return iter(self._loaders)

    def __len__(self) -> int:
        return len(self._loaders)

    def loaded(self) -> list[str]:
        return list(self._arrays)


class RowSource:
    """The particle rows of a file, readable in any contiguous range: the chunked path reads through
    this, so memory is bounded by the chunk, not by the dump.

    ``n_rows`` rows in file order (every particle, h <= 0 included); ``dtypes`` maps column names to
    their dtypes; :meth:`read` returns rows [start, stop) of a column in native byte order;
    :meth:`file_index` the 1-based positions in the file of rows [start, stop)."""

    n_rows: int = 0
    dtypes: dict

    def read(self, name: str, start: int, stop: int) -> np.ndarray:  # pragma: no cover - interface
        raise NotImplementedError

    def file_index(self, start: int, stop: int) -> np.ndarray:
        return np.arange(start + 1, stop + 1, dtype=np.int64)

    def names(self) -> list[str]:
        return list(self.dtypes)


class ArraySource(RowSource):
    """Rows held in memory (a sarracen DataFrame, arrays built by hand); ``index`` gives their
    1-based file positions (default 1..N)."""

    def __init__(self, columns: Mapping, index=None):
        self._columns = columns
        n = None
        self.dtypes = {}
        for k in columns:
            a = np.asarray(columns[k])
            self.dtypes[k] = a.dtype
            n = a.shape[0] if n is None else n
        self.n_rows = int(n if n is not None else (len(index) if index is not None else 0))
        self._index = None if index is None else np.asarray(index, dtype=np.int64)

    def read(self, name: str, start: int, stop: int) -> np.ndarray:
        return np.asarray(self._columns[name])[start:stop]

    def file_index(self, start: int, stop: int) -> np.ndarray:
        if self._index is None:
            return super().file_index(start, stop)
        return self._index[start:stop]


@dataclass
class Chunk:
    """Rows [start, stop) of a :class:`RowSource`: the columns asked for and their file positions."""

    start: int
    stop: int
    columns: dict
    index: np.ndarray

    @property
    def n(self) -> int:
        return self.stop - self.start


class Dump:
    """A Phantom dump: per-particle ``columns`` (code units), ``header``, ``sinks``, ``units``.

    ``columns`` maps names (x, y, z, h, u, itype, dustfrac, pressure, temperature, ...) to (N,)
    arrays of the active particles (h > 0, as sarracen returns them); ``index`` holds their 1-based
    positions in the file.  Both are read on first use.  ``source`` reads the file's rows (all of
    them, in file order) chunk by chunk: :meth:`chunks` is how large dumps are processed in bounded
    memory.  ``sinks`` maps sink column names (x, y, z, m, h, ...) to (nsink,) arrays;
    ``header['massoftype']`` is an array over types; ``warnings`` notes about the file itself (e.g.
    bytes after its last record).  Build one from arrays with ``Dump(path, format, header, units,
    columns=..., index=...)``.
    """

    def __init__(self, path, format: str, header: dict, units: Units, columns: Mapping | None = None,
                 index=None, sinks: dict | None = None, source: RowSource | None = None,
                 warnings: list | None = None, layout=None):
        self.path = Path(path)
        self.format = format
        self.header = header
        self.units = units
        self.sinks = dict(sinks or {})
        self.warnings = list(warnings or [])
        self.layout = layout  # the format's own map of the file (native: record offsets), if any
        if source is None:
            if columns is None:
                raise ValueError("Dump needs columns or a source")
            source = ArraySource(columns, index)
            if index is None:
                index = source.file_index(0, source.n_rows)
        self.source = source
        self._columns = columns
        self._index = None if index is None else np.asarray(index, dtype=np.int64)
        self._keep = None
        self._h_active = None

    # ---------------------------------------------------------------- whole-array view (h > 0)
    def _active(self):
        """Rows of the source with h > 0 (None: all of them), computed once."""
        if self._index is None:
            src = self.source
            if "h" in src.dtypes:
                h = src.read("h", 0, src.n_rows)
                active = h > 0
                self._keep = None if active.all() else np.flatnonzero(active)
                self._h_active = h if self._keep is None else h[self._keep]  # the 'h' column, read once
            idx = src.file_index(0, src.n_rows)
            self._index = idx if self._keep is None else idx[self._keep]
        return self._keep

    @property
    def index(self) -> np.ndarray:
        self._active()
        return self._index

    @property
    def columns(self) -> Mapping:
        if self._columns is None:
            keep = self._active()
            src = self.source

            def loader(name):
                def load():
                    if name == "h" and self._h_active is not None:
                        return self._h_active
                    arr = src.read(name, 0, src.n_rows)
                    return arr if keep is None else arr[keep]
                return load

            cols = LazyColumns({name: loader(name) for name in src.names()})
            cols._loaders.update(self._derived_loaders(cols))
            self._columns = cols
        return self._columns

    def _derived_loaders(self, cols: LazyColumns) -> dict:
        """sarracen's per-particle 'mass' column where it adds one: several particle types among the
        active ones (massoftype by type), or APR levels (massoftype(1) / 2^(level-1))."""
        mot = self.massoftype()
        if mot.size == 0 or "mass" in cols:
            return {}
        if "itype" in cols:
            it = np.asarray(cols["itype"], dtype=np.int64)
            if np.unique(it).size > 1:
                return {"mass": lambda: mot[np.clip(it, 1, mot.size) - 1]}
            return {}
        if "apr_level" in cols:
            return {"mass": lambda: mot[0] / (np.float64(2) ** (np.asarray(cols["apr_level"], np.float64) - 1))}
        return {}

    @property
    def n(self) -> int:
        return int(self.index.shape[0])

    @property
    def n_rows(self) -> int:
        """Particles in the file, h <= 0 included."""
        return int(self.source.n_rows)

    # ---------------------------------------------------------------- chunked view (file rows)
    def chunks(self, names: Iterable[str], chunk: int, start: int = 0, stop: int | None = None) -> Iterator[Chunk]:
        """Rows [start, stop) of the file (every particle, in file order) in chunks of ``chunk``
        rows, with the columns ``names`` that the file has (others are left out)."""
        src = self.source
        stop = src.n_rows if stop is None else min(int(stop), src.n_rows)
        chunk = max(int(chunk), 1)
        names = [n for n in dict.fromkeys(names) if n in src.dtypes]
        for a in range(int(start), stop, chunk):
            b = min(a + chunk, stop)
            yield Chunk(a, b, {n: src.read(n, a, b) for n in names}, src.file_index(a, b))

    def has(self, name: str) -> bool:
        """Does the file have column ``name``?  (Asks the source: nothing per particle is read.)"""
        return name in self.source.dtypes or (self._columns is not None and name in self._columns)

    def column(self, name: str) -> np.ndarray:
        try:
            return self.columns[name]
        except KeyError:
            raise DumpReadError(f"{self.path}: the dump has no '{name}' column") from None

    def itype(self) -> np.ndarray:
        """Particle types (1 = gas) ; a single-type dump has no itype array: all gas."""
        if "itype" in self.columns:
            return np.asarray(self.columns["itype"], dtype=np.int64)
        return np.full(self.n, IGAS, dtype=np.int64)

    def xyz(self) -> np.ndarray:
        return np.column_stack([np.asarray(self.column(c), dtype=np.float64) for c in ("x", "y", "z")])

    @property
    def nsink(self) -> int:
        return int(len(self.sinks.get("x", ())))

    def sink_array(self) -> np.ndarray:
        """(nsink, 4): x, y, z, m in code units."""
        if not self.nsink:
            return np.zeros((0, 4))
        missing = [c for c in ("x", "y", "z", "m") if c not in self.sinks]
        if missing:
            raise DumpReadError(f"{self.path}: the sink block has no {', '.join(missing)} array "
                                f"(it has {', '.join(self.sinks) or 'none'}); the dump is corrupt or not Phantom's")
        return np.column_stack([np.asarray(self.sinks[c], dtype=np.float64) for c in ("x", "y", "z", "m")])

    @property
    def file_identifier(self) -> str:
        return str(self.header.get("file_identifier", ""))

    def is_small_dump(self) -> bool:
        """Phantom's small dumps ('S' as the identifier's first character, 'F' for full dumps) hold
        only positions, h (all reals as float32), itype, dustfrac and sinks: never u."""
        return self.file_identifier.startswith("S")

    def is_one_fluid_dust(self) -> bool:
        """Phantom writes '(hydro+1dust)' in one-fluid dust dumps; only then does the gas EOS use
        rho_gas = rho (1 - sum dustfrac).  Two-fluid dumps also carry dustfrac, which is not used.
        Files without an identifier (phantom2hdf5's current layout) are one-fluid when the header's
        ``ndustsmall`` > 0: Phantom writes '+1dust' exactly when small (one-fluid) grains are used."""
        if self.file_identifier.strip():
            return "1dust" in self.file_identifier
        try:
            return int(self.header.get("ndustsmall", 0)) > 0
        except (TypeError, ValueError):
            return False

    def dustfrac_columns(self) -> list[str]:
        names = self.source.names() if self._columns is None else list(self.columns)
        return sorted(c for c in names if c.startswith("dustfrac"))

    def massoftype(self) -> np.ndarray:
        return np.asarray(self.header.get("massoftype", []), dtype=np.float64)

    def with_columns(self, **columns) -> Dump:
        """An in-memory copy with some columns of the active rows replaced or added (each an (N,)
        array in the order of ``index``); the file is not touched."""
        merged = {k: np.asarray(self.column(k)) for k in self.columns}
        merged.update({k: np.asarray(v) for k, v in columns.items()})
        return Dump(self.path, self.format, self.header, self.units, columns=merged, index=self.index,
                    sinks=self.sinks, warnings=self.warnings)

    def __repr__(self) -> str:
        return f"Dump({str(self.path)!r}, format={self.format!r}, n_rows={self.n_rows}, nsink={self.nsink})"


def canonical_header(params: Mapping) -> dict:
    """sarracen's params -> a plain header dict; massoftype/npartoftype gathered into arrays."""
    header = {}
    for k, v in params.items():
        if k in ("def_int_dtype", "def_real_dtype"):
            continue
        header[k] = v.item() if isinstance(v, np.generic) else v
    # Phantom writes massoftype(1:ntypes) once per type: a corrupt ntypes (2**31-1 made a list of 2e9
    # entries) is bounded by the massoftype values the header really holds
    nmass = sum(1 for k in header if k == "massoftype" or re.fullmatch(r"massoftype_\d+", k))
    try:
        ntypes = int(header.get("ntypes", 8))
    except (TypeError, ValueError, OverflowError):
        ntypes = 8
    ntypes = min(max(ntypes, 1), max(nmass, 8))
    # no massoftype at all stays empty (Phantom's read_dump stops there; density_from_h says so)
    header["massoftype"] = np.array(
        [float(header.get("massoftype" if i == 1 else f"massoftype_{i}", 0.0)) for i in range(1, ntypes + 1)]
        if nmass else [], dtype=np.float64)
    header["npartoftype"] = np.array(
        [int(header.get("npartoftype" if i == 1 else f"npartoftype_{i}", 0)) for i in range(1, ntypes + 1)])
    return header


#: header values that must be positive finite numbers when present (Phantom divides by them)
POSITIVE_HEADER_KEYS = ("hfact", "udist", "umass", "utime")


def check_header(path: str | os.PathLike, header: Mapping) -> None:
    """A one-line :class:`DumpReadError` for header values no EOS evaluation can use: units or hfact
    that are not positive finite numbers (they divide: zero gave a ZeroDivisionError), a massoftype
    that is not finite and >= 0, an ieos that is not an integer.  Missing keys are left to the
    pipeline (it knows which are needed and what Phantom assumes)."""
    fix = "the header is corrupt; re-copy or re-convert the dump"
    for key in POSITIVE_HEADER_KEYS:
        if key not in header:
            continue
        v = header[key]
        try:
            x = float(v)
        except (TypeError, ValueError):
            raise DumpReadError(f"{path}: header {key} = {v!r} is not a number; {fix}") from None
        if not (math.isfinite(x) and x > 0):
            raise DumpReadError(f"{path}: header {key} = {x!r} is not a positive finite number; {fix}")
    units = Units.from_header(header)  # derived factors: udist = 5e-324 is positive but udist^3 is 0
    try:
        derived = (units.unit_density, units.unit_pressure, units.unit_velocity, units.unit_ergg,
                   units.temperature_coef)
    except (ZeroDivisionError, OverflowError):
        derived = (float("nan"),)
    if not all(math.isfinite(x) and x > 0 for x in derived):
        raise DumpReadError(f"{path}: header units udist={units.udist!r}, umass={units.umass!r}, utime={units.utime!r} "
                            f"give no finite density/pressure/velocity unit; {fix}")
    if "massoftype" in header:
        try:
            mot = np.asarray(header["massoftype"], dtype=np.float64)
        except (TypeError, ValueError):
            raise DumpReadError(f"{path}: header massoftype = {header['massoftype']!r} is not numeric; {fix}") from None
        if mot.ndim > 1 or not np.all(np.isfinite(mot)) or np.any(mot < 0):
            raise DumpReadError(f"{path}: header massoftype = {mot.tolist()} is not a list of finite masses >= 0; "
                                f"{fix}")
    if "ieos" in header:
        v = header["ieos"]
        try:
            x = float(v)
            ok = math.isfinite(x) and x == int(x)
        except (TypeError, ValueError):
            ok = False
        if not ok:
            raise DumpReadError(f"{path}: header ieos = {v!r} is not an integer; {fix}, or give --set ieos=N")


