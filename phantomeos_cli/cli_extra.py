"""``phantom-eos plot`` and ``phantom-eos check``: thin click wrappers over :mod:`.plotting` and :mod:`.check`.

Registered on the main group by :func:`register_extra` (called at the end of ``cli.py``).  Heavy
imports (numpy, matplotlib, the reader) happen inside the commands, so ``--help`` stays fast.
"""
from __future__ import annotations

import click

PLOT_QUANTITY_CHOICES = ("temperature", "pressure", "sound_speed", "density")


def register_extra(group) -> None:
    """Add the ``plot`` and ``check`` commands to the click ``group``."""
    from .cli import _expand_dumps, _library_errors, parameter_options

    @group.command()
    @click.argument("dump", type=click.Path())
    @click.option("-q", "--quantity", type=click.Choice(PLOT_QUANTITY_CHOICES), default="temperature",
                  show_default=True, help="What to plot (density is the gas density the EOS used).")
    @click.option("--kind", type=click.Choice(["profile", "hist"]), default="profile", show_default=True,
                  help="profile: against radius, binned median, 16-84 percentile band and the particles; "
                       "hist: histogram of the values.")
    @click.option("-o", "--output", type=click.Path(dir_okay=False), default=None,
                  help="PNG file to write. Default: DUMP.QUANTITY.KIND.png beside the dump.")
    @click.option("--units", "units_system", type=click.Choice(["code", "cgs"]), default="code", show_default=True,
                  help="Units of the axes (temperature is always K).")
    @click.option("--radius", "geometry", type=click.Choice(["spherical", "cylindrical"]), default=None,
                  help="Radius for profiles, from the origin. Default: cylindrical R for discs (dumps with "
                       "sinks, or ieos 3, 6, 7, 13, 14), spherical r otherwise.")
    @parameter_options
    @_library_errors
    def plot(dump, quantity, kind, output, units_system, geometry, infile, set_, tables, strict):
        """Plot the recomputed QUANTITY of DUMP as a PNG (profile against radius, or histogram).

        Axes are logarithmic where the values span a factor 10 or more (1st to 99th percentile)
        and are all positive. Particles with NaN or infinite values are left out and counted in
        the title. The PNG is written atomically and never over an input.

        \b
        Examples:
          phantom-eos plot disc_00100                       # disc_00100.temperature.profile.png
          phantom-eos plot star_00010 -q pressure --units cgs --kind hist -o P.png
        """
        from .params import parse_set_options
        from .pipeline import recompute_dump
        from .plotting import plot as make_plot

        overrides = parse_set_options(set_)
        qs = None if quantity == "density" else [quantity]
        dr = recompute_dump(dump, infile=infile, overrides=overrides, quantities=qs, tables=tables, strict=strict)
        out, info = make_plot(dr, output, kind=kind, quantity=quantity, system=units_system, geometry=geometry)
        name = dr.dump.path.name
        for w in dr.warnings:
            click.echo(f"warning: {name}: {w}", err=True)
        for reason, count in dr.result.flags.items():
            click.echo(f"warning: {name}: {count} particle(s): {reason}", err=True)
        what = f"{quantity} against {info['geometry']} radius" if kind == "profile" else f"histogram of {quantity}"
        ex = ", ".join(f"{v} {k}" for k, v in info["excluded"].items()) or "none"
        click.echo(f"{name}: {what}, {info['n_shown']} particles shown (excluded: {ex}) -> {out}")

    @group.command()
    @click.argument("dumps", nargs=-1, required=True, type=click.Path())
    @click.option("--units", "units_system", type=click.Choice(["code", "cgs"]), default="code", show_default=True,
                  help="Units of the reported min/median/max (temperature is always K).")
    @click.option("--brief", is_flag=True, help="Only the one-line summary per dump.")
    @parameter_options
    @_library_errors
    def check(dumps, units_system, brief, infile, set_, tables, strict):
        """Sanity-check the recomputed temperatures, pressures and sound speeds of each DUMP.

        DUMPS are files or folders of dumps. Prints one summary line per dump (OK, or WARN with the
        reasons), then the details: NaN/inf/negative/zero counts and min/median/max of each
        quantity, particles at the cs_min floor (ieos 3, 6, 7, 13, 14), flagged particles and, when
        the dump stores pressure or temperature, the worst relative difference stored vs recomputed.

        \b
        Exit status: 0 when every dump is OK or only has warnings; 1 when a dump cannot be read or
        computed. With --strict: 1 also for NaN or inf in the outputs, 3 for other warnings.
        """
        from .check import EXIT_HARD, check_dump
        from .errors import PhantomEOSError
        from .params import parse_set_options
        from .pipeline import recompute_dump

        overrides = parse_set_options(set_)
        files = _expand_dumps(dumps)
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
