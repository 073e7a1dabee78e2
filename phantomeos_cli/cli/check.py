"""``phantom-eos check``: sanity-check the recomputed values of dumps or runs
(a thin wrapper over :mod:`phantomeos_cli.analysis.check`)."""
from __future__ import annotations

import click

from .options import expand_dumps, library_errors, parameter_options


@click.command()
@click.argument("dumps", nargs=-1, required=True, type=click.Path())
@click.option("--units", "units_system", type=click.Choice(["code", "cgs"]), default="code", show_default=True,
              help="Units of the reported min/median/max (temperature is always K).")
@click.option("--brief", is_flag=True, help="Only the one-line summary per dump.")
@parameter_options
@library_errors
def check(dumps, units_system, brief, infile, set_, tables, strict):
    """Sanity-check the recomputed temperatures, pressures and sound speeds of each DUMP.

    DUMPS are files or folders of dumps. Prints one summary line per dump (OK, or WARN with the
    reasons), then the details: NaN/inf/negative/zero counts and min/median/max of each
    quantity, particles at the EOS's floor (cs_min of the locally isothermal discs), flagged particles and, when
    the dump stores pressure or temperature, the worst relative difference stored vs recomputed.

    \b
    Exit status: 0 when every dump is OK or only has warnings; 1 when a dump cannot be read or
    computed. With --strict: 1 also for NaN or inf in the outputs, 3 for other warnings.
    """
    from ..analysis.check import EXIT_HARD, check_dump
    from ..errors import PhantomEOSError
    from ..params import parse_set_options
    from ..pipeline import recompute_dump

    overrides = parse_set_options(set_)
    files = expand_dumps(dumps)
    reports, status = [], 0
    for f in files:
        try:
            dr = recompute_dump(f, infile=infile, overrides=overrides, tables=tables, strict=False)
        except (PhantomEOSError, OSError) as exc:
            msg = str(exc) if isinstance(exc, PhantomEOSError) else f"{exc.filename or f}: {exc.strerror or exc}"
            click.echo(f"{f.name}: ERROR  {msg}")
            status = max(status, EXIT_HARD)
            continue
        rep = check_dump(dr, system=units_system)
        reports.append(rep)
        click.echo(rep.summary_line())
        code = rep.exit_status(strict)
        status = EXIT_HARD if EXIT_HARD in (status, code) else max(status, code)
    if not brief:
        for rep in reports:
            click.echo("")
            click.echo("\n".join(rep.detail_lines()))
    if status:
        click.get_current_context().exit(status)

for p in check.params:  # the shared --strict means something else for a check
    if p.name == "strict":
        p.help = "Non-zero exit for problems: 1 for NaN or inf in the outputs, 3 for other warnings."
