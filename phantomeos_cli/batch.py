"""A whole run: every dump of a folder recomputed, in parallel, resumably, with the run's thermal history.

* :func:`find_dumps`: the dumps of a run folder, oldest first by dump number (Phantom's
  ``prefix_NNNNN``, native or ``.h5``; when both a native dump and its ``.h5`` twin exist, the native
  one only); never ``.in``, ``.ev``, ``.log`` or our own outputs.
* Resumable: every output records what it was made from (:func:`provenance`: the dump's size, mtime
  and a hash of its header, the .in file's hash, the tool's version and every option that changes
  values) in its HDF5 attribute ``provenance`` (or, for ``--format phantom`` copies, a sidecar
  ``NAME.eos.json``).  A rerun skips outputs whose record matches (:func:`up_to_date`) and counts
  them; ``force`` redoes everything.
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

import contextlib
import csv
import hashlib
import io
import json
import math
import os
import signal
import time
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

from . import __version__
from .errors import OutputError, ParameterError, PhantomEOSError, one_line
from .io.atomic import Interrupted, clear_stop, raise_if_stopped, request_stop  # noqa: F401 - Interrupted re-exported
from .io.discover import DUMP_NAME, RunDumps, expand_paths, find_dumps  # noqa: F401 - re-exported (one rule: io.discover)

if TYPE_CHECKING:
    from .pipeline import DumpSummary

HISTORY_NAME = "phantom-eos-run.csv"
#: statistics per dump in the history, and the quantities they are of
HISTORY_QUANTITIES = {"temperature": "T", "pressure": "P", "sound_speed": "cs"}
HISTORY_STATS = ("min", "median", "max", "mean_mw", "n_nonfinite", "n_flagged")


# ----------------------------------------------------------------------------------- provenance
#: options that change the values written (anything else, e.g. threads or chunk, does not)
VALUE_OPTIONS = ("overrides", "quantities", "system", "fmt", "tables", "strict", "select")


def header_hash(path: Path) -> str:
    """sha256 of the part of the dump before the particle arrays (native: every header record;
    HDF5: the /header group's values), so an edited header counts as a changed dump."""
    path = Path(path)
    from .io.files import open_regular

    h = hashlib.sha256()
    with open_regular(path) as fh:
        magic = fh.read(8)
    if magic.startswith(b"\x89HDF\r\n\x1a\n"):
        from .io.hdf5 import _open, h5_errors

        with _open(path) as f, h5_errors(path, "the header"):
            g = f.get("header")
            for k in sorted(g.keys()) if g is not None else ():
                v = g[k][()]
                h.update(k.encode())
                h.update(repr(v.tolist() if hasattr(v, "tolist") else v).encode())
        return h.hexdigest()
    from .io.native import scan

    layout = scan(path)
    with open_regular(path) as fh:
        h.update(fh.read(layout.nblocks_offset))
    return h.hexdigest()


def _file_hash(path) -> str | None:
    if path is None:
        return None
    from .io.files import open_regular

    try:
        with open_regular(path, "parameter (.in)") as fh:
            return hashlib.sha256(fh.read()).hexdigest()
    except OSError:
        return None


def provenance(dump: Path, infile_path: str | os.PathLike | None, options: Mapping) -> dict:
    """What an output is made from: the dump (size, mtime, header hash), the .in file (hash), the
    tool's version and the options that change values."""
    st = os.stat(dump)
    return {"dump": Path(dump).name, "size": st.st_size, "mtime_ns": st.st_mtime_ns,
            "header_sha256": header_hash(dump), "infile": str(infile_path) if infile_path else None,
            "infile_sha256": _file_hash(infile_path), "phantom_eos_version": __version__,
            "options": {k: options.get(k) for k in VALUE_OPTIONS}}


def _stored_provenance(out: Path, fmt: str) -> dict | None:
    try:
        if fmt != "h5":
            side = json.loads(sidecar_path(out).read_text())
            side.pop("history", None)
            return side
        import h5py

        with h5py.File(out, "r") as f:
            raw = f.attrs.get("provenance")
        return json.loads(raw) if raw is not None else None
    except Exception:  # noqa: BLE001 - an unreadable output is simply not up to date
        return None


def sidecar_path(out: Path) -> Path:
    return Path(out).with_name(Path(out).name + ".json")


def up_to_date(out: Path, fmt: str, prov: Mapping) -> bool:
    """Does ``out`` exist and record exactly ``prov`` (the same dump, .in file, version and options)?"""
    if not Path(out).is_file():
        return False
    return _stored_provenance(Path(out), fmt) == json.loads(json.dumps(prov))


# ----------------------------------------------------------------------------------- one dump
def _jsonable(x):
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def process_dump(task: Mapping) -> dict:
    """Recompute one dump (a task of :func:`recompute_run`): a plain dict back, never an exception.

    task: ``dump``, ``out`` (path), ``options`` (infile, overrides, quantities, system, fmt, tables,
    strict, chunk, threads, force).  Result: ``status`` ('done', 'skipped' or 'failed'), ``error``
    (one line), ``warnings``, ``history`` (the run-summary row), ``n``, ``seconds``."""
    from .pipeline import plan, recompute_to_file

    dump, out, opt = Path(task["dump"]), Path(task["out"]), dict(task["options"])
    res = {"dump": str(dump), "out": str(out), "status": "failed", "error": None, "warnings": [],
           "history": None, "n": 0, "seconds": 0.0, "flags": {}}
    t0 = time.perf_counter()
    try:
        pl = plan(dump, infile=opt.get("infile"), overrides=opt.get("overrides"), quantities=opt.get("quantities"),
                  tables=opt.get("tables"), strict=bool(opt.get("strict")), select=opt.get("select"))
        prov = provenance(dump, pl.infile_path, opt)
        if not opt.get("force") and up_to_date(out, opt.get("fmt", "h5"), prov):
            res["status"] = "skipped"
            res["history"] = _history_from_output(out, opt.get("fmt", "h5"))
            return res
        attrs = {"provenance": json.dumps(prov)}
        s = recompute_to_file(pl.dump, out, fmt=opt.get("fmt", "h5"), system=opt.get("system", "code"),
                              chunk=int(opt.get("chunk") or 0) or None or _default_chunk(),
                              threads=opt.get("threads"), stats=tuple(HISTORY_QUANTITIES) if opt.get("history", True)
                              else ("temperature",), with_median=bool(opt.get("history", True)),
                              extra_attrs=attrs, plan_=pl,
                              summary_attrs=lambda s: {"history_row": json.dumps(history_row(s), sort_keys=True)})
        row = history_row(s)
        if opt.get("fmt", "h5") != "h5":  # a copy or sidecar has no attributes: what it was made from goes beside it
            from .io.atomic import write_file_atomically

            try:
                write_file_atomically(sidecar_path(out), json.dumps({**prov, "history": row}, sort_keys=True).encode(),
                                      [dump])
            except BaseException:  # a copy without its record is no output: the dump failed, leave nothing
                try:
                    os.unlink(out)
                except OSError:
                    pass
                raise
        from .analysis.stored import summary_line as stored_line

        res.update(status="done", warnings=s.warnings, history=row, n=s.n, flags=s.flags,
                   summary_line=summary_line(s), profile=s.profile_line(), stored_line=stored_line(s.stored),
                   tags=s.tags)
    except PhantomEOSError as exc:
        res["error"] = one_line(str(exc) if str(exc) else f"{dump}: {type(exc).__name__}")
    except MemoryError:
        res["error"] = one_line(f"{dump}: out of memory while recomputing (the dump needs more memory than is free; "
                                f"use a smaller --chunk or fewer --threads, and in a batch fewer -j)")
    except OSError as exc:
        # not one of ours (those are PhantomEOSErrors): say which file and which stage
        where = getattr(exc, "filename", None)
        stage = "writing" if where is not None and Path(where) == out else "reading or writing"
        res["error"] = one_line(f"{dump}: {stage} {where or 'a file'} failed: {exc.strerror or exc}")
    except Exception as exc:  # noqa: BLE001 - one bad dump must never stop a batch
        res["error"] = one_line(f"{dump}: internal error, please report: {type(exc).__name__}: {exc}")
        if os.environ.get("PHANTOM_EOS_DEBUG", "") not in ("", "0"):
            import traceback

            traceback.print_exc()
    finally:
        res["seconds"] = time.perf_counter() - t0
    return res


def _default_chunk() -> int:
    from .pipeline import DEFAULT_CHUNK

    return DEFAULT_CHUNK


def _history_from_output(out: Path, fmt: str) -> dict | None:
    try:
        if fmt != "h5":
            return json.loads(sidecar_path(out).read_text()).get("history")
        import h5py

        with h5py.File(out, "r") as f:
            raw = f.attrs.get("history_row")
        return json.loads(raw) if raw is not None else None
    except Exception:  # noqa: BLE001
        return None


def summary_line(s: DumpSummary) -> str:
    """One line per dump: name, ieos, particles, output, temperature range."""
    if s.selection is not None:
        which = f"{s.n} of {s.n_rows} particles (selected by {s.selection!r}, gas with h > 0)"
    elif s.n_rows != s.n:
        which = f"{s.n} of {s.n_rows} particles (the others are not gas, or have h <= 0)"
    else:
        which = f"{s.n} particles"
    parts = [f"{s.dump.name}: ieos {s.ieos} ({s.eos_name}), {which} -> {s.out}"]
    t = s.stats.get("temperature")
    if t is not None and t.n_finite:
        parts.append(f"T {t.min:.4g}..{t.max:.4g} K")
    return "; ".join(parts)


def history_row(s: DumpSummary) -> dict:
    """The run-summary row of one dump (see :data:`HISTORY_QUANTITIES`)."""
    from .analysis.display import time_unit

    tu = time_unit(s.units)  # the unit plots and checks show times in, chosen from utime for the whole run
    tval, tunit = (s.time * tu.factor if math.isfinite(s.time) else math.nan), tu.name
    row = {"dump": s.dump.name, "time_code": _jsonable(s.time), "time": _jsonable(tval), "time_unit": tunit,
           "udist": float(s.units.udist), "umass": float(s.units.umass), "utime": float(s.units.utime),
           "ieos": s.ieos, "n": s.n}
    n_flagged = sum(s.flags.values())
    for q, short in HISTORY_QUANTITIES.items():
        st = s.stats.get(q)
        if st is None:
            for k in HISTORY_STATS:
                row[f"{short}_{k}"] = None
            continue
        d = st.as_dict()
        row[f"{short}_min"] = d["min"]
        row[f"{short}_median"] = d["median"]
        row[f"{short}_max"] = d["max"]
        row[f"{short}_mean_mw"] = d["mean_mass_weighted"]
        row[f"{short}_n_nonfinite"] = st.n_nonfinite
        row[f"{short}_n_flagged"] = n_flagged
        if short == "T":
            row["T_p16"] = _jsonable(st.quantile(0.16)) if st.n_finite else None
            row["T_p84"] = _jsonable(st.quantile(0.84)) if st.n_finite else None
    return row


HISTORY_COLUMNS = (["dump", "time_code", "time", "time_unit", "udist", "umass", "utime", "ieos", "n"]
                   + [f"{short}_{k}" for short in HISTORY_QUANTITIES.values() for k in HISTORY_STATS]
                   + ["T_p16", "T_p84"])


def write_history(path: Path, rows: Iterable[dict]) -> None:
    """The run summary CSV, atomically (rows in dump order, numbers with 17 significant digits)."""
    from .io.atomic import write_file_atomically

    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(HISTORY_COLUMNS)
    for r in rows:
        w.writerow(["" if r.get(c) is None else (repr(float(r[c])) if isinstance(r[c], float) else r[c])
                    for c in HISTORY_COLUMNS])
    write_file_atomically(path, buf.getvalue().encode(), [], option="the run folder")


def read_history(path: Path) -> list[dict]:
    """Rows of a run summary CSV as dicts of numbers (empty cells None)."""
    out = []
    with open(path, newline="") as fh:
        for r in csv.DictReader(fh):
            row = {}
            for k, v in r.items():
                if k in ("dump", "time_unit"):
                    row[k] = v
                elif v == "":
                    row[k] = None
                else:
                    row[k] = int(v) if k in ("ieos", "n") or k.endswith(("n_nonfinite", "n_flagged")) else float(v)
            out.append(row)
    return out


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
    particles: int = 0
    seconds: float = 0.0

    @property
    def left(self) -> int:
        return self.total - len(self.done) - len(self.skipped) - len(self.failed)


def _generic_warning(text: str, dump: Path) -> str:
    return text.replace(str(dump), "DUMP").replace(dump.name, "DUMP")


def _worker_init() -> None:
    """In each worker process: SIGTERM removes our temporary files and exits; SIGINT is the parent's
    to handle (the parent stops the workers)."""
    def on_term(signum, frame):
        from .io.atomic import remove_live_temporaries

        remove_live_temporaries()
        os._exit(128 + signum)

    signal.signal(signal.SIGTERM, on_term)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if os.environ.get("PHANTOM_EOS_DEBUG", "") in ("", "0"):
        from .io.atomic import install_unraisable_hook

        install_unraisable_hook()


def recompute_run(paths: str | os.PathLike | Iterable[str | os.PathLike], output: str | os.PathLike | None = None, *,
                  jobs: int | None = None, scheduler: str | None = None,
                  force: bool = False, history: bool = True, on_result: Callable[[dict], None] | None = None,
                  on_start: Callable[[int], None] | None = None, **options: Any) -> RunReport:
    """Recompute every dump of ``paths`` (run folders and/or dump files); see the module docstring.

    ``output``: a folder for the outputs (default: beside each dump); ``jobs``: worker processes
    (default: the cores available; 1 runs in this process); ``scheduler``: a dask.distributed
    address or 'local'; ``force``: redo up-to-date outputs; ``history``: write the run summary CSV;
    ``on_result``: called in this process with each dump's result dict as it arrives (progress);
    ``on_start``: called with the number of dumps once they are known;
    ``options``: infile, overrides, quantities, system ('code'/'cgs'), fmt ('h5'/'phantom'), tables,
    strict, chunk, threads (per worker).  Returns a :class:`RunReport`; never raises for a bad dump.
    """
    from . import parallel
    from .io.atomic import remove_stale_temporaries
    from .io.write_h5 import SUFFIXES, output_path_for

    fmt = options.get("fmt", "h5")
    if fmt not in SUFFIXES:
        raise ParameterError(f"--format {fmt!r}: choose h5, splash or phantom")
    if isinstance(paths, (str, os.PathLike)):
        paths = [paths]  # one folder or dump, not the characters of its name
    found = expand_paths(paths)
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
    report = RunReport(total=len(tasks))
    if found.twin_warning():
        report.warnings[found.twin_warning()] = 1
    hist_dir = out_dir or (folders[0] if len(folders) == 1 and not output else None)
    if hist_dir is None and len({Path(t['out']).parent for t in tasks}) == 1 and many:
        hist_dir = Path(tasks[0]["out"]).parent
    report.history = hist_dir / HISTORY_NAME if (history and many and hist_dir is not None) else None
    for folder in {Path(t["out"]).parent for t in tasks}:
        stale = remove_stale_temporaries(folder)
        if stale:
            report.warnings[f"removed {len(stale)} stale temporary file(s) of an earlier killed run in {folder}"] = 1
    rows: dict = {}
    t0 = time.perf_counter()

    def take(res: dict) -> None:
        name = Path(res["dump"]).name
        if res["status"] == "done":
            report.done.append(name)
            report.particles += res.get("n", 0)
        elif res["status"] == "skipped":
            report.skipped.append(name)
        else:
            report.failed.append((name, res["error"]))
        for w in res.get("warnings") or ():
            g = _generic_warning(w, Path(res["dump"]))
            report.warnings[g] = report.warnings.get(g, 0) + 1
        if res.get("history") is not None:
            rows[name] = res["history"]
            if report.history is not None:
                try:
                    write_history(report.history, [rows[Path(t["dump"]).name] for t in tasks
                                                   if Path(t["dump"]).name in rows])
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
    nworkers = min(nworkers, max(len(tasks), 1))
    clear_stop()
    old = _install_handlers()
    try:
        if scheduler:
            with _main_not_reimported():
                _run_dask(tasks, scheduler, take)
        elif nworkers == 1:
            for t in tasks:
                take(process_dump(t))
        else:
            with _main_not_reimported():
                _run_processes(tasks, nworkers, take)
    except Interrupted as exc:
        report.interrupted = exc.signame
    finally:
        _restore_handlers(old)
        from .io.atomic import remove_live_temporaries, stop_requested

        remove_live_temporaries()
        report.interrupted = report.interrupted or stop_requested()
        clear_stop()
    report.seconds = time.perf_counter() - t0
    return report


def _install_handlers():
    """SIGINT and SIGTERM note a stop (see :mod:`phantomeos_cli.io.atomic`): the run raises
    :class:`Interrupted` at its next safe point, so every ``finally`` and atomic write cleans up; a
    second signal raises at once.  Returns the old handlers."""
    import threading

    if threading.current_thread() is not threading.main_thread():
        return None

    def handler(signum, frame):
        name = "SIGINT" if signum == signal.SIGINT else "SIGTERM"
        if request_stop(name) > 1:  # a second signal: stop at once (the entry point then exits hard)
            raise Interrupted(name)

    return {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}


def _restore_handlers(old) -> None:
    if old:
        for s, h in old.items():
            signal.signal(s, h)


@contextlib.contextmanager
def _main_not_reimported() -> Iterator[None]:
    """While worker processes start, hide where the caller's ``__main__`` came from.

    multiprocessing's forkserver and spawn workers (ours, and dask's) import the parent's main
    module first, so a script that calls :func:`recompute_run` without ``if __name__ ==
    "__main__":`` would run again in every worker, and code read from stdin cannot be imported at
    all: either way each worker died and every dump failed.  The workers need nothing from that
    module (their tasks are this module's functions), so they are told there is none to import."""
    import sys

    main = sys.modules.get("__main__")
    if main is None:
        yield
        return
    saved = {k: main.__dict__[k] for k in ("__file__", "__spec__") if k in main.__dict__}
    main.__dict__.pop("__file__", None)
    main.__spec__ = None
    try:
        yield
    finally:
        main.__dict__.pop("__spec__", None)
        main.__dict__.update(saved)


def _run_processes(tasks: list, nworkers: int, take: Callable) -> None:
    import multiprocessing as mp
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    # forkserver: workers are forked from a clean server process (never from this one, which may run
    # threads: the progress bar's), and that server has imported the pipeline already, so a worker
    # starts in milliseconds instead of re-importing numpy, h5py and numba
    ctx = mp.get_context("forkserver")
    ctx.set_forkserver_preload(["phantomeos_cli.pipeline", "phantomeos_cli.batch", "h5py", "phantomeos_cli.warmup"])
    pool = ProcessPoolExecutor(max_workers=nworkers, mp_context=ctx, initializer=_worker_init)
    pending = {}
    it = iter(tasks)
    try:
        for t in it:
            pending[pool.submit(process_dump, t)] = t
            if len(pending) >= nworkers:
                break
        while pending:
            done, _ = wait(pending, timeout=0.25, return_when=FIRST_COMPLETED)
            raise_if_stopped()
            for f in done:
                t = pending.pop(f)
                try:
                    take(f.result())
                except Interrupted:
                    raise
                except Exception as exc:  # noqa: BLE001 - a worker that died (e.g. killed by the OOM killer)
                    take({"dump": t["dump"], "status": "failed", "warnings": [], "history": None,
                          "error": f"{t['dump']}: the worker process died ({type(exc).__name__}: {exc}); "
                                   f"out of memory? retry with fewer -j"})
                nxt = next(it, None)
                if nxt is not None:
                    pending[pool.submit(process_dump, nxt)] = nxt
    except BaseException:
        for f in pending:
            f.cancel()
        procs = list(getattr(pool, "_processes", {}).values())
        for p in procs:  # workers remove their temporary files on SIGTERM
            try:
                p.terminate()
            except Exception:  # noqa: BLE001
                pass
        for p in procs:
            p.join(timeout=10)
        pool.shutdown(wait=False, cancel_futures=True)
        raise
    pool.shutdown(wait=True)


def _run_dask(tasks: list, scheduler: str, take: Callable) -> None:
    try:
        from distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise ParameterError("--scheduler needs dask.distributed: pip install 'phantom-eos[dask]'") from None
    cluster = None
    if scheduler == "local":
        cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None)
        client = Client(cluster)
    else:
        try:
            client = Client(scheduler, timeout="20s")
        except (OSError, TimeoutError) as exc:
            raise ParameterError(f"--scheduler {scheduler}: cannot connect ({exc}); start a dask scheduler there "
                                 f"or use --scheduler local") from None
    futures = []
    try:
        futures = [client.submit(process_dump, t, pure=False, key=f"phantom-eos-{i}-{Path(t['dump']).name}")
                   for i, t in enumerate(tasks)]
        names = {f.key: t["dump"] for f, t in zip(futures, tasks)}
        ac = as_completed(futures)
        while not ac.is_empty():
            batch = ac.next_batch(block=False)
            raise_if_stopped()
            if not batch:
                time.sleep(0.1)
                continue
            for f in batch:
                try:
                    take(f.result())
                except Interrupted:
                    raise
                except Exception as exc:  # noqa: BLE001 - a lost worker
                    dump = names.get(f.key, "?")
                    take({"dump": dump, "status": "failed", "warnings": [], "history": None,
                          "error": one_line(f"{dump}: the dask task failed ({type(exc).__name__}: {exc})")})
    except BaseException:
        client.cancel(futures)
        raise
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
