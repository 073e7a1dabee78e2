"""From a :class:`~phantomeos_cli.io.dump.Dump` to EOS values for its gas particles, chunk by chunk.

:func:`plan` does everything that is decided once per dump: find and parse the run's .in file;
decide ieos (``--set ieos`` > .in > header, as Phantom's analysis tools take it from the .in file);
resolve the model's parameters (``--set`` > .in > header > default); decide which columns the EOS
needs.  :meth:`Plan.evaluate` then takes a chunk of file rows: it selects the particles Phantom's
EOS handles (gas, itype 1, and boundary, itype 3, which Phantom's get_partinfo treats as gas; h > 0
as Phantom drops h <= 0), computes rho from h as Phantom's ``rhoh`` does (the gas density in
one-fluid dust dumps) and calls the model.  Every particle depends on itself alone, so chunks are
independent: :meth:`Plan.results` runs them on threads, in order, with memory bounded by the chunks
in flight, and the results are identical for any chunk size and thread count (tested).

:func:`recompute_dump` joins every chunk into whole arrays (a :class:`DumpResult`, for Python use);
:func:`recompute_to_file` streams them into an output file and keeps only statistics.

The parts live in modules of their own: :mod:`phantomeos_cli.density` (gas rows, masses, rho from h),
:mod:`phantomeos_cli.planning` (:func:`plan`, :class:`Plan`), :mod:`phantomeos_cli.results`
(:class:`DumpResult`, :class:`LazyDumpResult`); their names are importable from here too.
"""
from __future__ import annotations

import os
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from . import parallel
from .density import density_from_h, gas_mask, rho_from_h
from .errors import ParameterError
from .io.dump import Dump
from .io.frames import NO_PATH
from .params import Params
from .planning import DEFAULT_CHUNK, ChunkResult, Plan, decide_ieos, plan, temperature_start
from .results import DumpResult, LazyDumpResult, join_chunks

if TYPE_CHECKING:
    import pandas as pd

    from .selection import Selection

__all__ = ["DEFAULT_CHUNK", "ChunkResult", "DumpResult", "DumpSummary", "LazyDumpResult", "Plan", "decide_ieos",
           "density_from_h", "gas_mask", "plan", "recompute_dump", "recompute_to_file", "rho_from_h",
           "temperature_start"]


def recompute_dump(dump: Dump | str | os.PathLike | pd.DataFrame | Sequence[pd.DataFrame], *,
                   infile: str | os.PathLike | Mapping[str, Any] | bool | None = None,
                   overrides: Mapping | None = None, quantities: Iterable[str] | None = None,
                   tables: str | os.PathLike | None = None, strict: bool = False, compare_stored: bool = True,
                   chunk: int = DEFAULT_CHUNK, threads: int | None = None,
                   select: str | Selection | None = None) -> DumpResult:
    """EOS values for the gas particles of ``dump`` (a :class:`Dump` or a path), as whole arrays.
    For dumps too large to hold, use :func:`recompute_to_file`.

    Parameters
    ----------
    dump : Dump, str, path, DataFrame or [DataFrame, DataFrame]
        The dump (a path is read; a sarracen frame converted).
    infile : str, path, mapping or bool, optional
        The run's .in file, a parsed one, False to ignore any, or None to find it beside the dump.
    overrides : mapping, optional
        ``{name: value}`` as ``--set`` (``ieos`` included); they win over .in, header and defaults.
    quantities : iterable of str, optional
        The outputs wanted, by name or alias (default: every one the EOS yields).
    tables : str or path, optional
        Folder of the EOS's table files.
    strict : bool, default False
        Any flagged particle is an error; parameters of another ieos are refused.
    compare_stored : bool, default True
        Compare with the pressure/temperature the dump stores, if any (``DumpResult.stored``).
    chunk : int, default DEFAULT_CHUNK
        Rows evaluated at a time.
    threads : int, optional
        Threads the chunks run on (the arrays are the same for any ``chunk`` and ``threads``).
    select : str or Selection, optional
        A ``--select``/``--box`` expression: only the particles it keeps are evaluated.

    Returns
    -------
    DumpResult
        The values (``result``), the density used, the rows' 1-based dump positions (``index``), their
        masses, the ieos, the model, the .in file, the warnings and the stored-vs-recomputed report.
    """
    pl = plan(dump, infile=infile, overrides=overrides, quantities=quantities, tables=tables, strict=strict,
              compare_stored=compare_stored, select=select)
    return join_chunks(pl, list(pl.results(chunk, threads)))


@dataclass
class DumpSummary:
    """What a streamed recompute leaves besides its output file: counts, statistics, timings."""

    dump: Path
    out: Path | None
    ieos: int
    eos_name: str
    n_rows: int  # particles in the file
    n: int  # rows evaluated (gas and boundary, h > 0)
    flags: dict  # {reason: count}
    flag_ranges: dict  # {reason: (first index, last index)} (1-based dump positions)
    warnings: list
    stored: dict
    stats: dict  # {quantity: RunningStats}
    seconds: dict  # {'read', 'density', 'eos' (summed over threads), 'write', 'total' (wall)}
    time: float  # the dump's time, code units
    params: Params
    units: object = None  # the dump's Units
    tags: dict = field(default_factory=dict)  # --format phantom: {quantity: array tag written}
    selection: str | None = None  # the --select/--box expression, if one was given
    widths: dict = field(default_factory=dict)  # {compute threads: chunks evaluated on that many}

    @property
    def particles_per_second(self) -> float:
        t = self.seconds.get("total", 0.0)
        return self.n / t if t > 0 else float("nan")

    def profile_line(self) -> str:
        """``--profile``'s line for this dump."""
        return split_text(self.dump.name, self.seconds, self.n, self.widths)


def split_text(name: str, s: Mapping, n: int, widths: Mapping | None = None) -> str:
    """``--profile``'s words for a dump's seconds ``s`` (read, density, eos, write, total), ``n`` particles
    evaluated and ``widths`` ({compute threads: chunks}, see :class:`~phantomeos_cli.parallel.WidthControl`)."""
    t = s.get("total", 0.0)
    rate = n / t if t > 0 else float("nan")
    text = (f"{name}: read {s['read']:.3f} s, density {s['density']:.3f} s, EOS {s['eos']:.3f} s "
            f"(thread-seconds), write {s['write']:.3f} s (overlapping), total {t:.3f} s wall; "
            f"{rate:.3g} particles/s")
    if widths:
        text += "; chunks " + ", ".join(f"{c} on {k} thread{'s' if k > 1 else ''}"
                                        for k, c in sorted(widths.items()))
    return text


class _WriteBehind:
    """Writes each chunk's result on a thread of its own while the caller computes the next chunk (at
    most one chunk waiting to be written, so memory stays bounded by the chunks in flight plus one).

    The write is mostly the kernel's time (page-cache pages allocated and filled) and libhdf5's, the
    next chunk's EOS mostly compiled kernels that release the GIL: on two cores the two overlap and the
    recompute costs about the larger of the two, not their sum (benchmarks/bench_scale.py).  Chunks are
    written in order, one at a time, by one thread; the first error of a write is raised in the caller
    at its next submit (or at :meth:`drain`), and on any exit the write in flight is waited for before
    the writer is closed or abandoned.  ``overlap=False`` (a dump of one chunk): written in the
    caller's thread, no thread started."""

    def __init__(self, writer, fmt: str, overlap: bool = True, on_seconds: Callable[[float], None] | None = None):
        self.writer, self.fmt, self.overlap, self.on_seconds = writer, fmt, overlap, on_seconds
        self.seconds = 0.0  # time spent writing (on the writer's thread: overlaps the EOS)
        self._pool = None
        self._pending = None  # (future, [callbacks])

    def __enter__(self) -> _WriteBehind:
        if self.overlap:
            from concurrent.futures import ThreadPoolExecutor

            self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="phantom-eos-write")
        return self

    def _write(self, cr: ChunkResult) -> None:
        t0 = time.perf_counter()
        if self.fmt == "h5":
            self.writer.write(cr.result, cr.density, cr.index)
        else:
            self.writer.write(cr.result, cr.index)
        dt = time.perf_counter() - t0
        self.seconds += dt
        if self.on_seconds is not None:
            self.on_seconds(dt)

    def drain(self) -> None:
        """Wait for the write in flight (raising its error), then run what waited for it."""
        if self._pending is not None:
            fut, after = self._pending
            self._pending = None
            fut.result()
            for func, arg in after:
                func(arg)

    def submit(self, cr: ChunkResult) -> None:
        if self._pool is None:
            self._write(cr)
            return
        self.drain()  # the previous chunk is written first: one write in flight, in order
        self._pending = (self._pool.submit(self._write, cr), [])

    def on_written(self, func: Callable, arg) -> None:
        """``func(arg)`` once the chunk submitted last is written (now, without the thread)."""
        if self._pending is None:
            func(arg)
        else:
            self._pending[1].append((func, arg))

    def __exit__(self, *exc) -> None:
        if self._pool is None:
            return
        pending, self._pending = self._pending, None
        while pending is not None:  # never close or remove the file under a write in flight
            try:
                pending[0].exception()
                pending = None
            except BaseException:  # noqa: BLE001 - a second Ctrl-C while waiting: the write still ends first
                continue
        self._pool.shutdown(wait=True)


def recompute_to_file(dump: Dump | str | os.PathLike | pd.DataFrame | Sequence[pd.DataFrame],
                      out: str | os.PathLike | None = None, *, fmt: str = "h5", system: str = "code",
                      infile: str | os.PathLike | Mapping[str, Any] | bool | None = None,
                      overrides: Mapping | None = None, quantities: Iterable[str] | None = None,
                      tables: str | os.PathLike | None = None,
                      strict: bool = False, chunk: int = DEFAULT_CHUNK, threads: int | None = None,
                      stats: Iterable[str] = ("temperature",), with_median: bool = False,
                      progress: Callable[[int], None] | None = None, extra_attrs: Mapping | None = None,
                      summary_attrs: Callable[[DumpSummary], Mapping] | None = None,
                      plan_: Plan | None = None, select: str | Selection | None = None) -> DumpSummary:
    """Recompute ``dump`` and stream the result into ``out`` (default: DUMP.eos.h5 / DUMP.eos beside it),
    chunk by chunk: memory is bounded by ``chunk`` x (threads + 2) rows whatever the dump's size (the chunks
    computed, and the one being written meanwhile).

    ``fmt``: 'h5', 'splash' (DUMP.cols beside the native dump, :mod:`~phantomeos_cli.io.write_splash`) or
    'phantom' (a copy of the native dump with the columns added); ``stats``: quantities
    to keep :class:`~phantomeos_cli.analysis.stats.RunningStats` of (``with_median`` for medians);
    ``progress``: called with the number of file rows done after each chunk; ``summary_attrs``: called
    with the summary before the file is closed, for more root attributes (the run history row).
    Other arguments as :func:`plan`.  The output is written atomically; on any error (Ctrl-C included) nothing is left.
    """
    from .analysis.stats import RunningStats
    from .analysis.stored import StoredComparison, to_json
    from .io.write_h5 import SUFFIXES, H5Writer, output_path_for, result_attrs
    from .io.write_native import NativeWriter
    from .io.write_splash import SplashWriter

    t_start = time.perf_counter()
    pl = plan_ or plan(dump, infile=infile, overrides=overrides, quantities=quantities, tables=tables,
                       strict=strict, select=select)
    d = pl.dump
    if fmt not in SUFFIXES:
        raise ParameterError(f"--format {fmt!r}: choose h5, splash or phantom")
    if out is None and d.path == NO_PATH:
        raise ParameterError("a DataFrame given without path= has no file to write the output beside; give out=")
    target = output_path_for(d.path, out, False, SUFFIXES[fmt])  # out ending in '/' (or a folder): out/NAME
    inputs = [d.path, pl.infile_path]
    if fmt == "h5":
        writer = H5Writer(target, d, system=system, inputs=inputs, expected_rows=d.n_rows,
                          n_columns=len(pl.quantities) + 1)
    elif fmt == "splash":
        writer = SplashWriter(target, d, pl.quantities, system=system, inputs=[pl.infile_path])
    else:
        writer = NativeWriter(target, d, pl.quantities, system=system, inputs=[pl.infile_path])
    keep = [q for q in stats if q == "density" or q in pl.quantities]
    acc = {q: RunningStats(with_median=with_median) for q in keep}
    stored = StoredComparison()
    flags: dict = {}
    ranges: dict = {}
    warns = list(pl.warnings) + list(getattr(writer, "warnings", ()))
    secs = {"read": 0.0, "density": 0.0, "eos": 0.0, "write": 0.0}
    n = 0
    overlap = d.n_rows > max(int(chunk), 1)
    nthreads = parallel.thread_count(threads)
    # the writer's thread is a thread too: as many compute threads as pay, measured chunk by chunk
    ctl = (parallel.WidthControl(nthreads, start=nthreads if pl.model.thread_split else 1)
           if overlap and nthreads > 1 else None)
    with writer as w, _WriteBehind(w, fmt, overlap=overlap, on_seconds=ctl and ctl.written) as wb:
        for cr in pl.results(chunk, nthreads, width=ctl):
            cpu0 = time.thread_time()
            for k in ("read", "density", "eos"):
                secs[k] += cr.seconds[k]
            wb.submit(cr)  # written on the writer's thread while this thread goes on to the next chunk
            n += cr.n
            res = cr.result
            for reason, mask in res.flag_masks.items():
                flags[reason] = flags.get(reason, 0) + int(np.count_nonzero(mask))
                idx = cr.index[mask]
                lo, hi = int(idx.min()), int(idx.max())
                a, b = ranges.get(reason, (lo, hi))
                ranges[reason] = (min(a, lo), max(b, hi))
            warns += [x for x in res.warnings if x not in warns]
            if acc:
                mass = cr.mass
                for q, st in acc.items():
                    st.update(cr.density if q == "density" else res[q], mass)
            if cr.stored:
                stored.update(cr.stored, res, cr.index)
            if progress is not None:
                wb.on_written(progress, cr.stop)
            if ctl is not None:
                ctl.handled(time.thread_time() - cpu0)  # CPU time: the wait for the previous write is not counted
        wb.drain()
        secs["write"] = wb.seconds
        rep = stored.report()
        if n == 0:
            warns.append(f"the selection {pl.selection.text!r} matches no gas particle: the output holds no rows"
                         if pl.selection is not None else
                         f"{d.path.name}: no gas particles (itype 1 or 3 with h > 0): the output holds no rows")
        secs["total"] = time.perf_counter() - t_start
        summary = DumpSummary(dump=d.path, out=target, ieos=pl.ieos, eos_name=pl.model.name, n_rows=d.n_rows, n=n,
                              flags=flags, flag_ranges=ranges, warnings=warns, stored=rep, stats=acc, seconds=secs,
                              time=float(d.header.get("time", np.nan)), params=pl.params, units=d.units,
                              tags=getattr(writer, "tags", {}),
                              selection=pl.selection.text if pl.selection is not None else None,
                              widths=dict(ctl.chunks) if ctl is not None else {})
        attrs = dict(extra_attrs or {})
        if pl.selection is not None:
            attrs["selection"] = pl.selection.text
        if pl.temperature_start is not None:
            attrs["temperature_start"] = pl.temperature_start
        if rep:
            attrs["stored_comparison"] = to_json(rep)
        if summary_attrs is not None:
            attrs.update(summary_attrs(summary))
        if fmt == "h5":
            w.finish(result_attrs(ieos=pl.ieos, model=pl.model, dump=d, infile_path=pl.infile_path,
                                  params=pl.params, system=system, flags=flags, warnings=warns, extra=attrs))
    secs["total"] = time.perf_counter() - t_start
    return summary
