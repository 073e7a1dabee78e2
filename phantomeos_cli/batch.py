"""A whole run: every dump of a folder recomputed, in parallel, resumably, with the run's thermal history.

* :func:`find_dumps`: the dumps of a run folder, oldest first by dump number (Phantom's
  ``prefix_NNNNN``, native or ``.h5``; when both a native dump and its ``.h5`` twin exist, the native
  one only); never ``.in``, ``.ev``, ``.log`` or our own outputs.
* Resumable: every output records what it was made from (:func:`provenance`: the dump's size, mtime
  and a hash of its header, the .in file's hash, the tool's version, every option that changes
  values, and the EOS tables seen and read) in its HDF5 attribute ``provenance`` (or, for
  ``--format phantom`` copies, a sidecar ``NAME.eos.json``, removed before the copy is rewritten).
  A rerun skips outputs whose record matches (:func:`up_to_date`) and counts them; ``force`` redoes
  everything.
* Parallel: ``jobs`` worker processes, a dump per worker (memory: ``jobs`` dumps in flight, each
  bounded by its chunk); or a dask.distributed cluster (``scheduler``: an address, or 'local' for a
  LocalCluster on this machine), which runs the same task per dump and sends back the same
  summaries.
* The run's thermal history: ``phantom-eos-run.csv`` (:data:`HISTORY_NAME`) in the output folder,
  one row per dump (time, N, and for T, P, cs: min, median, max, mass-weighted mean, non-finite and
  flagged counts), rewritten atomically after every dump, so it is consistent after an
  interruption and equal, row for row, to a clean run's after a resumed one.
* Nothing lost: outputs are atomic; a dump that fails never stops the batch; Ctrl-C or SIGTERM stop
  the workers, which remove their temporary files.

:func:`recompute_run` is the Python entry point; ``phantom-eos recompute RUN_DIR`` calls it.
"""
from __future__ import annotations

import json
import os
import time
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from .errors import OutputError, ParameterError, PhantomEOSError, one_line
from .executors import install_handlers, main_not_reimported, restore_handlers, run_dask, run_processes
from .history import (
    HISTORY_COLUMNS,
    HISTORY_NAME,
    HISTORY_QUANTITIES,
    derived_history,
    history_row,
    read_history,
    write_history,
)
from .io.atomic import Interrupted, clear_stop, raise_if_stopped
from .io.text import safe_text
from .run_files import (
    RunDumps,
    expand_paths,
    find_dumps,
    forget_record,
    history_from_output,
    provenance,
    sidecar_path,
    sidecar_record,
    tables_fingerprint,
    tables_read_since,
    up_to_date,
)

if TYPE_CHECKING:
    from .pipeline import DumpSummary

#: importable from here as before (the run history and the run's files have modules of their own)
__all__ = ["HISTORY_COLUMNS", "HISTORY_NAME", "DumpOutcome", "Interrupted", "RunDumps", "RunReport", "find_dumps",
           "process_dump", "provenance", "read_history", "recompute_run", "summary_line", "up_to_date",
           "write_history"]


@dataclass
class DumpOutcome:
    """What one dump's task gives back (:func:`process_dump`): plain data, never an exception and no
    terminal text (the caller words it: :func:`summary_line`, :func:`profile_line`)."""

    dump: str
    out: str | None = None
    status: str = "failed"  # 'done', 'skipped' or 'failed'
    error: str | None = None  # one line, when failed
    warnings: list = field(default_factory=list)
    history: dict | None = None  # the run-summary row
    n: int = 0  # particles evaluated
    seconds: float = 0.0  # wall time of the task
    flags: dict = field(default_factory=dict)  # {reason: count}
    ieos: int | None = None
    eos_name: str = ""
    n_rows: int = 0  # particles in the file
    selection: str | None = None
    temperature_range: tuple | None = None  # (min, max) K of the finite temperatures
    split: dict = field(default_factory=dict)  # seconds: read, density, eos (thread-seconds), write, total
    stored: dict = field(default_factory=dict)  # stored-vs-recomputed report
    tags: dict = field(default_factory=dict)  # --format phantom: {quantity: array tag written}
    widths: dict = field(default_factory=dict)  # {compute threads: chunks evaluated on that many}

    @property
    def name(self) -> str:
        return Path(self.dump).name

    @property
    def particles_per_second(self) -> float:
        t = self.split.get("total", 0.0)
        return self.n / t if t > 0 else float("nan")


def _lost(task: Mapping, error: str) -> DumpOutcome:
    """The outcome of a task whose worker was lost (killed, or a dask task that failed)."""
    return DumpOutcome(dump=str(task["dump"]), error=error)


def process_dump(task: Mapping) -> DumpOutcome:
    """Recompute one dump (a task of :func:`recompute_run`): a :class:`DumpOutcome` back, never an
    exception.

    task: ``dump``, ``out`` (path), ``options`` (infile, overrides, quantities, system, fmt, tables,
    strict, chunk, threads, force)."""
    from .pipeline import plan, recompute_to_file

    dump, out, opt = Path(task["dump"]), Path(task["out"]), dict(task["options"])
    res = DumpOutcome(dump=str(dump), out=str(out))
    t0 = time.perf_counter()
    try:
        _check_identity(task)
        pl = plan(dump, infile=opt.get("infile"), overrides=opt.get("overrides"), quantities=opt.get("quantities"),
                  tables=opt.get("tables"), strict=bool(opt.get("strict")), select=opt.get("select"))
        prov = provenance(dump, pl.infile_path, opt, pl.dump.layout)  # the layout plan() scanned
        if pl.model.needs_tables:  # which tables the search sees: another set of tables is another output
            prov["tables_seen"] = tables_fingerprint(opt.get("tables"), dump.parent)
        if not opt.get("force") and up_to_date(out, opt.get("fmt", "h5"), prov):
            res.status = "skipped"
            res.history = history_from_output(out, opt.get("fmt", "h5"))
            return res
        attrs = {"provenance": json.dumps(prov)}
        from .io.atomic import READ_LOG

        mark = len(READ_LOG)
        if opt.get("fmt", "h5") != "h5":
            forget_record(out)  # the old record goes before the copy changes (a kill between renames)
        s = recompute_to_file(pl.dump, out, fmt=opt.get("fmt", "h5"), system=opt.get("system", "code"),
                              chunk=int(opt.get("chunk") or 0) or None or _default_chunk(),
                              threads=opt.get("threads"),
                              stats=(tuple(HISTORY_QUANTITIES) + derived_history(pl.quantities)
                                     if opt.get("history", True) else ("temperature",)),
                              with_median=bool(opt.get("history", True)),
                              extra_attrs=attrs, plan_=pl,
                              summary_attrs=lambda s: {"history_row": json.dumps(history_row(s), sort_keys=True),
                                                       "provenance": json.dumps({**prov, **_tables_read(mark)})})
        row = history_row(s)
        if opt.get("fmt", "h5") != "h5":  # a copy or sidecar has no attributes: what it was made from goes beside it
            from .io.atomic import write_file_atomically

            try:
                write_file_atomically(sidecar_path(out), sidecar_record(out, {**prov, **_tables_read(mark)}, row),
                                      [dump])
            except BaseException:  # a copy without its record is no output: the dump failed, leave nothing
                try:
                    os.unlink(out)
                except OSError:
                    pass
                raise
        t = s.stats.get("temperature")
        res.status, res.warnings, res.history, res.n, res.flags = "done", s.warnings, row, s.n, s.flags
        res.ieos, res.eos_name, res.n_rows, res.selection = s.ieos, s.eos_name, s.n_rows, s.selection
        res.temperature_range = (t.min, t.max) if t is not None and t.n_finite else None
        res.split, res.stored, res.tags, res.out = dict(s.seconds), s.stored, s.tags, str(s.out)
        res.widths = dict(s.widths)
    except PhantomEOSError as exc:
        res.error = one_line(str(exc) if str(exc) else f"{dump}: {type(exc).__name__}")
    except MemoryError:
        res.error = one_line(f"{dump}: out of memory while recomputing (the dump needs more memory than is free; "
                                f"use a smaller --chunk or fewer --threads, and in a batch fewer -j)")
    except OSError as exc:
        # not one of ours (those are PhantomEOSErrors): say which file and which stage
        where = getattr(exc, "filename", None)
        stage = "writing" if where is not None and Path(where) == out else "reading or writing"
        res.error = one_line(f"{dump}: {stage} {where or 'a file'} failed: {exc.strerror or exc}")
    except Exception as exc:  # noqa: BLE001 - one bad dump must never stop a batch
        res.error = one_line(f"{dump}: internal error, please report: {type(exc).__name__}: {exc}")
        if os.environ.get("PHANTOM_EOS_DEBUG", "") not in ("", "0"):
            import traceback

            traceback.print_exc()
    finally:
        res.seconds = time.perf_counter() - t0
    return res


def _tables_read(mark: int) -> dict:
    """{'tables_read': the EOS tables read since ``mark``} for the output's record (nothing if none)."""
    read = tables_read_since(mark)
    return {"tables_read": read} if read else {}


def _default_chunk() -> int:
    from .pipeline import DEFAULT_CHUNK

    return DEFAULT_CHUNK


def summary_line(s: DumpOutcome | DumpSummary) -> str:
    """One line per dump: name, ieos, particles, output, temperature range."""
    if s.selection is not None:
        which = f"{s.n} of {s.n_rows} particles (selected by {s.selection!r}, gas with h > 0)"
    elif s.n_rows != s.n:
        which = f"{s.n} of {s.n_rows} particles (the others are not gas, or have h <= 0)"
    else:
        which = f"{s.n} particles"
    parts = [f"{Path(s.dump).name}: ieos {s.ieos} ({s.eos_name}), {which} -> {s.out}"]
    t = s.temperature_range if isinstance(s, DumpOutcome) else (
        (s.stats["temperature"].min, s.stats["temperature"].max)
        if "temperature" in s.stats and s.stats["temperature"].n_finite else None)
    if t is not None:
        parts.append(f"T {t[0]:.4g}..{t[1]:.4g} K")
    return "; ".join(parts)


def profile_line(r: DumpOutcome) -> str:
    """One line of where a dump's time went (``--profile``)."""
    from .pipeline import split_text

    return split_text(r.name, r.split, r.n, r.widths)



# ----------------------------------------------------------------------------------- the run
@dataclass
class RunReport:
    """What :func:`recompute_run` did: counts, failures, the history's path, and if it was stopped."""

    total: int
    done: list = field(default_factory=list)
    skipped: list = field(default_factory=list)
    failed: list = field(default_factory=list)  # (dump name, one-line error)
    history: Path | None = None
    interrupted: str | None = None  # 'SIGINT' / 'SIGTERM' when stopped
    warnings: dict = field(default_factory=dict)  # {warning text with the dump name taken out: count}
    #: {generic warning text: the first dump's own text} (a warning of one dump is shown with its name)
    warning_examples: dict = field(default_factory=dict)
    history_written: bool = False  # the run summary was written at least once by this run
    particles: int = 0
    seconds: float = 0.0

    @property
    def left(self) -> int:
        return self.total - len(self.done) - len(self.skipped) - len(self.failed)


def _existing_rows(report: RunReport) -> dict:
    """{dump name: row} of the run summary already at ``report.history`` (empty if none, or unreadable:
    then said, and rewritten with this run's dumps)."""
    if report.history is None or not report.history.is_file():
        return {}
    try:
        return {r["dump"]: r for r in read_history(report.history)}
    except PhantomEOSError as exc:
        report.warnings[f"run summary {report.history} could not be read ({one_line(str(exc))}); it is rewritten "
                        f"with this run's dumps"] = 1
        return {}


def _check_identity(task: Mapping) -> None:
    """On a (dask) worker: the dump at the task's path is the file the run was given (same size and
    mtime), not another file of the same name in the worker's view of the storage."""
    ident = task.get("dump_identity")
    if ident is None:
        return
    from .errors import DumpReadError

    try:
        st = os.stat(task["dump"])
    except OSError as exc:
        raise DumpReadError(f"{task['dump']}: the worker cannot see this file ({exc.strerror or exc}); the workers "
                            f"need the same shared storage at the same path") from None
    if (st.st_size, st.st_mtime_ns) != tuple(ident):
        raise DumpReadError(f"{task['dump']}: the worker sees another file at this path (size {st.st_size} bytes, "
                            f"not {ident[0]}); the workers need the same shared storage at the same path")


def _refuse_shared_targets(tasks: list) -> None:
    """Two dumps whose outputs would be the same file (A/disc_00000 and B/disc_00000 into one -o folder:
    '4 recomputed', 2 files, B's rows twice) are refused before any work."""
    seen: dict = {}
    for t in tasks:
        key = os.path.normcase(os.path.abspath(t["out"]))
        if key in seen and os.path.abspath(seen[key]) != os.path.abspath(t["dump"]):
            raise OutputError(f"{t['out']}: both {seen[key]} and {t['dump']} would be written there (same dump name "
                              f"in two folders); recompute each folder with its own -o")
        seen.setdefault(key, t["dump"])


def _absolute_task_paths(tasks: list) -> None:
    """Dumps, outputs, the .in and --tables as absolute paths, with the dump's size and mtime for the
    worker to check that it reads the file meant (relative paths were resolved in each worker's own
    folder: other files read, outputs written outside -o)."""
    for t in tasks:
        t["dump"] = os.path.abspath(t["dump"])
        t["out"] = os.path.abspath(t["out"])
        opt = t["options"] = dict(t["options"])
        for k in ("infile", "tables"):
            if isinstance(opt.get(k), (str, os.PathLike)):
                opt[k] = os.path.abspath(opt[k])
        try:
            st = os.stat(t["dump"])
            t["dump_identity"] = (st.st_size, st.st_mtime_ns)
        except OSError:
            pass


def too_many_jobs(jobs: int, cores: int) -> str:
    """The message of a -j above the cores this process may use (-j 20 on 2 cores started 20 workers, 2.6 GB)."""
    return (f"-j {jobs}: this process may use {cores} core(s); running {cores} worker process(es) (more would only "
            f"share the cores and multiply the memory)")


def _generic_warning(text: str, dump: Path) -> str:
    return text.replace(str(dump), "DUMP").replace(dump.name, "DUMP")


def recompute_run(paths: str | os.PathLike | Iterable[str | os.PathLike], output: str | os.PathLike | None = None, *,
                  jobs: int | None = None, scheduler: str | None = None,
                  force: bool = False, history: bool = True, on_result: Callable[[DumpOutcome], None] | None = None,
                  on_start: Callable[[int], None] | None = None, **options: Any) -> RunReport:
    """Recompute every dump of ``paths`` (run folders and/or dump files); see the module docstring.

    ``output``: a folder for the outputs (default: beside each dump); ``jobs``: worker processes
    (default: the cores available; 1 runs in this process); ``scheduler``: a dask.distributed
    address or 'local'; ``force``: redo up-to-date outputs; ``history``: write the run summary CSV;
    ``on_result``: called in this process with each dump's :class:`DumpOutcome` as it arrives (progress);
    ``on_start``: called with the number of dumps once they are known;
    ``options``: infile, overrides, quantities, system ('code'/'cgs'), fmt ('h5'/'splash'/'phantom'), tables,
    strict, chunk, threads (per worker).  Returns a :class:`RunReport`; never raises for a bad dump.
    """
    from . import parallel
    from .io.atomic import remove_stale_temporaries
    from .io.write_h5 import SUFFIXES, output_path_for

    if scheduler:
        from .executors import check_scheduler_address

        check_scheduler_address(scheduler)  # at once: a bad address waited 20 s or failed inside dask
    fmt = options.get("fmt", "h5")
    if fmt not in SUFFIXES:
        raise ParameterError(f"--format {fmt!r}: choose h5, splash or phantom")
    if isinstance(paths, (str, os.PathLike)):
        paths = [paths]  # one folder or dump, not the characters of its name
    found = expand_paths(paths)  # the rule every command follows (io/discover.py)
    dumps, folders = found.dumps, found.folders
    many = len(dumps) > 1
    out_dir = None
    if output is not None:
        out = Path(output)
        if many and out.exists() and not out.is_dir():
            raise OutputError(f"{out}: several dumps need an output folder, not a file; give a folder (it is "
                              f"created), e.g. -o eos/")
        if many or str(output).endswith(("/", os.sep)) or out.is_dir():
            out.mkdir(parents=True, exist_ok=True)
            out_dir = out
    tasks = []
    for d in dumps:
        target = output_path_for(d, out_dir if out_dir is not None else (Path(output) if output else None), many,
                                 SUFFIXES[fmt])
        tasks.append({"dump": str(d), "out": str(target),
                      "options": {**options, "fmt": fmt, "force": force, "history": history}})
    _refuse_shared_targets(tasks)
    if scheduler:  # workers have their own working directory: every path absolute, and the dump identified
        _absolute_task_paths(tasks)
    report = RunReport(total=len(tasks))
    if found.twin_warning():
        report.warnings[found.twin_warning()] = 1
    hist_dir = out_dir or (folders[0] if len(folders) == 1 and not output else None)
    if hist_dir is None and len({Path(t['out']).parent for t in tasks}) == 1 and many:
        hist_dir = Path(tasks[0]["out"]).parent
    report.history = hist_dir / HISTORY_NAME if (history and many and hist_dir is not None) else None
    if history and not many and tasks and (Path(tasks[0]["out"]).parent / HISTORY_NAME).is_file():
        report.history = Path(tasks[0]["out"]).parent / HISTORY_NAME  # one dump of a run: its row is updated
    base_rows = _existing_rows(report)
    for folder in {Path(t["out"]).parent for t in tasks}:
        stale = remove_stale_temporaries(folder)
        if stale:
            report.warnings[f"removed {len(stale)} stale temporary file(s) of an earlier killed run in {folder}"] = 1
    rows: dict = {}
    t0 = time.perf_counter()

    def take(res: DumpOutcome) -> None:
        name = res.name
        if res.status == "done":
            report.done.append(name)
            report.particles += res.n
        elif res.status == "skipped":
            report.skipped.append(name)
        else:
            report.failed.append((name, res.error))
        for w in res.warnings:
            g = _generic_warning(w, Path(res.dump))
            report.warnings[g] = report.warnings.get(g, 0) + 1
            report.warning_examples.setdefault(g, w)
        if res.history is not None:
            rows[name] = res.history
            if report.history is not None:
                try:
                    merged = dict(base_rows)  # the summary's other dumps are kept; this run's rows replace theirs
                    merged.update((safe_text(Path(t["dump"]).name), rows[Path(t["dump"]).name]) for t in tasks
                                  if Path(t["dump"]).name in rows)
                    write_history(report.history, [merged[k] for k in sorted(merged)])
                    report.history_written = True
                except PhantomEOSError as exc:  # a full disk: the outputs matter more than their summary
                    report.warnings[f"run summary not updated: {one_line(str(exc))}"] = 1
        if on_result is not None:
            on_result(res)
        raise_if_stopped()  # a stop whose exception was swallowed (e.g. raised inside a __del__)

    if on_start is not None:
        on_start(len(tasks))
    nworkers = parallel.available_cores() if jobs is None else int(jobs)
    if nworkers < 1:
        raise ParameterError(f"-j {jobs}: give a number of worker processes >= 1")
    cores = parallel.available_cores()
    if jobs is not None and nworkers > cores and not scheduler:
        report.warnings[too_many_jobs(nworkers, cores)] = 1
        nworkers = cores
    nworkers = min(nworkers, max(len(tasks), 1))
    clear_stop()
    old = install_handlers()
    try:
        if scheduler:
            with main_not_reimported():
                run_dask(tasks, scheduler, take, process_dump, _lost)
        elif nworkers == 1:
            for t in tasks:
                take(process_dump(t))
        else:
            with main_not_reimported():
                run_processes(tasks, nworkers, take, process_dump, _lost)
    except Interrupted as exc:
        report.interrupted = exc.signame
    finally:
        restore_handlers(old)
        from .io.atomic import remove_live_temporaries, stop_requested

        remove_live_temporaries()
        report.interrupted = report.interrupted or stop_requested()
        clear_stop()
    report.seconds = time.perf_counter() - t0
    return report
