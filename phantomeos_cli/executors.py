"""How a run's tasks are executed: in worker processes (forked from a forkserver that has imported
the pipeline) or on a dask.distributed cluster; signal handling that turns Ctrl-C/SIGTERM into a clean
stop.  ``work`` is the function run per task (the batch's :func:`~phantomeos_cli.batch.process_dump`);
``take`` is called in this process with each task's outcome, or with ``lost(task, text)`` when the
worker itself was lost."""
from __future__ import annotations

import contextlib
import os
import signal
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from .errors import ParameterError, one_line
from .io.atomic import Interrupted, raise_if_stopped, request_stop


def worker_init() -> None:
    """In each worker process: SIGTERM is a stop at the worker's next safe point (the chunk being
    written; its temporary file is then removed and the task gives back :class:`Stopped`), so a dump
    that was already finished still reports back and is counted; SIGUSR1 (the parent's second step,
    when a worker does not stop in time) removes our temporary files and exits at once; SIGINT is the
    parent's to handle (the parent stops the workers).  The worker is the run's own process: its
    allocator keeps the blocks' memory for reuse (:func:`phantomeos_cli.memory.keep_block_memory`)."""
    from .memory import keep_block_memory

    keep_block_memory()

    def on_term(signum, frame):
        request_stop("SIGTERM")

    def on_exit_now(signum, frame):
        from .io.atomic import remove_live_temporaries

        remove_live_temporaries()
        os._exit(128 + signal.SIGTERM)

    signal.signal(signal.SIGTERM, on_term)
    signal.signal(signal.SIGUSR1, on_exit_now)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if os.environ.get("PHANTOM_EOS_DEBUG", "") in ("", "0"):
        from .io.atomic import install_unraisable_hook

        install_unraisable_hook()


class Stopped:
    """What a worker's task gives back when a stop signal ended it before it finished (picklable)."""

    def __init__(self, signame: str):
        self.signame = signame


def run_in_worker(work: Callable, task: dict) -> Any:
    """``work(task)`` in a worker process: :class:`Stopped` instead of the stop's exception (which
    the parent would take for its own), and the worker's stop forgotten after each task."""
    from .io.atomic import clear_stop

    try:
        return work(task)
    except Interrupted as exc:
        return Stopped(exc.signame)
    finally:
        clear_stop()


def install_handlers() -> dict | None:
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


def restore_handlers(old: dict | None) -> None:
    if old:
        for s, h in old.items():
            signal.signal(s, h)


@contextlib.contextmanager
def main_not_reimported() -> Iterator[None]:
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


#: seconds the workers get, after a stop, to finish the chunk they are on (then SIGUSR1: exit now;
#: then, after as long again, SIGKILL)
STOP_GRACE = 10.0


def _task_temporaries(task: dict) -> list:
    """Our temporary files of a task's output (and its sidecar), for a worker that had to be killed."""
    from .io.atomic import TMP_PATTERN

    out = Path(task["out"])
    try:
        names = os.listdir(out.parent)
    except OSError:
        return []
    return [out.parent / n for n in names if TMP_PATTERN.match(n)
            and (n.startswith(f".{out.name}.phantom-eos-") or n.startswith(f".{out.name}.json.phantom-eos-"))]


def _workers(pool) -> list:
    """The pool's worker processes (none once the pool has been shut down or found broken)."""
    return list((getattr(pool, "_processes", None) or {}).values())


def _signal_all(procs: list, signum: int) -> None:
    for p in procs:
        try:
            if p.is_alive():
                os.kill(p.pid, signum)
        except (OSError, ValueError):
            pass


def _end_workers(pool, procs: list, running: list, grace: float) -> None:
    """Workers that did not stop: SIGUSR1 (they remove their temporary files and exit), then SIGKILL
    (their tasks' temporary files are removed here); then the pool is shut down and joined, so its
    queues' semaphores are released (a pool left running leaked them: 'resource_tracker: 5 leaked
    semaphore objects')."""
    _signal_all(procs, signal.SIGUSR1)
    deadline = time.monotonic() + grace
    for p in procs:
        p.join(timeout=max(0.0, deadline - time.monotonic()))
    alive = [p for p in procs if p.is_alive()]
    for p in alive:
        p.kill()
        p.join(timeout=5)
    if alive:
        for t in running:
            for tmp in _task_temporaries(t):
                try:
                    os.unlink(tmp)
                except OSError:
                    pass
    pool.shutdown(wait=True, cancel_futures=True)


def _start_forkserver() -> None:
    """Start multiprocessing's forkserver (if it is not running yet) with SIGTERM ignored in it.

    A SIGTERM to the process group (``timeout``, service managers) used to kill the forkserver too;
    the pool then read every worker as dead (exit code 255) while the workers, which now finish their
    chunk on SIGTERM, lived on as orphans waiting for tasks, holding the run's stdout and stderr open.
    The forkserver ends anyway when this process does; its workers set their own SIGTERM handler
    (:func:`worker_init`).  SIGTERM is blocked here meanwhile, so one sent to this process in that
    moment is delivered afterwards, not lost."""
    import threading
    from multiprocessing import forkserver

    if threading.current_thread() is not threading.main_thread():
        forkserver.ensure_running()
        return
    old_mask = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGTERM})
    old = signal.signal(signal.SIGTERM, signal.SIG_IGN)  # (a blocked signal is kept pending, not ignored)
    try:
        forkserver.ensure_running()
    finally:
        signal.signal(signal.SIGTERM, old)
        signal.pthread_sigmask(signal.SIG_SETMASK, old_mask)


def _own_stop_follows(wait: float = 1.0) -> bool:
    """A worker said it was stopped by a signal: did the signal go to the whole process group (this
    process gets its own within moments), or to the worker alone?"""
    from .io.atomic import stop_requested

    end = time.monotonic() + wait
    while stop_requested() is None and time.monotonic() < end:
        time.sleep(0.01)
    return stop_requested() is not None


def run_processes(tasks: list, nworkers: int, take: Callable, work: Callable, lost: Callable) -> None:
    """``work`` of each task in ``nworkers`` processes; ``take`` of each outcome in this process.

    A stop signal (first SIGINT/SIGTERM): no task is started any more, the running workers get
    SIGTERM and stop after the chunk they are on, and every task that finished meanwhile is still
    taken, so the counts and the run summary agree with the outputs on disk ('16 done' with 17
    complete outputs and 16 rows, before); then :class:`Interrupted`.  A second signal, or workers
    that do not stop within :data:`STOP_GRACE` s, end the workers at once."""
    import multiprocessing as mp
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    from .io.atomic import stop_count, stop_requested

    # forkserver: workers are forked from a clean server process (never from this one, which may run
    # threads: the progress bar's), and that server has imported the pipeline already, so a worker
    # starts in milliseconds instead of re-importing numpy, h5py and numba
    ctx = mp.get_context("forkserver")
    ctx.set_forkserver_preload(["phantomeos_cli.pipeline", "phantomeos_cli.batch", "h5py", "phantomeos_cli.warmup"])
    _start_forkserver()
    pool = ProcessPoolExecutor(max_workers=nworkers, mp_context=ctx, initializer=worker_init)
    pending: dict = {}
    it = iter(tasks)
    stopping_since = None

    def take_one(res) -> None:
        try:
            take(res)
        except Interrupted:
            if stop_count() > 1:
                raise  # a second signal: stop at once
            # the first: the stop is handled by the loop (the results in flight are still taken)

    def submit_next() -> None:
        nxt = next(it, None)
        if nxt is not None:
            pending[pool.submit(run_in_worker, work, nxt)] = nxt

    try:
        for _ in range(nworkers):
            submit_next()
        while pending:
            if stop_requested() and stopping_since is None:
                stopping_since = time.monotonic()
                if stop_count() > 1:
                    raise Interrupted(stop_requested())
                for f in pending:
                    f.cancel()  # (only a task not yet handed to a worker can be)
                _signal_all(_workers(pool), signal.SIGTERM)
            done, _ = wait(pending, timeout=0.25, return_when=FIRST_COMPLETED)
            for f in done:
                t = pending.pop(f)
                if f.cancelled():
                    continue
                try:
                    res = f.result()
                except Exception as exc:  # noqa: BLE001 - a worker that died (e.g. killed by the OOM killer)
                    if stopping_since is not None:
                        continue  # stopped with the others: left for the rerun
                    res = lost(t, f"{t['dump']}: the worker process died ({type(exc).__name__}: {exc}); "
                                  f"out of memory? retry with fewer -j")
                if isinstance(res, Stopped):
                    if stopping_since is not None or _own_stop_follows():
                        continue  # left for the rerun; its temporary file is gone
                    res = lost(t, f"{t['dump']}: the worker process was stopped by {res.signame} (a signal to the "
                                  f"worker alone); rerun to finish it")
                take_one(res)
                if stopping_since is None and not stop_requested():
                    submit_next()
            if stop_count() > 1:
                raise Interrupted(stop_requested())
            if stopping_since is not None and time.monotonic() - stopping_since > STOP_GRACE:
                break  # workers that do not stop: ended below
    except BaseException:
        for f in pending:
            f.cancel()
        _end_workers(pool, _workers(pool), list(pending.values()), 5.0)
        raise
    if pending:
        _end_workers(pool, _workers(pool), list(pending.values()), STOP_GRACE)
    else:
        pool.shutdown(wait=True)
    if stop_requested():
        raise Interrupted(stop_requested())


#: dask address schemes a scheduler can be reached by from another process
DASK_SCHEMES = ("tcp", "tls", "ucx", "ws", "wss")
#: seconds a dask run waits with no worker in the cluster before the dumps left are failed
#: ($PHANTOM_EOS_DASK_NO_WORKER_TIMEOUT)
NO_WORKER_TIMEOUT = 60.0


def check_scheduler_address(address: str) -> str:
    """``local`` or SCHEME://HOST:PORT with a scheme of :data:`DASK_SCHEMES` and a port 1-65535; a
    one-line ParameterError otherwise, before anything connects ('garbage', 'tcp://', 'tcp://h:abc',
    'inproc://x' and port 99999 waited 20 s or failed inside dask)."""
    import re

    a = str(address).strip()
    if a == "local":
        return a
    m = re.fullmatch(r"([a-z]+)://(\[[0-9A-Fa-f:.]+\]|[A-Za-z0-9_.-]+):([0-9]{1,5})", a)
    hint = "give tcp://HOST:PORT (the address 'dask scheduler' prints), or 'local'"
    if m is None:
        scheme = a.split("://", 1)[0] if "://" in a else None
        if scheme is not None and scheme not in DASK_SCHEMES:
            raise ParameterError(f"--scheduler {a!r}: scheme {scheme!r} cannot reach a scheduler in another process; "
                                 f"{hint}")
        raise ParameterError(f"--scheduler {a!r}: not an address SCHEME://HOST:PORT; {hint}")
    scheme, port = m.group(1), int(m.group(3))
    if scheme not in DASK_SCHEMES:
        raise ParameterError(f"--scheduler {a!r}: scheme {scheme!r} cannot reach a scheduler in another process; "
                             f"{hint}")
    if not 1 <= port <= 65535:
        raise ParameterError(f"--scheduler {a!r}: port {port} is not a TCP port (1-65535); {hint}")
    return a


def _no_worker_timeout() -> float:
    import os

    try:
        return float(os.environ.get("PHANTOM_EOS_DASK_NO_WORKER_TIMEOUT", NO_WORKER_TIMEOUT))
    except ValueError:
        return NO_WORKER_TIMEOUT


def _n_workers(client) -> int | None:
    try:
        return len(client.scheduler_info().get("workers", {}))
    except Exception:  # noqa: BLE001 - the scheduler itself gone: the futures will say so
        return None


def run_dask(tasks: list, scheduler: str, take: Callable, work: Callable, lost: Callable) -> None:
    import uuid

    check_scheduler_address(scheduler)
    try:
        from distributed import Client, LocalCluster, as_completed
    except ImportError:
        raise ParameterError("--scheduler needs dask.distributed: pip install 'phantom-eos[dask]'") from None
    run_id = uuid.uuid4().hex[:12]  # task keys unique per run: two runs on one scheduler never share results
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
        futures = [client.submit(work, t, pure=False, key=f"phantom-eos-{run_id}-{i}-{Path(t['dump']).name}")
                   for i, t in enumerate(tasks)]
        names = {f.key: t["dump"] for f, t in zip(futures, tasks)}
        pending = dict(zip((f.key for f in futures), tasks))
        ac = as_completed(futures)
        limit = _no_worker_timeout()
        last_check, no_workers_since = time.monotonic(), None
        while not ac.is_empty():
            batch = ac.next_batch(block=False)
            raise_if_stopped()
            if not batch:
                now = time.monotonic()
                if now - last_check >= 2.0:  # a cluster that lost its only worker waited forever
                    last_check = now
                    nw = _n_workers(client)
                    no_workers_since = (no_workers_since or now) if nw == 0 else None
                    if no_workers_since is not None and now - no_workers_since >= limit:
                        client.cancel(futures)
                        for t in list(pending.values()):
                            take(lost(t, one_line(f"{t['dump']}: the dask cluster has had no worker for "
                                                  f"{limit:g} s (a worker died or was stopped); start workers "
                                                  f"and rerun, or use -j")))
                        return
                time.sleep(0.1)
                continue
            for f in batch:
                pending.pop(f.key, None)
                try:
                    take(f.result())
                except Interrupted:
                    raise
                except Exception as exc:  # noqa: BLE001 - a lost worker
                    dump = names.get(f.key, "?")
                    take(lost({"dump": dump}, one_line(f"{dump}: the dask task failed ({type(exc).__name__}: {exc})")))
    except BaseException:
        client.cancel(futures)
        raise
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
