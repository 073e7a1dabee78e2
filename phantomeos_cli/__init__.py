"""phantom-eos: recompute P, T and cs from Phantom SPH dumps with the run's own EOS.

Python API::

    import phantomeos_cli as pe
    res = pe.compute(3, rho, xyz=xyz, params={"polyk": 2.5e-3, "qfacdisc": 0.25, "mu": 2.381},
                     units={"udist": 1.496e13, "umass": 1.9891e33, "utime": 5.0227e6})
    dump = pe.read_dump("disc_00100")
    dr = pe.recompute(dump)              # DumpResult for the dump's gas particles (a path works too)
    dr.to_frame()                        # pandas DataFrame labelled as sarracen labels the rows
    dr.with_units()["pressure"]          # unyt arrays (pip install 'phantom-eos[units]')
    sdf = pe.add_columns("disc_00100")   # sarracen's DataFrame with P, cs, T added
"""
from __future__ import annotations

from typing import TYPE_CHECKING

from ._version import __version__
from .errors import PhantomEOSError

if TYPE_CHECKING:  # for the annotations only: the package namespace stays as it is, these load when used
    import os
    from collections.abc import Iterable, Sequence
    from typing import Any

    import pandas as pd

    from .api import EOSResult, compute
    from .batch import RunReport
    from .io.dump import Dump
    from .pipeline import DumpResult, LazyDumpResult


def read_dump(path: str | os.PathLike, **kwargs: Any) -> Dump:
    """Read a Phantom dump (native or HDF5); see :func:`phantomeos_cli.io.read.read_dump`.

    Parameters
    ----------
    path : str or path
        The dump: a native Phantom dump (MPI blocks and subrecords included) or its phantom2hdf5 twin.
    **kwargs
        Keywords of :func:`phantomeos_cli.io.read.read_dump`: ``columns`` (names to read at once),
        ``engine`` ("auto": our native reader; "sarracen": sarracen's, a reference for tests).

    Returns
    -------
    Dump
        The header, units and a row source that reads columns on demand, chunk by chunk (nothing per
        particle is read yet).
    """
    from .io.read import read_dump as _read

    return _read(path, **kwargs)


def recompute(dump: str | os.PathLike | Dump | pd.DataFrame | Sequence[pd.DataFrame], *, lazy: bool = False,
              sinks: pd.DataFrame | None = None, path: str | os.PathLike | None = None,
              **kwargs: Any) -> DumpResult | LazyDumpResult:
    """Recompute the EOS for a dump: a path, a :class:`~phantomeos_cli.io.dump.Dump`, or a sarracen
    DataFrame (``sarracen.read_phantom(path)``: the gas frame, or its ``[gas, sinks]`` list).

    A DataFrame's header is its ``params``; its row labels + 1 are the ``index`` (so
    ``result.to_frame()`` joins back onto it).

    Parameters
    ----------
    dump : str, path, Dump, DataFrame or [DataFrame, DataFrame]
        What to recompute.
    lazy : bool, default False
        Return a :class:`~phantomeos_cli.pipeline.LazyDumpResult` that computes each quantity on first
        access (the dump is planned once).
    sinks : DataFrame, optional
        sarracen's sink frame, when the gas frame is given alone.
    path : str or path, optional
        The dump a frame was read from, to find its .in file as for a path (or give ``infile=``).
    **kwargs
        Keywords of :func:`phantomeos_cli.pipeline.recompute_dump`: ``infile``, ``overrides``,
        ``quantities``, ``tables``, ``strict``, ``compare_stored``, ``chunk``, ``threads``, ``select``.

    Returns
    -------
    DumpResult or LazyDumpResult
        The gas particles' values (``result``), the density used, their 1-based positions in the dump
        (``index``), the ieos, the model, the .in file used and the warnings.
    """
    from .errors import MissingInputError
    from .io.frames import FORMAT, as_dump
    from .pipeline import LazyDumpResult, recompute_dump

    dump, kwargs["infile"] = as_dump(dump, kwargs.get("infile"), sinks=sinks, path=path)
    try:
        if lazy:
            return LazyDumpResult(dump, **kwargs)
        return recompute_dump(dump, **kwargs)
    except MissingInputError as exc:
        if dump.format == FORMAT and not dump.nsink and "sink" in str(exc):
            raise MissingInputError(f"{exc}; the DataFrame came without its sinks: pass sarracen's "
                                    f"[gas, sinks] list, or sinks=SINKS_FRAME") from None
        raise


def add_columns(sdf: str | os.PathLike | pd.DataFrame | Sequence[pd.DataFrame],
                quantities: str | Iterable[str] | None = None, *, names: str = "short", system: str = "code",
                sinks: pd.DataFrame | None = None, path: str | os.PathLike | None = None,
                **kwargs: Any) -> pd.DataFrame | list[pd.DataFrame]:
    """``sdf`` with the recomputed EOS columns added, as sarracen users write ``sdf['P'] = ...``.

    Parameters
    ----------
    sdf : DataFrame, [DataFrame, DataFrame], str or path
        A sarracen DataFrame (or sarracen's ``[gas, sinks]`` list, which is returned as a list), or a
        dump path (read with ``sarracen.read_phantom``; for dumps written in MPI blocks its labels are
        replaced by the file positions).
    quantities : str or iterable of str, optional
        The outputs to add, by name or alias (default: every one the EOS yields; ``'density'`` adds the
        gas density the EOS used).
    names : {'short', 'long'}, default 'short'
        Column names: rho, P, cs, T, or density, pressure, sound_speed, temperature.
    system : {'code', 'cgs'}, default 'code'
        Units of the added columns (code: as the dump's own columns).
    sinks, path
        As for :func:`recompute`, when ``sdf`` is a DataFrame.
    **kwargs
        The keywords of :func:`recompute`.

    Returns
    -------
    DataFrame or list of DataFrame
        A copy of ``sdf`` with the columns added; rows without an EOS value (dust, h <= 0) get NaN.

    Example::

        sdf = pe.add_columns("sample_dumps/disc_00000")
        sdf[["x", "y", "P", "cs", "T"]]
    """
    from .io.frames import is_frame, join_result, read_frames

    qs = None
    if quantities is not None:
        qs = [quantities] if isinstance(quantities, str) else list(quantities)
        eos_qs = [q for q in qs if q not in ("density", "rho")]
        kwargs["quantities"] = eos_qs or None
    if is_frame(sdf):
        dr = recompute(sdf, sinks=sinks, path=path, **kwargs)
        frames = sdf
    else:
        if sinks is not None or path is not None:
            from .errors import ParameterError

            raise ParameterError("sinks= and path= are for DataFrames; a dump path carries its own")
        frames = read_frames(sdf)
        dr = recompute(sdf, **kwargs)
        if isinstance(frames, list):
            frames = frames[0]
    return join_result(frames, dr, quantities=qs, names=names, system=system)


def recompute_run(paths: str | os.PathLike | Iterable[str | os.PathLike], output: str | os.PathLike | None = None,
                  **options: Any) -> RunReport:
    """Every dump of a run folder (or of several folders and dump files), as ``phantom-eos recompute RUN/``:
    resumable, in ``jobs`` worker processes or on a dask cluster (``scheduler=``), with the run's history
    CSV.

    Parameters
    ----------
    paths : str, path or iterable of them
        Run folders and/or dump files.
    output : str or path, optional
        A folder for the outputs (default: beside each dump); a file name for a single dump.
    **options
        The keywords of :func:`phantomeos_cli.batch.recompute_run`: ``jobs``, ``scheduler``, ``force``,
        ``history``, ``infile``, ``overrides``, ``quantities``, ``system``, ``fmt``, ``tables``,
        ``strict``, ``chunk``, ``threads``, ``select``, ``on_result``, ``on_start``.

    Returns
    -------
    RunReport
        The dumps done, skipped (up to date) and failed (with their one-line errors), the history's
        path, the warnings counted over the run, and whether it was interrupted.

    Example::

        pe.recompute_run("run/", "eos/", jobs=2)
    """
    from .batch import recompute_run as _run

    return _run(paths, output, **options)


__all__ = ["compute", "read_dump", "recompute", "add_columns", "recompute_run", "EOSResult", "PhantomEOSError",
           "__version__"]

#: the names of phantomeos_cli.api that the package's namespace loads on first use (see __getattr__)
_LAZY = ("compute", "EOSResult")


def __getattr__(name: str) -> Any:
    """``compute`` and ``EOSResult`` load :mod:`phantomeos_cli.api` (and numpy) when first used, so that
    importing the package imports no numpy: the ``phantom-eos`` program sets its BLAS threads before
    numpy loads (:mod:`phantomeos_cli.blas`)."""
    if name in _LAZY:
        from . import api

        return getattr(api, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
