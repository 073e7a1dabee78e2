"""``phantom-eos plot``: PNGs of recomputed quantities (a thin wrapper over :mod:`phantomeos_cli.analysis.plots`)."""
from __future__ import annotations

import re

import click

from ..quantities import plottable
from .options import (
    expand_dumps,
    library_errors,
    parameter_options,
    plot_quantity,
    quantity_help,
    selection_options,
    selection_text,
    set_overrides,
)

KIND_CHOICES = ("profile", "hist", "phase", "map", "history")


def _size(ctx, param, value):
    m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", value or "")
    if not m or not (16 <= int(m.group(1)) <= 10000 and 16 <= int(m.group(2)) <= 10000):
        raise click.BadParameter(f"{value!r}: give WIDTHxHEIGHT in pixels, e.g. 800x550")
    return int(m.group(1)), int(m.group(2))


@click.command()
@click.argument("dumps", nargs=-1, required=True, type=click.Path())
@click.option("--kind", type=click.Choice(KIND_CHOICES), default="profile", show_default=True,
              help="profile: against radius from the EOS's centre, binned median and 16-84 band, the prescribed "
                   "law of locally isothermal EOS, sinks marked; hist: histogram; phase: mass-weighted "
                   "density-T (or -P) diagram; map: SPH cross-section through the centre (sarracen); history: "
                   "T statistics against time over the dumps of a run.")
@click.option("-q", "--quantity", default="temperature", callback=plot_quantity, show_default=True, metavar="NAME",
              help="What to plot, by name or alias: " + quantity_help(plottable()) + " (density is the gas "
                   "density the EOS used; phase: T or P).")
@click.option("-o", "--output", type=click.Path(dir_okay=False), default=None,
              help="PNG file to write. Default: DUMP.QUANTITY.KIND.png beside the dump (history: PREFIX.temperature."
                   "history.png beside the dumps, or phantom-eos-run.temperature.history.png beside a run summary "
                   "CSV). Only with one dump, or with --kind history.")
@click.option("--data", type=click.Path(dir_okay=False), default=None,
              help="Also write the numbers drawn as CSV (bin edges and statistics, histogram counts, phase cells, "
                   "map pixels, or the T statistics per dump).")
@click.option("--units", "units_system", type=click.Choice(["physical", "cgs", "code"]), default="physical",
              show_default=True, help="physical: au for discs, solar radii for stars, yr/d/h, g/cm^3, dyn/cm^2, "
                                      "km/s (code units for a dump in units of 1); cgs; code. T is always K.")
@click.option("--centre", default=None, metavar="x,y,z|sinkN|com",
              help="Centre of profiles and maps. Default: the EOS's own (the origin, sink isink, the sinks' centre "
                   "of mass for ieos 13/14). com: the sinks' centre of mass (the gas's without sinks).")
@click.option("--axis", type=click.Choice(["x", "y", "z", "R", "r"]), default=None,
              help="Profile axis: cylindrical R or spherical r about the centre, or a coordinate. Default: R for "
                   "discs, x (y, z) for shock tubes, r otherwise.")
@click.option("--column", is_flag=True, help="map: the density-weighted column average along z instead of a slice.")
@click.option("--size", default="800x550", show_default=True, callback=_size, metavar="WxH",
              help="PNG size in pixels.")
@click.option("--dpi", type=click.IntRange(10, 600), default=100, show_default=True, help="PNG resolution.")
@selection_options
@parameter_options
@library_errors
def plot(dumps, kind, quantity, output, data, units_system, centre, axis, column, size, dpi, select, box, infile,
         set_, tables, strict):
    """Plot the recomputed QUANTITY of each DUMP (or of the dumps in a folder) as a PNG.

    Titles name the dump, its time (physical units where the dump has them), ieos and the EOS;
    axes say their units and are logarithmic where the values span a factor 10 or more; a
    near-constant quantity is shown with its value, never an axis offset. Particles with NaN or
    infinite values are left out and counted in the title. PNG and CSV files are written
    atomically and never over an input.

    \b
    Examples:
      phantom-eos plot disc_00100                       # disc_00100.temperature.profile.png
      phantom-eos plot disc_00100 --kind map --data T.csv
      phantom-eos plot star_00010 -q pressure --kind phase -o P.png
      phantom-eos plot run/ --kind history              # run/disc.temperature.history.png
      phantom-eos plot disc_00100 --kind map --box -10au,10au,-10au,10au   # the EOS of that window only

    \b
    --select/--box choose the particles plotted; for --kind map, --box gives the window (x, y) and the
    EOS is evaluated only for the particles within 2h of it (the title says how many).
    """
    from ..analysis.plots import plot as make_plot
    from ..selection import box_expression

    overrides = set_overrides(set_)
    files = expand_dumps(dumps)
    window = box_expression(box) and box if (kind == "map" and box) else None  # checked here, resolved per dump
    sel = selection_text(select, None if window is not None else box)
    common = dict(kind=kind, quantity=quantity, system=units_system, centre=centre, axis=axis, size=size, dpi=dpi,
                  column=column, infile=infile, overrides=overrides, tables=tables, select=sel, window=window)
    if kind == "history":
        out, info = make_plot(files, output, data=data, **common)
        click.echo(f"T statistics of {info['n_dumps']} dump(s) against time [{info['time_unit']}] -> {out}"
                   + (f"; data -> {info['data_path']}" if info.get("data_path") else ""))
        return
    if len(files) > 1 and (output or data):
        raise click.UsageError("-o and --data name one file: give one dump (or --kind history)")
    for f in files:
        out, info = make_plot(f, output, data=data, **common)
        ex = ", ".join(f"{v} {k}" for k, v in info["excluded"].items()) or "none"
        what = {"profile": f"{quantity} against {info.get('axis')} about {info.get('centre')}",
                "hist": f"histogram of {quantity}", "phase": f"density-{quantity} phase diagram",
                "map": f"{quantity} map"}[kind]
        used = (f" of {info['n_gas']} (EOS evaluated for the {info['n_evaluated']} within 2h of the window)"
                if kind == "map" else "")
        click.echo(f"{f.name}: {what}, {info['n_shown']} particles shown{used} (excluded: {ex}) -> {out}"
                   + (f"; data -> {info['data_path']}" if info.get("data_path") else ""))
