"""``phantom-eos plot``: a PNG of a recomputed quantity (a thin wrapper over :mod:`phantomeos_cli.analysis.plots`)."""
from __future__ import annotations

import click

from .options import RegistryHelpOption, library_errors, parameter_options

PLOT_QUANTITY_CHOICES = ("temperature", "pressure", "sound_speed", "density")


@click.command()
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
              cls=RegistryHelpOption, predicate=lambda m: m.geometry == "disc",
              help_template="Radius for profiles, from the origin. Default: cylindrical R for discs (dumps with "
                            "sinks, or ieos {ieos}), spherical r otherwise.")
@parameter_options
@library_errors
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
    from ..params import parse_set_options
    from ..pipeline import recompute_dump
    from ..analysis.plots import plot as make_plot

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
