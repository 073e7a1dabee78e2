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


@click.group(context_settings={"help_option_names": ["-h", "--help"]})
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


def main():  # console-script entry point
    cli(prog_name="phantom-eos")


if __name__ == "__main__":
    sys.exit(main())
