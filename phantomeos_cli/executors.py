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

from .errors import ParameterError, one_line
from .io.atomic import Interrupted, raise_if_stopped, request_stop


def worker_init() -> None:
    """In each worker process: SIGTERM removes our temporary files and exits; SIGINT is the parent's
    to handle (the parent stops the workers).  The worker is the run's own process: its allocator keeps
    the blocks' memory for reuse (:func:`phantomeos_cli.memory.keep_block_memory`)."""
    from .memory import keep_block_memory

    keep_block_memory()
    def on_term(signum, frame):
        from .io.atomic import remove_live_temporaries

        remove_live_temporaries()
        os._exit(128 + signum)

    signal.signal(signal.SIGTERM, on_term)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if os.environ.get("PHANTOM_EOS_DEBUG", "") in ("", "0"):
        from .io.atomic import install_unraisable_hook

        install_unraisable_hook()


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


def run_processes(tasks: list, nworkers: int, take: Callable, work: Callable, lost: Callable) -> None:
    import multiprocessing as mp
    from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

    # forkserver: workers are forked from a clean server process (never from this one, which may run
    # threads: the progress bar's), and that server has imported the pipeline already, so a worker
    # starts in milliseconds instead of re-importing numpy, h5py and numba
    ctx = mp.get_context("forkserver")
    ctx.set_forkserver_preload(["phantomeos_cli.pipeline", "phantomeos_cli.batch", "h5py", "phantomeos_cli.warmup"])
    pool = ProcessPoolExecutor(max_workers=nworkers, mp_context=ctx, initializer=worker_init)
    pending = {}
    it = iter(tasks)
    try:
        for t in it:
            pending[pool.submit(work, t)] = t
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
                    take(lost(t, f"{t['dump']}: the worker process died ({type(exc).__name__}: {exc}); "
                                 f"out of memory? retry with fewer -j"))
                nxt = next(it, None)
                if nxt is not None:
                    pending[pool.submit(work, nxt)] = nxt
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
