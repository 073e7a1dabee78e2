"""``phantom-eos check``: sanity-check the recomputed values of dumps or runs
(a thin wrapper over :mod:`phantomeos_cli.analysis.check`)."""
from __future__ import annotations

import os
from pathlib import Path

import click

from .options import (
    _DUMP_NAME,
    OneLineUsageError,
    expand_dumps,
    parameter_options,
    selection_options,
    selection_text,
    set_overrides,
)


class _Finite(click.ParamType):
    """A finite float (``nan``, ``inf`` refused: 'within [2.7, nan] K' passed every dump), above
    ``above`` when given."""

    name = "float"

    def __init__(self, above: float | None = None):
        self.above = above

    def convert(self, value, param, ctx):
        import math

        try:
            x = float(value)
        except (TypeError, ValueError):
            self.fail(f"{value!r} is not a number", param, ctx)
        if not math.isfinite(x):
            self.fail(f"{value!r} is not a finite number", param, ctx)
        if self.above is not None and not x > self.above:
            self.fail(f"{value!r} must be above {self.above:g}", param, ctx)
        return x


def _runs(files) -> list[list]:
    """Dumps grouped into runs: same folder and prefix (disc_00000, disc_00001 -> one run), in order."""
    runs: dict = {}
    for f in files:
        runs.setdefault((f.parent, f.name.rsplit("_", 1)[0]), []).append(f)
    return list(runs.values())


@click.command()
@click.argument("dumps", nargs=-1, required=True, type=click.Path())
@click.option("--json", "as_json", is_flag=True,
              help="Print the report as JSON (schema phantom-eos-check, version 2 in 'schema_version'; "
                   "docs/check.md, docs/check-schema-v2.json) instead of text.")
@click.option("--tmin", type=_Finite(), default=None, metavar="K",
              help="Lowest plausible temperature [K]. Default: the EOS family's (e.g. 2.7 K for ideal gas).")
@click.option("--tmax", type=_Finite(), default=None, metavar="K",
              help="Highest plausible temperature [K]. Default: the EOS family's (e.g. 1e10 K for ideal gas).")
@click.option("--jump-factor", type=_Finite(above=1.0), default=10.0, show_default=True,
              help="Run level: warn when a T statistic changes by this factor between consecutive dumps.")
@click.option("--brief", is_flag=True, help="Only the one-line summary per dump.")
@selection_options
@parameter_options
def check(dumps, as_json, tmin, tmax, jump_factor, brief, select, box, infile, set_, tables, strict):
    """Sanity-check the recomputed temperatures, pressures and sound speeds of each DUMP.

    DUMPS are files or folders of dumps (a folder is a run: dumps with the same prefix are
    compared in time order). Per dump: a status per check and the numbers behind it, and the
    dump's time in code and physical units. Checks: finite (NaN/inf), negative, flagged
    particles (counts, index and radius ranges), temperature within [tmin, tmax], units (T needs
    physical units), law (locally isothermal EOS: cs against the prescribed law about the EOS's
    centre, the cs_min floor), stored vs recomputed P and T, header vs .in, the EOS's needs, and
    over a run the jumps of the T statistics.

    The physics the dump carries catches a wrong parameter even without a stored T:
    disc_hydrostatic (a disc's measured scale height against cs/Omega), composition (the mean
    molecular weight against the gas's T and density) and virial (a self-gravitating body's
    balance). Each report ends with what it assumed: every --set override with the run's own
    value, every Phantom default used, every check that did not apply and why. docs/check.md
    gives every threshold and the calibration behind it.

    \b
    Exit status:
      0  every check passed (warnings allowed)
      1  a check failed: NaN/inf, negative T or cs, T outside [tmin, tmax], stored vs
         recomputed beyond tolerance, cs off the prescribed law, a disc out of vertical
         equilibrium, an implausible mu, a body out of virial balance (with --strict: also
         warnings)
      2  usage error (bad option or argument)
      3  a dump could not be read or evaluated (wins over 1)
    """
    import json

    from ..analysis.check import check_run, exit_status, to_json
    from ..errors import PhantomEOSError

    overrides = set_overrides(set_)
    try:
        sel = selection_text(select, box)
    except PhantomEOSError as exc:
        raise click.UsageError(str(exc)) from None
    for d in dumps:  # a missing folder is a usage error (exit 2); a missing dump stays unreadable (3)
        if not os.path.lexists(d) and (str(d).endswith(("/", os.sep)) or not _DUMP_NAME.match(Path(d).name)):
            from ..io.files import _missing_hint

            raise OneLineUsageError(f"{d}: no such file or folder; {_missing_hint(Path(d), 'dump')}")
    try:
        files = expand_dumps(dumps)
    except click.ClickException as exc:
        raise click.UsageError(exc.message) from None
    reports = []
    for run in _runs(files):
        reports += check_run(run, jump_factor=jump_factor, infile=infile, overrides=overrides, tables=tables,
                             select=sel, tmin=tmin, tmax=tmax)
    status = exit_status(reports, strict)
    if as_json:
        click.echo(json.dumps(to_json(reports, strict), indent=1, allow_nan=False))
    else:
        for rep in reports:
            click.echo(rep.summary_line())
        if not brief:
            for rep in reports:
                if rep.error is not None:
                    continue  # its summary line said all there is
                click.echo("")
                click.echo("\n".join(rep.detail_lines()))
    if status:
        click.get_current_context().exit(status)


for p in check.params:  # the shared --strict means something else for a check
    if p.name == "strict":
        p.help = "Count warnings as failures (exit 1)."
