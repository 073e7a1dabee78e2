"""Phantom dumps converted to HDF5 by Phantom's ``phantom2hdf5`` utility, read with h5py.

Two layouts exist, both with groups ``header``, ``particles`` and ``sinks``:

* current (``phantom2hdf5`` since 2025, a generic converter of the native file): ``header`` holds
  one scalar dataset per native header tag, tags repeated in the native header (``massoftype``,
  ``npartoftype``) become one array dataset, int*8 copies get the suffix ``_i8``
  (``npartoftype_i8``, ``nparttot_i8``); there is **no** ``fileident``.  ``particles`` holds every
  native array under its tag (``h`` float32, ``itype`` int8 only in multi-type dumps, ``u``,
  ``pressure``, ``temperature``, ``dustfrac``...), except that x/y/z triples are merged into one
  (N, 3) dataset named ``<base>xyz`` (``xyz``, ``vxyz``).  ``sinks`` is the same for the sink block,
  empty when there are none.
* older (Phantom's own HDF5 writer, removed in 2025): ``header/fileident`` (a string) and a fixed
  set of keys; ``particles/itype`` always present (it is Phantom's ``iphase``, negative for inactive
  particles, so the type is ``abs(itype)``); multi-component arrays such as ``dustfrac`` (N, k).

Both become the same :class:`~phantomeos_cli.reader.Dump` as a native dump: columns ``x, y, z``
split from ``xyz``, ``h``, ``u``, ``itype``...; header with ``massoftype``/``npartoftype`` arrays and
``file_identifier`` (empty when the file has none; see :meth:`Dump.is_one_fluid_dust`); sinks as
``x, y, z, m, ...``.  Particles with h <= 0 are dropped, as for native dumps; ``index`` keeps their
1-based positions.  Particle arrays are read lazily: only the datasets the EOS touches are read.
"""
from __future__ import annotations

import contextlib
import os
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..errors import DumpReadError
from ..units import Units
from .dump import Dump, RowSource, check_header

if TYPE_CHECKING:
    import h5py

#: header keys without which no EOS can be computed from the file
REQUIRED_HEADER = ("hfact", "massoftype")


@contextlib.contextmanager
def h5_errors(path: Path, what: str) -> Iterator[None]:
    """Any error h5py raises while reading (corrupt metadata gives OSError, RuntimeError, KeyError,
    ValueError, UnicodeDecodeError, ...) becomes one :class:`DumpReadError` line naming the file."""
    try:
        yield
    except DumpReadError:
        raise
    except MemoryError:
        raise
    except Exception as exc:  # noqa: BLE001 - h5py has no common base for its read errors
        first = str(exc).splitlines()[0] if str(exc) else ""
        raise DumpReadError(f"{path}: cannot read {what} ({type(exc).__name__}: {first}); "
                            f"the file may be truncated or corrupt (re-convert the dump with phantom2hdf5)") from None


def _open(path: Path):
    import h5py

    from .files import check_regular_file

    check_regular_file(Path(path))  # libhdf5 opens by name: a FIFO would block in open()
    try:
        return h5py.File(path, "r")
    except OSError as exc:
        raise DumpReadError(f"{path}: cannot open as HDF5, the file may be truncated or corrupt "
                            f"({str(exc).splitlines()[0] if str(exc) else type(exc).__name__})") from None


def _scalar(value):
    """h5py value -> python scalar / str / numpy array."""
    if isinstance(value, bytes):
        return value.decode("ascii", errors="replace").strip()
    if isinstance(value, np.ndarray):
        if value.ndim == 0:
            return _scalar(value[()])
        if value.dtype.kind in "SO":
            return _scalar(value.reshape(-1)[0]) if value.size == 1 else value
        return value
    if isinstance(value, np.generic):
        return value.item()
    return value


def read_header_group(group: h5py.Group) -> dict:
    """``/header`` -> header dict, keyed as the native reader keys it where the two agree."""
    import h5py

    raw = {}
    for key in group.keys():
        # group[key], not group.items(): items() maps an entry whose object header is corrupt to
        # None, which silently dropped that header value (a corrupt 'gamma' became the default)
        ds = group[key]
        if isinstance(ds, h5py.Dataset):
            raw[key] = _scalar(ds[()])
    header = dict(raw)
    # the int*8 copies (suffix _i8) are the exact counts; use them where they exist
    for key in ("npartoftype", "nparttot", "ntypes"):
        if f"{key}_i8" in raw:
            header[key] = raw[f"{key}_i8"]
    if "fileident" in raw:
        header["file_identifier"] = str(raw["fileident"])
    else:
        header.setdefault("file_identifier", "")
    for key, kind in (("massoftype", np.float64), ("npartoftype", np.int64)):
        if key in header:
            try:
                header[key] = np.atleast_1d(np.asarray(header[key], dtype=kind))
            except (TypeError, ValueError, OverflowError):
                raise DumpReadError(f"{group.file.filename}: header/{key} = {header[key]!r} is not numeric; "
                                    f"the file is corrupt (re-convert the dump with phantom2hdf5)") from None
    return header


def _group(f, name: str, path: Path, required: bool):
    import h5py

    g = f.get(name)
    if g is None or not isinstance(g, h5py.Group):
        if required:
            raise DumpReadError(f"{path}: HDF5 file has no '/{name}' group; not a Phantom dump converted by "
                                f"phantom2hdf5 (expected /header, /particles, /sinks)")
        return None
    return g


class HDF5Source(RowSource):
    """Rows of ``/particles`` read as hyperslabs (rows [start, stop) of a dataset, or of one of its
    components), so chunks are read without the rest of the file.  (n, 3) ``<base>xyz`` datasets are
    the columns ``<base>x``, ``<base>y``, ``<base>z``; other (n, k) arrays ``<name>1..k`` (``<name>``
    alone when k = 1).  A dataset whose length differs from particles/h is an error when read (a
    short u was once silently ignored).  In the older layout ``itype`` is Phantom's iphase, whose
    sign marks inactive particles: its absolute value is the type."""

    def __init__(self, path: Path, datasets: dict, n: int, older: bool):
        self.path, self.n_rows, self.older = path, int(n), older
        self._map: dict = {}
        self.dtypes = {}
        for name, (shape, _dtype) in datasets.items():
            if not shape:
                continue
            if len(shape) == 1:
                self._map[name] = (name, None, shape)
            elif len(shape) == 2 and shape[1] == 3 and name.endswith("xyz"):
                for i, c in enumerate("xyz"):
                    self._map[name[:-3] + c] = (name, i, shape)
            elif len(shape) == 2 and shape[1] == 1:
                self._map[name] = (name, 0, shape)
            elif len(shape) == 2:
                for i in range(shape[1]):
                    self._map[f"{name}{i + 1}"] = (name, i, shape)
            else:
                continue
        for col, (name, _comp, _shape) in self._map.items():
            self.dtypes[col] = np.dtype(datasets[name][1]).newbyteorder("=")
        self._file = None

    def _handle(self):
        if self._file is None:
            self._file = _open(self.path)
        return self._file

    def close(self) -> None:
        if self._file is not None:
            try:
                self._file.close()
            except Exception:  # noqa: BLE001 - closing a broken file must not raise
                pass
            self._file = None

    def __del__(self):
        self.close()

    def read(self, name: str, start: int, stop: int) -> np.ndarray:
        dsname, comp, shape = self._map[name]
        if shape[0] != self.n_rows:
            raise DumpReadError(f"{self.path}: particles/{dsname} has shape {shape}, "
                                f"expected ({self.n_rows}, ...) like "
                                f"particles/h; the file is corrupt (re-convert the dump with phantom2hdf5)")
        with h5_errors(self.path, f"particles/{dsname}"):
            ds = self._handle()["particles"][dsname]
            arr = np.asarray(ds[start:stop] if comp is None else ds[start:stop, comp])
        if arr.dtype.kind not in "biuf":
            raise DumpReadError(f"{self.path}: particles/{dsname} holds {arr.dtype} values, not numbers; "
                                f"the file is corrupt (re-convert the dump with phantom2hdf5)")
        if name == "itype" and self.older:
            arr = np.abs(arr.astype(np.int64)).astype(arr.dtype)
        return arr.astype(arr.dtype.newbyteorder("="), copy=False)


#: the most sinks a file without 'nptmass' in its header may hold (Phantom's maxptmass is 1000 by default)
MAX_SINKS_WITHOUT_NPTMASS = 1_000_000


def check_sink_count(path: str | os.PathLike, nsink: int, header: dict) -> None:
    """The sink block must hold the header's ``nptmass`` sinks (a corrupt or hostile file held 1e7 of
    them in 760 KB: 'info' took 182 s and 747 MB, an ieos 13 run hours); without nptmass, at most
    :data:`MAX_SINKS_WITHOUT_NPTMASS`."""
    raw = header.get("nptmass")
    if raw is None:
        if nsink > MAX_SINKS_WITHOUT_NPTMASS:
            raise DumpReadError(f"{path}: sinks/xyz holds {nsink} sinks and the header has no nptmass to confirm it "
                                f"(more than {MAX_SINKS_WITHOUT_NPTMASS}); the file is corrupt")
        return
    try:
        want = int(np.asarray(raw).reshape(-1)[0])
    except (TypeError, ValueError, IndexError, OverflowError):
        raise DumpReadError(f"{path}: header nptmass = {raw!r} is not an integer; the file is corrupt") from None
    if nsink != want:
        raise DumpReadError(f"{path}: sinks/xyz holds {nsink} sinks but the header says nptmass = {want}; the file "
                            f"is corrupt (re-convert the dump with phantom2hdf5)")


def read_hdf5_dump(path: str | os.PathLike, columns: Iterable[str] | None = None) -> Dump:
    """Read a ``phantom2hdf5`` file (current or older layout) into a :class:`Dump`.

    ``columns``: names to read now (the rest stay lazy, read on first access); None reads nothing
    but ``h`` (and ``itype``) until asked.  A one-line :class:`DumpReadError` for HDF5 files that are
    not Phantom dumps or lack a key the EOS needs (hfact, massoftype, particles/h).
    """
    import h5py

    path = Path(path)
    with _open(path) as f, h5_errors(path, "the header, particle list or sinks"):
        hgroup = _group(f, "header", path, required=True)
        pgroup = _group(f, "particles", path, required=True)
        sgroup = _group(f, "sinks", path, required=False)
        header = read_header_group(hgroup)
        missing = [k for k in REQUIRED_HEADER if k not in header]
        if missing:
            raise DumpReadError(f"{path}: HDF5 header has no {', '.join(missing)}; not a complete Phantom dump "
                                f"(convert the native dump with phantom2hdf5, or give the native dump)")
        if len(pgroup) == 0:
            # what phantom2hdf5 leaves when it fails part-way, e.g. on a small dump (whose float32
            # header and arrays it does not read): header written, /particles empty
            raise DumpReadError(f"{path}: HDF5 file has an empty /particles group (an incomplete phantom2hdf5 "
                                f"conversion; phantom2hdf5 cannot convert small dumps); give the native dump")
        check_header(path, header)  # after the empty-/particles test: that header is all zeros
        if "h" not in pgroup or "xyz" not in pgroup:
            raise DumpReadError(f"{path}: HDF5 file has no particles/h or particles/xyz; not a Phantom dump "
                                f"converted by phantom2hdf5")
        hds = pgroup["h"]
        if not isinstance(hds, h5py.Dataset) or not isinstance(pgroup["xyz"], h5py.Dataset):
            raise DumpReadError(f"{path}: particles/h and particles/xyz must be datasets; not a Phantom dump "
                                f"converted by phantom2hdf5")
        if hds.ndim != 1:
            raise DumpReadError(f"{path}: particles/h has shape {hds.shape}, expected (N,)")
        if hds.dtype.kind != "f":
            raise DumpReadError(f"{path}: particles/h holds {hds.dtype} values, not reals; the file is corrupt "
                                f"(re-convert the dump with phantom2hdf5)")
        n_file = hds.shape[0]
        try:
            n_header = int(header.get("nparttot_i8", header.get("nparttot", n_file)))
        except (TypeError, ValueError, OverflowError):
            n_header = n_file
        if n_header != n_file:
            nb = int(header.get("nblocks", 1) or 1)
            why = (f" (phantom2hdf5 converts only the first of the {nb} MPI blocks of a multi-block dump)"
                   if nb > 1 else "")
            raise DumpReadError(f"{path}: particles/h holds {n_file} particles but the header says nparttot = "
                                f"{n_header}{why}; recompute from the native dump")
        datasets = {k: (v.shape, v.dtype) for k, v in pgroup.items() if isinstance(v, h5py.Dataset)}
        if datasets["xyz"][0] != (n_file, 3):
            raise DumpReadError(f"{path}: particles/xyz has shape {datasets['xyz'][0]}, expected ({n_file}, 3)")
        older = "fileident" in hgroup
        if "itype" in pgroup:
            its = pgroup["itype"]
            if not isinstance(its, h5py.Dataset) or its.shape != (n_file,) or its.dtype.kind not in "iu":
                raise DumpReadError(f"{path}: particles/itype must be ({n_file},) integers like particles/h, got "
                                    f"{getattr(its, 'shape', 'a group')} {getattr(its, 'dtype', '')}; the file is "
                                    f"corrupt (re-convert the dump with phantom2hdf5)")
        sinks = {}
        if sgroup is not None and "xyz" in sgroup:
            sxyz = sgroup["xyz"]
            if not isinstance(sxyz, h5py.Dataset) or len(sxyz.shape) != 2 or sxyz.shape[1] != 3:
                raise DumpReadError(f"{path}: sinks/xyz has shape {getattr(sxyz, 'shape', None)}, expected (nsink, 3); "
                                    f"the file is corrupt (re-convert the dump with phantom2hdf5)")
            nsink = sxyz.shape[0]
            check_sink_count(path, nsink, header)  # before any sink array is read (1e7 sinks in a 760 KB file)
            if "m" in sgroup and getattr(sgroup["m"], "shape", None) != (nsink,):
                raise DumpReadError(f"{path}: sinks/m has shape {getattr(sgroup['m'], 'shape', None)}, expected "
                                    f"({nsink},) like sinks/xyz; the file is corrupt")
            for name, ds in sgroup.items():
                if not isinstance(ds, h5py.Dataset) or not ds.shape or ds.shape[0] != nsink:
                    continue
                arr = np.asarray(ds[()])
                if arr.ndim == 2 and arr.shape[1] == 3 and name.endswith("xyz"):
                    for i, c in enumerate("xyz"):
                        sinks[name[:-3] + c] = arr[:, i].copy()
                elif arr.ndim == 1:
                    sinks[name] = arr
            if "m" not in sinks and nsink:
                raise DumpReadError(f"{path}: sinks group has xyz but no m; not a Phantom sink block")

    source = HDF5Source(path, datasets, n_file, older)
    dump = Dump(path=path, format="hdf5", header=header, units=Units.from_header(header), sinks=sinks,
                source=source)
    for name in columns or ():
        if name in dump.columns:
            dump.columns[name]  # read now, as asked
    return dump
