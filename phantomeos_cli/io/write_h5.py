"""Writing recomputed EOS columns: HDF5 (``DUMP.eos.h5``), chunk by chunk, atomically, never over an input.

Layout: root datasets ``density``, ``pressure``, ``sound_speed``, ``temperature`` (and ``gamma``,
``mu``, extra model outputs, solver ``iterations``/``converged`` where present), float64, one value
per gas/boundary particle in dump order, plus ``index`` (1-based position in the dump).  Each
dataset has attrs ``units`` (text) and ``unit_cgs`` (factor to cgs).  Root attrs: ``ieos``,
``eos_name``, ``dump``, ``parameters`` (JSON: value and source of each), ``phantom_eos_version``,
``units_system``, ``udist``/``umass``/``utime``, ``time``, ``flags`` (JSON counts), ``warnings``
(JSON list), ``provenance`` (JSON: what the file was made from, see :mod:`phantomeos_cli.batch`).
``iorig`` (the dump's own particle ids) where the dump has them.  Beside that, SWIFT's layout
(groups ``Header``, ``Units``, ``PartType0`` of hard links to the root datasets under SWIFT's
names, and SWIFT's unit attributes on every dataset), so swiftsimio loads the file as it is.
docs/output.md describes every one.  An output made from another input (a native dump's .h5 twin
gives the same name) is never replaced (:func:`check_same_input`).

Datasets are chunked and grow as chunks of the dump arrive (:class:`H5Writer`), so writing needs
memory for one chunk only, whatever the dump's size.
"""
from __future__ import annotations

import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from ..errors import OutputError
from ..units import dataset_units
from .atomic import atomic_output, check_free_space, raise_if_stopped, reserve_space
from .guarded_file import GuardedFile
from .output_layout import (  # noqa: F401 - the output's names and layout, importable from here
    H5_CHUNK_ROWS,
    SUFFIXES,
    _columns,
    columns_for_output,
    extra_dimensions,
    h5_output_bytes,
    output_name,
    output_path_for,
    result_attrs,
)
from .swift_layout import swift_attrs, write_swift_groups
from .text import safe_text

if TYPE_CHECKING:
    import h5py

    # DumpResult and EOSResult live in modules that import this one (phantomeos_cli.pipeline; .api through
    # .unitful): named in full from the package root, so that not even this type-checking-only import
    # closes a cycle (tests/test_layout.py)
    import phantomeos_cli


def check_same_input(out_path: str | os.PathLike, dump_path: str | os.PathLike) -> None:
    """Refuse to replace an output made from another input: ``disc_00002`` and its twin
    ``disc_00002.h5`` both give ``disc_00002.eos.h5``, and the one written second used to replace the
    other silently.  An output's root attribute ``dump`` names the file it was made from."""
    path = Path(out_path)
    try:
        if not path.is_file() or path.stat().st_size < 8:
            return
        with open(path, "rb") as fh:
            if fh.read(8) != b"\x89HDF\r\n\x1a\n":
                return
        import h5py

        with h5py.File(path, "r") as f:
            made_from = f.attrs.get("dump")
    except Exception:  # noqa: BLE001 - unreadable: not one of our outputs (atomic_output judges the rest)
        return
    if isinstance(made_from, bytes):
        made_from = made_from.decode(errors="replace")
    name = Path(dump_path).name
    if isinstance(made_from, str) and made_from and made_from != name:
        raise OutputError(f"{path}: holds the results of {made_from}, not of {name}; refusing to replace it "
                          f"(a native dump and its .h5 twin give the same name): write elsewhere with -o, or "
                          f"remove {path.name} first")


def put_rows(ds: h5py.Dataset, a: int, arr: ArrayLike, chunk_rows: int) -> None:
    """``ds[a:a + len(arr)] = arr`` for a 1-D dataset chunked by ``chunk_rows``: the whole chunks of it handed
    to libhdf5 as they are (direct chunk writes, no selection or conversion: the datasets are unfiltered and
    ``arr`` has their own dtype), the partial chunks at either end through the ordinary write.  The bytes in
    the file are the same; the ordinary write of a chunk costs about half as much again as its own bytes."""
    arr = np.asarray(arr)
    cr = chunk_rows
    first = -(-a // cr) * cr  # the first chunk boundary at or after a
    m = arr.shape[0]
    if arr.dtype != ds.dtype or arr.dtype.kind not in "fi" or not arr.dtype.isnative or first - a >= m:
        ds[a:a + m] = arr
        return
    if first > a:
        ds[a:first] = arr[:first - a]
    arr = np.ascontiguousarray(arr)
    i = first - a
    while i + cr <= m:
        ds.id.write_direct_chunk((a + i,), arr[i:i + cr])
        i += cr
    if i < m:
        ds[a + i:a + m] = arr[i:]


class H5Writer:
    """An HDF5 output written chunk by chunk: ``with H5Writer(path, dump, ...) as w: w.write(...)``.

    The file appears at ``path`` only when the block ends without an error (a temporary file in
    the same folder is renamed onto it); on any error, Ctrl-C included, the temporary file is
    removed.  ``inputs`` are files the output may never replace (the dump, the .in).  The space
    the file needs is checked and reserved before anything is written (where the file system
    tells and allows), and libhdf5 writes through :class:`GuardedFile`, so a disk that fills up
    anyway gives one line, not a segfault."""

    def __init__(self, path, dump, *, system: str = "code", inputs=(), expected_rows: int | None = None,
                 n_columns: int = 6):
        self.target = path  # as given: a trailing '/' (a folder) is refused, not dropped
        self.path = Path(path)
        self.dump = dump
        self.system = system
        self.units = dump.units
        self.inputs = [p for p in inputs if p is not None]
        self.expected = expected_rows
        self.n_columns = n_columns
        # chunks no larger than the dump: a 3000-row dump's datasets take 24 kB each, not 1 MiB
        self.chunk_rows = H5_CHUNK_ROWS if not expected_rows else max(1, min(H5_CHUNK_ROWS, int(expected_rows)))
        self.rows = 0
        self._atomic = None
        self._guard = None
        self._file = None
        self._ds: dict = {}
        self._swift: dict = {}  # dataset name -> in the file's unit system (linked into PartType0)
        self.iorig = bool(getattr(dump, "has", None) and dump.has("iorig"))

    def __enter__(self) -> H5Writer:
        import h5py

        need = h5_output_bytes(self.expected, self.n_columns, self.chunk_rows) if self.expected is not None else 0
        if self.expected is not None:
            check_free_space(self.path, need)
        if getattr(self.dump, "path", None) is not None:
            check_same_input(self.path, self.dump.path)
        self._atomic = atomic_output(self.target, self.inputs)
        tmp = self._atomic.__enter__()
        try:
            self._guard = GuardedFile(tmp)
            # no chunk cache: every write goes straight to the file (a chunk as large as the cache, 1 MiB,
            # was copied into it first, about a sixth of the write; benchmarks/bench_scale.py)
            self._file = h5py.File(self._guard, "w", rdcc_nbytes=0)
            reserve_space(self._guard.fd, need, self.path)
            self._check()
        except BaseException:
            self._abandon()
            self._atomic.__exit__(*_exc_info())
            raise
        return self

    def _check(self) -> None:
        """After each call into libhdf5: raise what the file object held back (a signal's
        exception, then a failed write as one OutputError line); and a stop signal whose
        exception was swallowed elsewhere."""
        g = self._guard
        if g is not None and g.pending is not None:
            exc, g.pending = g.pending, None
            raise exc
        if g is not None and g.failed is not None:
            raise OutputError(f"{self.path}: cannot write ({_oserror_text(g.failed)}); free some space or choose "
                              f"another -o")
        raise_if_stopped()

    def _dataset(self, name: str, dtype, units_text: str, factor: float, dimension: str | None = None):
        ds = self._ds.get(name)
        if ds is None:
            ds = self._file.create_dataset(name, shape=(0,), maxshape=(None,), dtype=dtype,
                                           chunks=(self.chunk_rows,))
            ds.attrs["units"] = units_text
            ds.attrs["unit_cgs"] = factor
            # SWIFT's unit attributes, where the values are in the file's unit system (Units group)
            # (opacities are cm^2/g whatever --units says: in a code-units file they are not in its system)
            in_system = dimension is not None and (self.system == "cgs" or dimension != "opacity")
            sw = swift_attrs(dimension, factor, f"{name} ({units_text})") if in_system else {}
            for k, v in sw.items():
                ds.attrs[k] = v
            if sw:
                self._swift[name] = True
            self._ds[name] = ds
        return ds

    def _append(self, name: str, arr, dtype, units_text: str, factor: float, dimension: str | None = None) -> None:
        ds = self._dataset(name, dtype, units_text, factor, dimension)
        a = ds.shape[0]
        ds.resize((a + arr.shape[0],))
        if arr.shape[0]:
            put_rows(ds, a, arr, self.chunk_rows)
        self._check()

    def write(self, result: phantomeos_cli.api.EOSResult, density: ArrayLike, index: ArrayLike) -> None:
        """Append the rows of one chunk: an EOSResult, its densities and 1-based dump positions."""
        try:
            for name, (arr, dim) in _columns(result, density, self.units, self.system).items():
                text, factor = dataset_units(dim, self.units, self.system)
                self._append(name, arr, np.float64, text, factor, dim)
            self._append("index", np.asarray(index, dtype=np.int64), np.int64,
                         "1-based position of the particle in the dump", 1.0, "dimensionless")
            if self.iorig:
                self._append("iorig", self._iorig(index), np.int64,
                             "the dump's own particle id (iorig; Phantom keeps it across dumps)", 1.0, "dimensionless")
            if result.iterations is not None:
                self._append("iterations", np.asarray(result.iterations, dtype=np.int32), np.int32,
                             "solver iterations (count)", 1.0, "dimensionless")
            if result.converged is not None:
                self._append("converged", np.asarray(result.converged, dtype=bool), bool,
                             "dimensionless (true where the solver converged)", 1.0)
        except (OSError, RuntimeError, ValueError) as exc:
            if isinstance(exc, OutputError):
                raise
            raise OutputError(f"{self.path}: cannot write ({_short(exc)}); check the free space and the folder, "
                              f"or choose another -o") from None
        self.rows += int(np.shape(index)[0])

    def _iorig(self, index) -> np.ndarray:
        """The dump's iorig at the 1-based positions ``index`` (one column read for this chunk's rows)."""
        rows = np.asarray(index, dtype=np.int64) - 1
        if rows.size == 0:
            return np.empty(0, dtype=np.int64)
        a, b = int(rows.min()), int(rows.max()) + 1
        c = next(self.dump.chunks(["iorig"], b - a, a, b))
        return np.asarray(c.columns["iorig"], dtype=np.int64)[rows - a]

    def finish(self, attrs: dict) -> None:
        """Root attributes (written last, once every row is in)."""
        try:
            a = self._file.attrs
            for k, v in attrs.items():
                a[k] = safe_text(v) if isinstance(v, str) else v  # a non-UTF-8 byte of a name: an escape
            if not self._ds:  # no rows at all: still a valid file with the usual datasets
                for name, dim in (("density", "density"), ("index", "dimensionless")):
                    self._dataset(name, np.int64 if name == "index" else np.float64, "", 1.0, dim)
            write_swift_groups(self._file, attrs, rows=self.rows, system=self.system, units=self.units,
                               linked={name: self._ds[name] for name in self._swift}, datasets=self._ds)
            self._check()
        except (OSError, RuntimeError, ValueError) as exc:
            if isinstance(exc, OutputError):
                raise
            raise OutputError(f"{self.path}: cannot write ({_short(exc)}); check the free space and the folder, "
                              f"or choose another -o") from None

    def _abandon(self) -> None:
        """Close libhdf5's file and ours without raising (an error is already on its way)."""
        self._ds.clear()
        if self._file is not None:
            try:
                self._file.close()
            except BaseException:  # noqa: BLE001 - a failed flush must not hide the first error
                pass
            self._file = None
        if self._guard is not None:
            self._guard.pending = None
            self._guard.close()

    def __exit__(self, etype, exc, tb) -> bool:
        if etype is not None:
            self._abandon()
            self._atomic.__exit__(etype, exc, tb)
            return False
        try:
            self._ds.clear()
            try:
                self._file.close()
            except Exception as e:  # noqa: BLE001 - libhdf5's close; the guard holds the real cause if any
                if self._guard.failed is None:
                    raise OutputError(f"{self.path}: cannot write ({_short(e)}); check the free space and the "
                                      f"folder, or choose another -o") from None
            self._file = None
            self._guard.finish()
            self._check()
            self._guard.close()
            self._check()
        except BaseException:
            self._abandon()
            self._atomic.__exit__(*_exc_info())
            raise
        self._atomic.__exit__(None, None, None)
        return False


def _oserror_text(exc: OSError) -> str:
    return exc.strerror or str(exc) or type(exc).__name__


def _exc_info():
    import sys

    return sys.exc_info()


def _short(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0] if text else ''}".rstrip(": ")


def write_h5(dr: phantomeos_cli.pipeline.DumpResult, out_path: str | os.PathLike | None, *,
             system: str = "code") -> Path:
    """Write a DumpResult to ``out_path`` atomically (temporary file in the same folder, then rename);
    a folder, or a path ending in '/', gets DUMP.eos.h5 inside it."""
    out_path = output_path_for(dr.dump.path, out_path, False)
    with H5Writer(out_path, dr.dump, system=system, inputs=[dr.dump.path, getattr(dr, "infile_path", None)],
                  expected_rows=int(np.shape(dr.density)[0]), n_columns=len(dr.result) + 1) as w:
        w.write(dr.result, dr.density, dr.index)
        w.finish(result_attrs(ieos=dr.ieos, model=dr.model, dump=dr.dump, infile_path=dr.infile_path,
                              params=dr.params, system=system, flags=dr.result.flags, warnings=dr.warnings,
                              extra=getattr(dr, "attrs", {})))
    return out_path
