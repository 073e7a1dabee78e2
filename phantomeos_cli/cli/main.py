"""The ``phantom-eos`` command group: one module per command, shared options in :mod:`.options`.

Library errors (:class:`~phantomeos_cli.errors.PhantomEOSError`) become one-line messages with a
non-zero exit; nothing the user can cause prints a traceback.
"""
from __future__ import annotations

import sys
from collections.abc import Sequence

import click

from .check import check
from .info import info
from .list_eos import list_eos
from .plot import plot
from .recompute import recompute


@click.group(context_settings={"help_option_names": ["-h", "--help"]},
             epilog="Add --debug to any command to see the traceback of an internal error.")
@click.version_option(package_name="phantom-eos", prog_name="phantom-eos")
def cli():
    """Recompute pressure, temperature and sound speed from Phantom dumps, with the run's own EOS.

    \b
    Examples:
      phantom-eos recompute disc_00100            # writes disc_00100.eos.h5 beside the dump
      phantom-eos recompute run/ -o eos/          # every dump in run/, outputs in eos/
      phantom-eos recompute star_00010 -q temperature --set mu=0.6
      phantom-eos info disc_00100                 # what the dump holds and what the EOS needs
      phantom-eos list-eos                        # every supported ieos

    Values are computed as Phantom's Fortran computes them (same formulas, constants, floors and
    quirks). Outputs are in code units (T in K) unless --units cgs; every dataset says its units.
    """


for _command in (recompute, info, list_eos, plot, check):
    cli.add_command(_command)


def main(argv: Sequence[str] | None = None) -> int:
    """Console-script entry point, with the one top-level guard: an exception nobody expected
    becomes one line ('internal error, please report', the exception's type and message) and exit
    status 1; ``--debug`` (anywhere on the command line, or PHANTOM_EOS_DEBUG=1) shows the traceback.
    A closed pipe (``| head``) ends quietly.  SIGINT and SIGTERM stop any command cleanly (no
    temporary file left; exit 130 / 143).  The exit status a command sets (``check``: 1 or 3) is
    the process's exit status.

    Called as the program (``argv`` None: the console script, ``python -m phantomeos_cli``), it ends by
    freezing the garbage collector (:func:`gc.freeze`): the interpreter's shutdown then skips its cyclic
    collections over everything numba built, about 0.15 s of CPU of a small recompute; every output is
    closed by then and nothing else changes (see docs/performance.md)."""
    import os

    from ..errors import one_line
    from ..io.atomic import Interrupted, remove_live_temporaries, signals_seen
    from ..memory import keep_block_memory

    keep_block_memory()  # the process is ours: glibc keeps the blocks' memory for reuse (memory.py says why here)
    if argv is None:  # the program's own process: no numba extension can change our kernels
        from ..own_process import claim

        claim()  # before numba's import: eos/backend.py defers two modules numba imports, in this process only
        from ..eos.backend import skip_numba_extensions

        skip_numba_extensions()

    args = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in args or os.environ.get("PHANTOM_EOS_DEBUG", "") not in ("", "0")
    args = [a for a in args if a != "--debug"]
    if debug:
        os.environ["PHANTOM_EOS_DEBUG"] = "1"  # worker processes and process_dump show tracebacks too
    else:
        import warnings

        from ..io.atomic import install_unraisable_hook

        install_unraisable_hook()
        # numpy's 'overflow encountered in multiply' (file:line and the source line) for extreme
        # particle values: noise on the command line, where such values are flagged and counted
        warnings.filterwarnings("ignore", message=r"(overflow|invalid value|divide by zero|underflow) encountered",
                                category=RuntimeWarning)
    old = _install_stop_handlers()
    try:
        try:
            rc = cli.main(args=args, prog_name="phantom-eos", standalone_mode=False)
        except SystemExit as exc:
            rc = exc.code
        # without standalone mode click returns the status of ctx.exit(N) (check's 1 and 3) instead of exiting
        rc = rc if isinstance(rc, int) else (0 if rc is None else 1)
        if signals_seen():
            _hard_exit(rc or 130)
        sys.exit(rc)
    except click.exceptions.Abort:
        _say("Aborted!")
        sys.exit(130)
    except click.exceptions.UsageError as exc:
        try:
            exc.show()
        except OSError:
            pass
        sys.exit(exc.exit_code)
    except click.ClickException as exc:
        _say(f"Error: {one_line(exc.format_message())}")
        sys.exit(exc.exit_code)
    except click.exceptions.Exit as exc:
        sys.exit(exc.exit_code)
    except BrokenPipeError:
        _quiet_exit()
    except (KeyboardInterrupt, Interrupted) as exc:
        remove_live_temporaries()
        name = exc.signame if isinstance(exc, Interrupted) else "SIGINT"
        _say(f"interrupted ({name}); no partial files remain")
        _hard_exit(143 if name == "SIGTERM" else 130)
    except SystemExit:
        raise
    except BaseException as exc:  # noqa: BLE001 - the one place where anything unexpected is caught
        remove_live_temporaries()
        if debug:
            raise
        text = one_line(" ".join(str(exc).split())[:300])
        _say(f"Error: internal error, please report: {type(exc).__name__}: {text} "
             f"(rerun with --debug for the traceback)")
        sys.exit(1)
    finally:
        _restore(old)
        if argv is None:  # the process ends here: its shutdown need not collect what it will free anyway
            import gc

            gc.freeze()


def _hard_exit(code: int) -> None:
    """Exit now, after a signal: flush what was printed and leave without joining threads.  An
    exception raised by a signal handler at an arbitrary point can leave a lock held or a pool
    thread unregistered (the process then waits forever at exit); everything of ours is already
    cleaned up."""
    import os

    from ..io.atomic import remove_live_temporaries

    remove_live_temporaries()
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except Exception:  # noqa: BLE001 - a closed pipe
            pass
    os._exit(code)


def _say(text: str) -> None:
    """One line on stderr; nothing if stderr is gone."""
    try:
        click.echo(text, err=True)
    except OSError:
        pass


def _install_stop_handlers():
    """SIGINT and SIGTERM raise :class:`~phantomeos_cli.io.atomic.Interrupted` in the main thread
    for every command (the batch installs its own for its run), so atomic writes remove their
    temporary files; the stop is also remembered, in case the exception is swallowed where it lands."""
    import signal
    import threading

    from ..io.atomic import Interrupted, request_stop

    if threading.current_thread() is not threading.main_thread():
        return None

    def handler(signum, frame):
        name = "SIGINT" if signum == signal.SIGINT else "SIGTERM"
        request_stop(name)
        raise Interrupted(name)

    return {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}


def _restore(old) -> None:
    import signal

    for s, h in (old or {}).items():
        signal.signal(s, h)


def _quiet_exit() -> None:
    import os

    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except OSError:
        pass
    sys.exit(0)


if __name__ == "__main__":
    sys.exit(main())
