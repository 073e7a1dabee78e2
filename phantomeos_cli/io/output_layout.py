"""What an output is called and what it holds (the layout :mod:`phantomeos_cli.io.write_h5` writes): the file
name per format and where it goes, the columns of a chunk with their dimensions (in code or cgs units), the
root attributes, and the bytes an HDF5 output takes on disk."""
from __future__ import annotations

import json
import os
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .._version import __version__
from ..quantities import dimensions
from ..units import Units
from .atomic import SPACE_MARGIN

if TYPE_CHECKING:
    # DumpResult and EOSResult live in modules that import this one (phantomeos_cli.pipeline; .api through
    # .unitful): named in full from the package root, so that not even this type-checking-only import
    # closes a cycle (tests/test_layout.py)
    import phantomeos_cli

    from ..eos.registry import EOSModel
    from ..params import Params
    from .dump import Dump


#: file name suffix of the output per format (``--format``)
SUFFIXES = {"h5": ".eos.h5", "splash": ".cols", "phantom": ".eos"}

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


def output_path_for(dump_path: Path, out: str | os.PathLike | None, many: bool, suffix: str = ".eos.h5") -> Path:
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


def extra_dimensions(result: phantomeos_cli.api.EOSResult) -> dict:
    """{extra output: dimension} the result's model declares (registry ``extra_outputs``; for a result
    without its model, what any registered model declares); anything else is dimensionless."""
    model = getattr(result, "model", None)
    if model is not None:
        return model.extra_dimensions
    from ..eos.registry import all_models

    return {n: d for m in all_models().values() for n, d in m.extra_outputs}


def _columns(result, density, units: Units, system: str) -> dict:
    """{name: (array, dimension)} of one chunk (or a whole result), in ``system`` units."""
    cols = {"density": (density, "density")}
    dims = dimensions()
    for q, arr in result.items():
        cols[q] = (arr, dims[q])
    n = np.shape(density)[0]
    extra_dims = extra_dimensions(result)
    for name, arr in result.extra.items():
        arr = np.asarray(arr)
        if arr.shape == (n,):
            cols[name] = (arr, extra_dims.get(name, "dimensionless"))
    out = {}
    for name, (arr, dim) in cols.items():
        arr = np.asarray(arr, dtype=np.float64)
        if system == "cgs" and dim not in ("temperature", "dimensionless", "opacity"):
            arr = arr * units.cgs_factor(dim)
        out[name] = (arr, dim)
    return out


def columns_for_output(dr: phantomeos_cli.pipeline.DumpResult, system: str = "code") -> dict:
    """{name: (array, dimension)} for everything a DumpResult carries, in ``system`` units."""
    return _columns(dr.result, dr.density, dr.dump.units, system)


def h5_output_bytes(rows: int, n_columns: int, chunk_rows: int) -> int:
    """Bytes an output of ``rows`` rows and ``n_columns`` 8-byte datasets (plus ``index`` and the
    solver columns) takes on disk: chunked datasets hold whole chunks, so a dataset of 3000 rows in
    chunks of 131072 takes 1 MiB (the old estimate, 8 bytes a value, was 40 times too small and let
    a nearly full disk through to libhdf5)."""
    chunk_rows = max(int(chunk_rows), 1)
    nchunks = -(-max(int(rows), 0) // chunk_rows)
    return (n_columns + 2) * nchunks * chunk_rows * 8 + SPACE_MARGIN


def result_attrs(*, ieos: int, model: EOSModel, dump: Dump, infile_path: str | os.PathLike | None, params: Params,
                 system: str, flags: dict, warnings: list, extra: dict | None = None) -> dict:
    """The root attributes of an output file."""
    units = dump.units
    a = {"ieos": int(ieos), "eos_name": model.name, "dump": dump.path.name, "dump_format": dump.format,
         "infile": str(infile_path) if infile_path else "", "parameters": params.to_json(),
         "phantom_eos_version": __version__, "units_system": system, "udist": units.udist, "umass": units.umass,
         "utime": units.utime, "time": float(dump.header.get("time", np.nan)), "flags": json.dumps(flags),
         "warnings": json.dumps(warnings)}
    a.update(extra or {})
    return a
