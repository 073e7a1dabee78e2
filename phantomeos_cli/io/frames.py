"""pandas in and out: a :class:`~phantomeos_cli.io.dump.Dump` from a sarracen DataFrame, and results
as DataFrames whose row labels are sarracen's.

``sarracen.read_phantom(path)`` labels each particle row with its 0-based position in the file
(rows with h <= 0 dropped, labels kept), so for a single-block dump ``label + 1`` is the 1-based
``index`` phantom-eos writes.  :func:`dump_from_frame` turns a frame (or sarracen's ``[gas, sinks]``
list) into a Dump on that basis; :func:`result_frame` gives a DumpResult back as a DataFrame with
those labels; :func:`join_result` adds its columns to the user's frame(s), which is what
:func:`phantomeos_cli.add_columns` does.

What a frame cannot give is refused with a one-line error rather than guessed:

* a frame of a dump written in several MPI blocks: sarracen's labels restart in each block, so
  they are not file positions (detected from the header's ``nblocks`` > 1 or repeated labels);
  give the path, which the native reader indexes correctly;
* a frame without sarracen's ``params`` (the dump header): nothing says ieos, units or masses;
* ``separate_types=None`` frames, where sarracen appends the sinks as rows and renumbers them.

A frame carries no path: the run's .in file is found from ``path=`` (the dump's path, as for a
path given directly), or given with ``infile=``; with neither, the parameters that live only in the
.in file take Phantom's defaults, with a warning.
"""
from __future__ import annotations

import os
import sys
from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import DumpReadError, ParameterError
from ..quantities import short_names
from ..units import Units
from .dump import Dump, canonical_header, check_header

if TYPE_CHECKING:
    import pandas as pd

    # DumpResult lives in phantomeos_cli.pipeline, which imports this module: named in full from the
    # package root, so that not even this type-checking-only import closes a cycle (tests/test_layout.py)
    import phantomeos_cli

#: the path of a Dump made from a frame given without ``path=`` (it names no file, and no .in is
#: looked for beside it)
NO_PATH = Path("<sarracen DataFrame>")

#: the format name of Dumps made from frames (``dump_format`` in the HDF5 output)
FORMAT = "dataframe"


_NO_IN_FILE = ("the DataFrame carries no path, so no .in file was looked for; parameters only in the .in file "
               "(mu, X, Z, ...) take Phantom's defaults; give infile='RUN.in' or path='DUMP' (the dump it was "
               "read from)")


def is_frame(obj: object) -> bool:
    """Is ``obj`` a pandas DataFrame, or a list/tuple of them (sarracen's ``[gas, sinks]``)?
    (pandas is not imported for this: an object can only be a DataFrame if pandas is loaded.)"""
    pd = sys.modules.get("pandas")
    if pd is None:
        return False
    if isinstance(obj, pd.DataFrame):
        return True
    return isinstance(obj, (list, tuple)) and len(obj) > 0 and all(isinstance(x, pd.DataFrame) for x in obj)


def _is_sinks(frame) -> bool:
    """sarracen's sink frame: Phantom's sink block has an 'm' array, the particle block never has."""
    return "m" in frame.columns


def split_frames(obj: pd.DataFrame | Sequence[pd.DataFrame],
                 sinks: pd.DataFrame | None = None) -> tuple[pd.DataFrame, pd.DataFrame | None]:
    """(particle frame, sinks frame or None) from a frame or sarracen's list of frames.

    A list may be ``[gas, sinks]`` (``separate_types='sinks'``, sarracen's default) or one frame per
    particle type then the sinks (``'all'``): the particle frames are joined in label order."""
    frames = list(obj) if isinstance(obj, (list, tuple)) else [obj]
    sink_frames = [f for f in frames if _is_sinks(f)]
    parts = [f for f in frames if not _is_sinks(f)]
    if sinks is not None and sink_frames:
        raise ParameterError("sinks given twice: in the list of DataFrames and as sinks=; give one")
    if len(sink_frames) > 1:
        raise ParameterError(f"{len(sink_frames)} sink DataFrames given (frames with an 'm' column); give one")
    if not parts:
        if sink_frames and "h" in sink_frames[0].columns and sink_frames[0]["m"].isna().any():
            parts, sink_frames = sink_frames, []  # separate_types=None: refused below
        else:
            raise ParameterError("no particle DataFrame given (only sinks); give sarracen.read_phantom(path) or "
                                 "its first frame")
    if len(parts) == 1:
        gas = parts[0]
    else:
        import pandas as pd

        gas = pd.concat(parts).sort_index()
        gas.params = getattr(parts[0], "params", None)
    return gas, (sinks if sinks is not None else (sink_frames[0] if sink_frames else None))


def _params(frame) -> Mapping:
    params = getattr(frame, "params", None)
    if not isinstance(params, Mapping) or not params:
        raise ParameterError("the DataFrame has no sarracen params (the dump header: ieos, units, massoftype, "
                             "hfact); read the dump with sarracen.read_phantom(path), or give the path itself")
    return params


def frame_index(frame: pd.DataFrame, path: str | os.PathLike) -> np.ndarray:
    """1-based file positions of a frame's rows (sarracen's labels + 1); one-line errors where the
    labels are not file positions."""
    params = _params(frame)
    try:
        nblocks = int(params.get("nblocks", 1))
    except (TypeError, ValueError):
        nblocks = 1
    labels = frame.index
    if nblocks > 1 or not labels.is_unique:
        why = (f"its header has nblocks = {nblocks}" if nblocks > 1 else
               f"its row labels repeat ({int(labels.duplicated().sum())} repeated)")
        raise DumpReadError(f"{path}: the DataFrame is of a dump written in several MPI blocks ({why}): sarracen's "
                            f"labels restart in each block and are not file positions; pass the dump's path "
                            f"instead (phantomeos_cli.recompute('DUMP'), or add_columns('DUMP'))")
    if labels.dtype.kind not in "iu":
        raise DumpReadError(f"{path}: the DataFrame's row labels are not integers ({labels.dtype}); they must be "
                            f"sarracen's (0-based positions in the file): do not reset or replace them")
    index = np.asarray(labels, dtype=np.int64) + 1
    if index.size and index.min() < 1:
        raise DumpReadError(f"{path}: the DataFrame has negative row labels; they must be sarracen's (0-based "
                            f"positions in the file)")
    return index


def dump_from_frame(obj: pd.DataFrame | Sequence[pd.DataFrame], *, sinks: pd.DataFrame | None = None,
                    path: str | os.PathLike | None = None) -> Dump:
    """A :class:`Dump` of a sarracen DataFrame (or sarracen's ``[gas, sinks]`` list).

    ``sinks``: sarracen's sink frame, when ``obj`` is the gas frame alone; ``path``: the dump the
    frame was read from (only names it and finds its .in file: nothing is read from it).  The
    header is the frame's ``params``, the columns its numeric columns, ``index`` its labels + 1."""
    gas, sinks_df = split_frames(obj, sinks)
    where = Path(path) if path is not None else NO_PATH
    if _is_sinks(gas):
        raise ParameterError(f"{where}: the DataFrame holds particles and sinks together (sarracen's "
                             f"separate_types=None renumbers the rows); read it with "
                             f"sarracen.read_phantom(path), whose default keeps the sinks apart")
    header = canonical_header(_params(gas))
    check_header(where, header)
    index = frame_index(gas, where)
    columns = {}
    for name in gas.columns:
        arr = gas[name].to_numpy()
        if arr.dtype.kind in "fiub":
            columns[str(name)] = arr
    if "h" not in columns:
        raise DumpReadError(f"{where}: the DataFrame has no 'h' column; cannot compute density "
                            f"(keep the columns sarracen.read_phantom gives)")
    sink_cols = {}
    if sinks_df is not None and len(sinks_df):
        sink_cols = {str(c): sinks_df[c].to_numpy() for c in sinks_df.columns}
    warns = []
    try:
        nptmass = int(header.get("nptmass", 0))
    except (TypeError, ValueError):
        nptmass = 0
    if nptmass > 0 and not sink_cols:
        warns.append(f"the header has nptmass = {nptmass} but no sinks were given: EOS that use the sinks "
                     f"(ieos 6, 13, 14) cannot be evaluated; pass sarracen's [gas, sinks] list or sinks=")
    if path is None:
        warns.append(_NO_IN_FILE)
    return Dump(where, FORMAT, header, Units.from_header(header), columns=columns, index=index,
                sinks=sink_cols, warnings=warns)


def as_dump(obj: Dump | str | os.PathLike | pd.DataFrame | Sequence[pd.DataFrame],
            infile: str | os.PathLike | Mapping[str, Any] | bool | None = None, *,
            sinks: pd.DataFrame | None = None, path: str | os.PathLike | None = None,
            ) -> tuple[Dump, str | os.PathLike | Mapping[str, Any] | bool | None]:
    """(Dump, infile) for :func:`phantomeos_cli.pipeline.plan`: a path is read, a DataFrame
    converted; a frame without a path looks for no .in file (``infile`` False: its Dump already
    warns).  A Dump or a path is returned as it is (with ``infile`` unchanged)."""
    if is_frame(obj):
        obj = dump_from_frame(obj, sinks=sinks, path=path)
    elif sinks is not None or path is not None:
        raise ParameterError("sinks= and path= are for DataFrames; a dump path or Dump carries its own")
    if isinstance(obj, Dump):
        if infile is None and obj.format == FORMAT and obj.path == NO_PATH:
            infile = False
        return obj, infile
    from .read import read_dump

    return read_dump(obj), infile


def _column_name(name: str, names: str) -> str:
    if names == "long":
        return name
    if names == "short":
        return short_names().get(name, name)
    raise ParameterError(f"names={names!r}: choose 'short' (rho, P, cs, T) or 'long' (density, pressure, ...)")


def result_columns(dr: phantomeos_cli.pipeline.DumpResult, *, names: str = "short", system: str = "code",
                   density: bool = True, diagnostics: bool = False) -> dict:
    """{column name: array} of a DumpResult: density (if ``density``), every quantity, extra model
    outputs, and with ``diagnostics`` the solver's iterations/converged; ``system`` 'code' or 'cgs'
    (the factors of the HDF5 output's ``unit_cgs``)."""
    from .write_h5 import columns_for_output

    if system not in ("code", "cgs"):
        raise ParameterError(f"system={system!r}: choose 'code' or 'cgs'")
    out = {}
    for name, (arr, _dim) in columns_for_output(dr, system).items():
        if name == "density" and not density:
            continue
        out[_column_name(name, names)] = arr
    res = dr.result
    if diagnostics and res.iterations is not None:
        out["iterations"] = np.asarray(res.iterations)
    if diagnostics and res.converged is not None:
        out["converged"] = np.asarray(res.converged)
    return out


def result_frame(dr: phantomeos_cli.pipeline.DumpResult, **kw: Any) -> pd.DataFrame:
    """A DumpResult as a pandas DataFrame, one row per evaluated particle, labelled as sarracen
    labels the dump's rows (``index - 1``), so ``sdf.join(frame)`` lines the rows up.  Keywords:
    :func:`result_columns`."""
    import pandas as pd

    labels = pd.Index(np.asarray(dr.index, dtype=np.int64) - 1)
    return pd.DataFrame(result_columns(dr, **kw), index=labels)


def join_result(obj: pd.DataFrame | Sequence[pd.DataFrame], dr: phantomeos_cli.pipeline.DumpResult, *,
                quantities: str | Iterable[str] | None = None, names: str = "short",
                system: str = "code") -> pd.DataFrame | list[pd.DataFrame]:
    """``obj`` (a frame or sarracen's list) with the result's columns added: a copy of each particle
    frame (its params kept), NaN in rows without an EOS value (dust, sinks' frame untouched).
    ``quantities``: the outputs to add (default: every one computed); ``density`` may be among them."""
    from ..quantities import canonical_name

    cols = result_columns(dr, names=names, system=system, density=True)
    if quantities is not None:
        wanted = [canonical_name(q) or q for q in ([quantities] if isinstance(quantities, str) else quantities)]
        keep = {_column_name(q, names) for q in wanted}
        cols = {k: v for k, v in cols.items() if k in keep}
    else:
        cols.pop(_column_name("density", names), None)
    labels = np.asarray(dr.index, dtype=np.int64) - 1
    frames = list(obj) if isinstance(obj, (list, tuple)) else [obj]
    out = []
    for f in frames:
        if _is_sinks(f):
            out.append(f)
            continue
        g = f.copy()
        pos = _positions(f.index, labels)
        for name, arr in cols.items():
            arr = np.asarray(arr)
            full = np.full(len(f), np.nan if arr.dtype.kind == "f" else 0, dtype=arr.dtype)
            hit = pos >= 0
            full[hit] = arr[pos[hit]]
            g[name] = full
        params = getattr(f, "params", None)
        if params is not None and getattr(g, "params", None) is None:
            g.params = params
        out.append(g)
    return out if isinstance(obj, (list, tuple)) else out[0]


def _positions(frame_labels, result_labels: np.ndarray) -> np.ndarray:
    """For each frame row, the row of the result with its label, or -1."""
    import pandas as pd

    return pd.Index(result_labels).get_indexer(frame_labels)


def read_frames(path: str | os.PathLike) -> pd.DataFrame | list[pd.DataFrame]:
    """sarracen's frames of a dump path (``[gas, sinks]`` or the gas frame), relabelled with the
    native reader's file positions where sarracen's labels are not (MPI dumps: they restart in each
    block; the rows are in the same order, h <= 0 dropped, tested)."""
    import warnings

    import sarracen

    from .read import detect_format, read_dump

    if detect_format(Path(path)) != "phantom":
        raise DumpReadError(f"{path}: sarracen reads native Phantom dumps only; for an HDF5 dump use "
                            f"phantomeos_cli.recompute(path).to_frame()")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = sarracen.read_phantom(str(path))
    except Exception as exc:  # sarracen raises many kinds of error on layouts it does not read
        raise DumpReadError(f"{path}: sarracen cannot read this dump ({type(exc).__name__}: {exc}); use "
                            f"phantomeos_cli.recompute(path).to_frame(), whose reader handles every layout") from None
    gas, _ = split_frames(res)
    try:
        nblocks = int(gas.params.get("nblocks", 1))
    except (TypeError, ValueError):
        nblocks = 1
    if nblocks > 1 or not gas.index.is_unique:
        d = read_dump(path)
        if d.n != len(gas):
            raise DumpReadError(f"{path}: sarracen gives {len(gas)} particle rows, the native reader {d.n}; "
                                f"cannot label sarracen's rows with file positions")
        gas.index = d.index - 1
    return res
