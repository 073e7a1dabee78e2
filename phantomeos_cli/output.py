"""Writing recomputed EOS columns: HDF5 (``DUMP.eos.h5``), atomically, never over an input.

Layout: root datasets ``density``, ``pressure``, ``sound_speed``, ``temperature`` (and ``gamma``,
``mu``, extra model outputs, solver ``iterations``/``converged`` where present), float64, one value
per gas/boundary particle in dump order, plus ``index`` (1-based position in the dump).  Each
dataset has attrs ``units`` (text) and ``unit_cgs`` (factor to cgs).  Root attrs: ``ieos``,
``eos_name``, ``dump``, ``parameters`` (JSON: value and source of each), ``phantom_eos_version``,
``units_system``, ``udist``/``umass``/``utime``, ``flags`` (JSON counts), ``warnings``.
"""
from __future__ import annotations

import contextlib
import json
import os
import tempfile
from pathlib import Path

import numpy as np

from . import __version__
from .api import QUANTITY_DIMENSIONS
from .errors import PhantomEOSError
from .units import CGS_UNIT_NAMES, Units

CODE_UNIT_TEXT = {
    "density": "code units (umass/udist^3)",
    "pressure": "code units (umass/(udist utime^2))",
    "velocity": "code units (udist/utime)",
    "specific_energy": "code units ((udist/utime)^2)",
    "temperature": "K",
    "dimensionless": "dimensionless",
}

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


def dataset_units(dimension: str, units: Units, system: str) -> tuple[str, float]:
    """(units text, factor to cgs) for a dataset written in ``system`` ('code' or 'cgs')."""
    if dimension == "opacity":
        return "cm^2/g", 1.0
    if system == "cgs" or dimension in ("temperature", "dimensionless"):
        return (CGS_UNIT_NAMES[dimension] or "dimensionless"), 1.0
    return CODE_UNIT_TEXT[dimension], units.cgs_factor(dimension)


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


def _same_file(a: Path, b: Path) -> bool:
    try:
        return a.exists() and b.exists() and os.path.samefile(a, b)
    except OSError:
        return False


def _run_file_kind(path: Path) -> str | None:
    """What an existing file at ``path`` is, if it is a run's file that no output may replace: a
    Phantom .in file, a native Phantom dump (other than our own ``.eos`` copies) or a phantom2hdf5 dump.
    ``-o`` aimed at the run's .in file or at another dump of the run used to overwrite it."""
    if not path.is_file():
        return None
    if path.name.endswith(".in"):
        return "a Phantom parameter (.in) file"
    try:
        with open(path, "rb") as fh:
            head = fh.read(12)
    except OSError:
        return None
    if head.startswith(b"\x89HDF\r\n\x1a\n"):
        try:
            import h5py

            with h5py.File(path, "r") as f:
                if "particles" in f and "header" in f:
                    return "an HDF5 Phantom dump"
        except Exception:  # unreadable HDF5: not a dump we can recognise
            return None
        return None
    if len(head) == 12 and not path.name.endswith(SUFFIXES["phantom"]):
        # the capture pattern: record length 20/24/36/40, then i1 = 60769 (int*4 or int*8, either byte order)
        le, be = (60769).to_bytes(4, "little"), (60769).to_bytes(4, "big")
        for order, i1 in (("little", le), ("big", be)):
            if int.from_bytes(head[:4], order) in (20, 24, 36, 40) and (
                    head[4:8] == i1 or (order == "big" and head[4:12] == b"\0" * 4 + be)):
                return "a Phantom dump"
    return None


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


@contextlib.contextmanager
def atomic_output(out_path, inputs=(), *, option: str = "-o"):
    """Context manager for writing ``out_path`` atomically; yields the temporary path to write.

    Same rules as :func:`write_h5`: never over one of ``inputs`` (paths), the folder must exist
    and have write bits; the temporary file sits in the same folder and is renamed onto
    ``out_path`` on success, removed on any error.
    """
    out_path = Path(out_path)
    for src in inputs:
        if src is not None and (_same_file(out_path, Path(src)) or out_path.resolve() == Path(src).resolve()):
            raise PhantomEOSError(f"{out_path}: refusing to overwrite an input ({Path(src).name}); choose another {option}")
    kind = _run_file_kind(out_path)
    if kind:
        raise PhantomEOSError(f"{out_path}: refusing to overwrite {kind}; choose another {option}")
    parent = out_path.parent if str(out_path.parent) else Path(".")
    if not parent.is_dir():
        raise PhantomEOSError(f"{out_path}: output folder {parent} does not exist; create it or choose another {option}")
    if parent.stat().st_mode & 0o222 == 0:
        raise PhantomEOSError(f"{out_path}: folder {parent} is read-only; write elsewhere with {option}")
    try:
        fd, tmp = tempfile.mkstemp(prefix="." + out_path.name + ".", suffix=".tmp", dir=parent)
    except OSError as exc:
        raise PhantomEOSError(f"{out_path}: cannot write in {parent} ({exc.strerror}); choose another {option}") from None
    os.close(fd)
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; give the file the mode open() would
    try:
        yield Path(tmp)
        os.replace(tmp, out_path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
