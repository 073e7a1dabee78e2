"""Writing recomputed EOS columns: HDF5 (``DUMP.eos.h5``), atomically, never over an input.

Layout: root datasets ``density``, ``pressure``, ``sound_speed``, ``temperature`` (and ``gamma``,
``mu``, extra model outputs, solver ``iterations``/``converged`` where present), float64, one value
per gas/boundary particle in dump order, plus ``index`` (1-based position in the dump).  Each
dataset has attrs ``units`` (text) and ``unit_cgs`` (factor to cgs).  Root attrs: ``ieos``,
``eos_name``, ``dump``, ``parameters`` (JSON: value and source of each), ``phantom_eos_version``,
``units_system``, ``udist``/``umass``/``utime``, ``flags`` (JSON counts), ``warnings``.
"""
from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np

from .. import __version__
from ..quantities import QUANTITY_DIMENSIONS
from ..units import Units, dataset_units
from .atomic import atomic_output

#: dimensions of known extra outputs (anything else is written as dimensionless)
EXTRA_DIMENSIONS = {"kappa_bar": "opacity", "kappa_part": "opacity"}


#: file name suffix of the output per format (``--format``)
SUFFIXES = {"h5": ".eos.h5", "phantom": ".eos"}


def output_path_for(dump_path: Path, out: Path | None, many: bool, suffix: str = ".eos.h5") -> Path:
    """DUMP.eos.h5 (or DUMP + suffix) beside the dump; or OUT (a file for one dump, a directory for several)."""
    name = dump_path.name + suffix
    if out is None:
        return dump_path.with_name(name)
    out = Path(out)
    if out.is_dir() or many or str(out).endswith(os.sep):
        return out / name
    return out


def columns_for_output(dr, system: str = "code") -> dict:
    """{name: (array, dimension)} for everything a DumpResult carries, in ``system`` units."""
    units = dr.dump.units
    cols = {"density": (dr.density, "density")}
    for q, arr in dr.result.items():
        cols[q] = (arr, QUANTITY_DIMENSIONS[q])
    for name, arr in dr.result.extra.items():
        arr = np.asarray(arr)
        if arr.shape == dr.density.shape:
            cols[name] = (arr, EXTRA_DIMENSIONS.get(name, "dimensionless"))
    out = {}
    for name, (arr, dim) in cols.items():
        arr = np.asarray(arr, dtype=np.float64)
        if system == "cgs" and dim not in ("temperature", "dimensionless", "opacity"):
            arr = arr * units.cgs_factor(dim)
        out[name] = (arr, dim)
    return out


def write_h5(dr, out_path, *, system: str = "code") -> Path:
    """Write a DumpResult to ``out_path`` atomically (temporary file in the same folder, then rename)."""
    import h5py

    out_path = Path(out_path)
    units = dr.dump.units
    with atomic_output(out_path, [dr.dump.path, getattr(dr, "infile_path", None)]) as tmp:
        with h5py.File(tmp, "w") as f:
            for name, (arr, dim) in columns_for_output(dr, system).items():
                ds = f.create_dataset(name, data=arr)
                text, factor = dataset_units(dim, units, system)
                ds.attrs["units"] = text
                ds.attrs["unit_cgs"] = factor
            ds = f.create_dataset("index", data=np.asarray(dr.index, dtype=np.int64))
            ds.attrs["units"] = "1-based position of the particle in the dump"
            ds.attrs["unit_cgs"] = 1.0
            if dr.result.iterations is not None:
                ds = f.create_dataset("iterations", data=np.asarray(dr.result.iterations, dtype=np.int32))
                ds.attrs["units"] = "solver iterations (count)"
                ds.attrs["unit_cgs"] = 1.0
            if dr.result.converged is not None:
                ds = f.create_dataset("converged", data=np.asarray(dr.result.converged, dtype=bool))
                ds.attrs["units"] = "dimensionless (true where the solver converged)"
                ds.attrs["unit_cgs"] = 1.0
            a = f.attrs
            a["ieos"] = int(dr.ieos)
            a["eos_name"] = dr.model.name
            a["dump"] = dr.dump.path.name
            a["dump_format"] = dr.dump.format
            a["infile"] = str(dr.infile_path) if dr.infile_path else ""
            a["parameters"] = dr.params.to_json()
            a["phantom_eos_version"] = __version__
            a["units_system"] = system
            a["udist"], a["umass"], a["utime"] = units.udist, units.umass, units.utime
            a["time"] = float(dr.dump.header.get("time", np.nan))
            a["flags"] = json.dumps(dr.result.flags)
            a["warnings"] = json.dumps(dr.warnings)
            for k, v in getattr(dr, "attrs", {}).items():
                a[k] = v
    return out_path
