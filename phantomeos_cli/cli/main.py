"""The ``phantom-eos`` command group: one module per command, shared options in :mod:`.options`.

Library errors (:class:`~phantomeos_cli.errors.PhantomEOSError`) become one-line messages with a
non-zero exit; nothing the user can cause prints a traceback.
"""
from __future__ import annotations

import sys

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


def main(argv=None) -> None:
    """Console-script entry point, with the one top-level guard: an exception nobody expected
    becomes one line ('internal error, please report', the exception's type and message) and exit
    status 1; ``--debug`` (anywhere on the command line, or PHANTOM_EOS_DEBUG=1) shows the traceback.
    A closed pipe (``| head``) ends quietly."""
    import os

    args = list(sys.argv[1:] if argv is None else argv)
    debug = "--debug" in args or os.environ.get("PHANTOM_EOS_DEBUG", "") not in ("", "0")
    args = [a for a in args if a != "--debug"]
    try:
        cli.main(args=args, prog_name="phantom-eos", standalone_mode=False)
    except click.exceptions.Abort:
        click.echo("Aborted!", err=True)
        sys.exit(130)
    except click.ClickException as exc:
        exc.show()
        sys.exit(exc.exit_code)
    except click.exceptions.Exit as exc:
        sys.exit(exc.exit_code)
    except BrokenPipeError:
        _quiet_exit()
    except KeyboardInterrupt:
        from ..io.atomic import remove_live_temporaries

        remove_live_temporaries()
        click.echo("interrupted; no partial files remain", err=True)
        sys.exit(130)
    except SystemExit:
        raise
    except BaseException as exc:  # noqa: BLE001 - the one place where anything unexpected is caught
        from ..io.atomic import remove_live_temporaries

        remove_live_temporaries()
        if debug:
            raise
        text = " ".join(str(exc).split())[:300]
        click.echo(f"Error: internal error, please report: {type(exc).__name__}: {text} "
                   f"(rerun with --debug for the traceback)", err=True)
        sys.exit(1)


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
