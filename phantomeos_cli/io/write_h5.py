"""Writing recomputed EOS columns: HDF5 (``DUMP.eos.h5``), chunk by chunk, atomically, never over an input.

Layout: root datasets ``density``, ``pressure``, ``sound_speed``, ``temperature`` (and ``gamma``,
``mu``, extra model outputs, solver ``iterations``/``converged`` where present), float64, one value
per gas/boundary particle in dump order, plus ``index`` (1-based position in the dump).  Each
dataset has attrs ``units`` (text) and ``unit_cgs`` (factor to cgs).  Root attrs: ``ieos``,
``eos_name``, ``dump``, ``parameters`` (JSON: value and source of each), ``phantom_eos_version``,
``units_system``, ``udist``/``umass``/``utime``, ``time``, ``flags`` (JSON counts), ``warnings``
(JSON list), ``provenance`` (JSON: what the file was made from, see :mod:`phantomeos_cli.batch`).
docs/output.md describes every one.

Datasets are chunked and grow as chunks of the dump arrive (:class:`H5Writer`), so writing needs
memory for one chunk only, whatever the dump's size.
"""
from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from .. import __version__
from ..errors import OutputError
from ..quantities import QUANTITY_DIMENSIONS
from ..units import Units, dataset_units
from .atomic import atomic_output, check_free_space

#: dimensions of known extra outputs (anything else is written as dimensionless)
EXTRA_DIMENSIONS = {"kappa_bar": "opacity", "kappa_part": "opacity"}

#: file name suffix of the output per format (``--format``)
SUFFIXES = {"h5": ".eos.h5", "phantom": ".eos"}

#: HDF5 chunk of the output datasets (rows): 1 MiB of float64
H5_CHUNK_ROWS = 1 << 17


def output_name(dump_path: Path, suffix: str = ".eos.h5") -> str:
    """``disc_00100`` -> ``disc_00100.eos.h5``; an ``.h5`` twin gives the same name (not ``.h5.eos.h5``)."""
    name = Path(dump_path).name
    for ext in (".h5", ".hdf5"):
        if name.endswith(ext):
            name = name[: -len(ext)]
            break
    return name + suffix


def output_path_for(dump_path: Path, out: Path | None, many: bool, suffix: str = ".eos.h5") -> Path:
    """DUMP.eos.h5 (or DUMP + suffix) beside the dump; or OUT (a file for one dump, a folder for
    several, or when it exists as a folder or ends with a path separator)."""
    name = output_name(dump_path, suffix)
    if out is None:
        return Path(dump_path).with_name(name)
    text = str(out)
    out = Path(out)
    if out.is_dir() or many or text.endswith(os.sep) or text.endswith("/"):
        return out / name
    return out


def _columns(result, density, units: Units, system: str) -> dict:
    """{name: (array, dimension)} of one chunk (or a whole result), in ``system`` units."""
    cols = {"density": (density, "density")}
    for q, arr in result.items():
        cols[q] = (arr, QUANTITY_DIMENSIONS[q])
    n = np.shape(density)[0]
    for name, arr in result.extra.items():
        arr = np.asarray(arr)
        if arr.shape == (n,):
            cols[name] = (arr, EXTRA_DIMENSIONS.get(name, "dimensionless"))
    out = {}
    for name, (arr, dim) in cols.items():
        arr = np.asarray(arr, dtype=np.float64)
        if system == "cgs" and dim not in ("temperature", "dimensionless", "opacity"):
            arr = arr * units.cgs_factor(dim)
        out[name] = (arr, dim)
    return out


def columns_for_output(dr, system: str = "code") -> dict:
    """{name: (array, dimension)} for everything a DumpResult carries, in ``system`` units."""
    return _columns(dr.result, dr.density, dr.dump.units, system)


class H5Writer:
    """An HDF5 output written chunk by chunk: ``with H5Writer(path, dump, ...) as w: w.write(...)``.

    The file appears at ``path`` only when the block ends without an error (a temporary file in
    the same folder is renamed onto it); on any error, Ctrl-C included, the temporary file is
    removed.  ``inputs`` are files the output may never replace (the dump, the .in)."""

    def __init__(self, path, dump, *, system: str = "code", inputs=(), expected_rows: int | None = None,
                 n_columns: int = 6):
        self.path = Path(path)
        self.dump = dump
        self.system = system
        self.units = dump.units
        self.inputs = [p for p in inputs if p is not None]
        self.expected = expected_rows
        self.n_columns = n_columns
        self.rows = 0
        self._atomic = None
        self._file = None
        self._ds: dict = {}

    def __enter__(self) -> H5Writer:
        import h5py

        if self.expected is not None:
            check_free_space(self.path, self.expected * 8 * (self.n_columns + 2))
        self._atomic = atomic_output(self.path, self.inputs)
        tmp = self._atomic.__enter__()
        try:
            self._file = h5py.File(tmp, "w")
        except BaseException:
            self._atomic.__exit__(*_exc_info())
            raise
        return self

    def _dataset(self, name: str, dtype, units_text: str, factor: float):
        ds = self._ds.get(name)
        if ds is None:
            ds = self._file.create_dataset(name, shape=(0,), maxshape=(None,), dtype=dtype,
                                           chunks=(H5_CHUNK_ROWS,))
            ds.attrs["units"] = units_text
            ds.attrs["unit_cgs"] = factor
            self._ds[name] = ds
        return ds

    def _append(self, name: str, arr, dtype, units_text: str, factor: float) -> None:
        ds = self._dataset(name, dtype, units_text, factor)
        a = ds.shape[0]
        ds.resize((a + arr.shape[0],))
        if arr.shape[0]:
            ds[a:] = arr

    def write(self, result, density, index) -> None:
        """Append the rows of one chunk: an EOSResult, its densities and 1-based dump positions."""
        try:
            for name, (arr, dim) in _columns(result, density, self.units, self.system).items():
                text, factor = dataset_units(dim, self.units, self.system)
                self._append(name, arr, np.float64, text, factor)
            self._append("index", np.asarray(index, dtype=np.int64), np.int64,
                         "1-based position of the particle in the dump", 1.0)
            if result.iterations is not None:
                self._append("iterations", np.asarray(result.iterations, dtype=np.int32), np.int32,
                             "solver iterations (count)", 1.0)
            if result.converged is not None:
                self._append("converged", np.asarray(result.converged, dtype=bool), bool,
                             "dimensionless (true where the solver converged)", 1.0)
        except (OSError, RuntimeError, ValueError) as exc:
            raise OutputError(f"{self.path}: cannot write ({_short(exc)}); check the free space and the folder, "
                              f"or choose another -o") from None
        self.rows += int(np.shape(index)[0])

    def finish(self, attrs: dict) -> None:
        """Root attributes (written last, once every row is in)."""
        try:
            a = self._file.attrs
            for k, v in attrs.items():
                a[k] = v
            if not self._ds:  # no rows at all: still a valid file with the usual datasets
                for name in ("density", "index"):
                    self._dataset(name, np.int64 if name == "index" else np.float64, "", 1.0)
        except (OSError, RuntimeError, ValueError) as exc:
            raise OutputError(f"{self.path}: cannot write ({_short(exc)}); check the free space and the folder, "
                              f"or choose another -o") from None

    def __exit__(self, etype, exc, tb) -> bool:
        err = None
        try:
            self._file.close()
        except Exception as e:  # noqa: BLE001 - a failed flush (disk full) must not hide the first error
            err = e
        if etype is None and err is not None:
            try:
                raise OutputError(f"{self.path}: cannot write ({_short(err)}); check the free space and the folder, "
                                  f"or choose another -o") from None
            except OutputError:
                self._atomic.__exit__(*_exc_info())
                raise
        self._atomic.__exit__(etype, exc, tb)
        return False


def _exc_info():
    import sys

    return sys.exc_info()


def _short(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return f"{type(exc).__name__}: {text[0] if text else ''}".rstrip(": ")


def result_attrs(*, ieos: int, model, dump, infile_path, params, system: str, flags: dict, warnings: list,
                 extra: dict | None = None) -> dict:
    """The root attributes of an output file."""
    units = dump.units
    a = {"ieos": int(ieos), "eos_name": model.name, "dump": dump.path.name, "dump_format": dump.format,
         "infile": str(infile_path) if infile_path else "", "parameters": params.to_json(),
         "phantom_eos_version": __version__, "units_system": system, "udist": units.udist, "umass": units.umass,
         "utime": units.utime, "time": float(dump.header.get("time", np.nan)), "flags": json.dumps(flags),
         "warnings": json.dumps(warnings)}
    a.update(extra or {})
    return a


def write_h5(dr, out_path, *, system: str = "code") -> Path:
    """Write a DumpResult to ``out_path`` atomically (temporary file in the same folder, then rename)."""
    out_path = Path(out_path)
    with H5Writer(out_path, dr.dump, system=system, inputs=[dr.dump.path, getattr(dr, "infile_path", None)],
                  expected_rows=int(np.shape(dr.density)[0]), n_columns=len(dr.result) + 1) as w:
        w.write(dr.result, dr.density, dr.index)
        w.finish(result_attrs(ieos=dr.ieos, model=dr.model, dump=dr.dump, infile_path=dr.infile_path,
                              params=dr.params, system=system, flags=dr.result.flags, warnings=dr.warnings,
                              extra=getattr(dr, "attrs", {})))
    return out_path
