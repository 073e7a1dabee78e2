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

from pathlib import Path

import numpy as np

from ..errors import DumpReadError
from .dump import Dump, LazyColumns, check_header
from ..units import Units

#: header keys without which no EOS can be computed from the file
REQUIRED_HEADER = ("hfact", "massoftype")


def _open(path: Path):
    import h5py

    try:
        return h5py.File(path, "r")
    except OSError as exc:
        raise DumpReadError(f"{path}: cannot open as HDF5, the file may be truncated or corrupt ({exc})") from None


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


def read_header_group(group) -> dict:
    """``/header`` -> header dict, keyed as the native reader keys it where the two agree."""
    import h5py

    raw = {}
    for key, ds in group.items():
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


def _column_loaders(path: Path, group: str, datasets: dict, n: int, keep) -> dict:
    """name -> loader for each particle dataset of length n: (n,) arrays under their own name,
    (n, 3) ``<base>xyz`` split into ``<base>x``, ``<base>y``, ``<base>z``, other (n, k) arrays into
    ``<name>1..k`` (``<name>`` alone when k = 1).  ``keep`` selects the active rows (or None)."""

    def loader(dsname, comp=None):
        def load():
            import h5py

            try:
                with h5py.File(path, "r") as f:
                    ds = f[group][dsname]
                    arr = ds[()] if comp is None else ds[:, comp]
            except (OSError, KeyError) as exc:  # file changed or corrupt since it was opened
                raise DumpReadError(f"{path}: cannot read {group}/{dsname} ({exc}); the file may be truncated "
                                    f"or corrupt (re-convert the dump with phantom2hdf5)") from None
            arr = np.asarray(arr)
            if arr.dtype.kind not in "biuf":
                raise DumpReadError(f"{path}: {group}/{dsname} holds {arr.dtype} values, not numbers; "
                                    f"the file is corrupt (re-convert the dump with phantom2hdf5)")
            return arr if keep is None else arr[keep]

        return load

    def wrong_length(dsname, shape):
        def load():
            raise DumpReadError(f"{path}: {group}/{dsname} has shape {shape}, expected ({n}, ...) like particles/h; "
                                f"the file is corrupt (re-convert the dump with phantom2hdf5)")
        return load

    out = {}
    for name, (shape, _dtype) in datasets.items():
        if not shape or shape[0] != n:
            out[name] = wrong_length(name, shape)  # an error when used (u of 5831 rows was silently ignored)
            continue
        if len(shape) == 1:
            out[name] = loader(name)
        elif len(shape) == 2 and shape[1] == 3 and name.endswith("xyz"):
            base = name[:-3]
            for i, c in enumerate("xyz"):
                out[base + c] = loader(name, i)
        elif len(shape) == 2:
            if shape[1] == 1:
                out[name] = loader(name, 0)
            else:
                for i in range(shape[1]):
                    out[f"{name}{i + 1}"] = loader(name, i)
    return out


def read_hdf5_dump(path, columns=None) -> Dump:
    """Read a ``phantom2hdf5`` file (current or older layout) into a :class:`Dump`.

    ``columns``: names to read now (the rest stay lazy, read on first access); None reads nothing
    but ``h`` (and ``itype``) until asked.  A one-line :class:`DumpReadError` for HDF5 files that are
    not Phantom dumps or lack a key the EOS needs (hfact, massoftype, particles/h).
    """
    import h5py

    path = Path(path)
    with _open(path) as f:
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
        h = np.asarray(hds[()])
        n_file = h.shape[0]
        datasets = {k: (v.shape, v.dtype) for k, v in pgroup.items() if isinstance(v, h5py.Dataset)}
        if datasets["xyz"][0] != (n_file, 3):
            raise DumpReadError(f"{path}: particles/xyz has shape {datasets['xyz'][0]}, expected ({n_file}, 3)")
        older = "fileident" in hgroup
        itype_file = None
        if "itype" in pgroup:
            its = pgroup["itype"]
            if not isinstance(its, h5py.Dataset) or its.shape != (n_file,) or its.dtype.kind not in "iu":
                raise DumpReadError(f"{path}: particles/itype must be ({n_file},) integers like particles/h, got "
                                    f"{getattr(its, 'shape', 'a group')} {getattr(its, 'dtype', '')}; the file is "
                                    f"corrupt (re-convert the dump with phantom2hdf5)")
            itype_file = np.asarray(its[()])
            if older:
                # Phantom's old writer stored iphase: +type when active, -type when inactive
                itype_file = np.abs(itype_file.astype(np.int64)).astype(itype_file.dtype)
        sinks = {}
        if sgroup is not None and "xyz" in sgroup:
            sxyz = sgroup["xyz"]
            if not isinstance(sxyz, h5py.Dataset) or len(sxyz.shape) != 2 or sxyz.shape[1] != 3:
                raise DumpReadError(f"{path}: sinks/xyz has shape {getattr(sxyz, 'shape', None)}, expected (nsink, 3); "
                                    f"the file is corrupt (re-convert the dump with phantom2hdf5)")
            nsink = sxyz.shape[0]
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

    active = h > 0  # accreted / dead particles (h <= 0) are dropped, as the native reader does
    keep = None if active.all() else np.flatnonzero(active)
    index = np.flatnonzero(active).astype(np.int64) + 1
    loaders = _column_loaders(path, "particles", datasets, n_file, keep)
    h_active = h if keep is None else h[keep]
    loaders["h"] = lambda: h_active
    if itype_file is not None:
        it_active = itype_file if keep is None else itype_file[keep]
        loaders["itype"] = lambda: it_active
    if itype_file is not None and np.unique(it_active).size > 1:
        # per-particle mass, as sarracen gives multi-type native dumps
        mot = np.asarray(header["massoftype"], dtype=np.float64)
        loaders["mass"] = lambda: mot[np.clip(it_active.astype(np.int64), 1, mot.size) - 1]
    cols = LazyColumns(loaders)
    for name in columns or ():
        if name in cols:
            cols[name]  # read now, as asked
    return Dump(path=path, format="hdf5", header=header, units=Units.from_header(header),
                columns=cols, index=index, sinks=sinks)
