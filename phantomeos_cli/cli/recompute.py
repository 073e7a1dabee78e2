"""``phantom-eos recompute``: P, T and cs for each dump, written beside it (or to -o)."""
from __future__ import annotations

from pathlib import Path

import click

from .options import QUANTITY_CHOICES, expand_dumps, library_errors, parameter_options


@click.command()
@click.argument("dumps", nargs=-1, required=True, type=click.Path())
@click.option("-o", "--output", type=click.Path(), default=None,
              help="Output file (one dump) or folder (several). Default: DUMP.eos.h5 beside each dump.")
@click.option("-q", "--quantities", default=None, metavar="LIST",
              help="Comma-separated subset of: " + ", ".join(QUANTITY_CHOICES) + " (default: all the EOS yields).")
@click.option("--units", "units_system", type=click.Choice(["code", "cgs"]), default="code", show_default=True,
              help="Units of the written columns (temperature is always K).")
@click.option("--format", "fmt", type=click.Choice(["h5", "phantom"]), default="h5", show_default=True,
              help="h5: DUMP.eos.h5 with the EOS columns only. phantom: DUMP.eos, a copy of the native dump "
                   "with pressure, cs, temperature (...) added as particle arrays, for splash or sarracen "
                   "(code units).")
@parameter_options
@library_errors
def recompute(dumps, output, quantities, units_system, fmt, infile, set_, tables, strict):
    """Recompute the EOS for each DUMP (files, or folders of dumps) and write DUMP.eos.h5 (or DUMP.eos).

    Each output holds density, pressure, sound_speed, temperature (and gamma, mu where the EOS
    yields them), one row per gas or boundary particle in dump order, with 'index' (1-based
    position in the dump) and every parameter used, with its source. Input dumps are never
    modified; outputs are written atomically.
    """
    from ..errors import PhantomEOSError
    from ..params import parse_set_options

    overrides = parse_set_options(set_)
    qs = [q.strip() for q in quantities.split(",") if q.strip()] if quantities else None
    files = expand_dumps(dumps)
    many = len(files) > 1
    if many and output and Path(output).exists() and not Path(output).is_dir():
        raise click.ClickException(f"{output}: several dumps need an output folder, not a file")
    if many and output:
        Path(output).mkdir(parents=True, exist_ok=True)
    failed = []
    for f in files:
        if not many:
            _recompute_one(f, output, many, fmt, units_system, infile, overrides, qs, tables, strict)
            continue
        try:  # a batch goes on past a bad dump, and says so at the end
            _recompute_one(f, output, many, fmt, units_system, infile, overrides, qs, tables, strict)
        except PhantomEOSError as exc:
            failed.append(f.name)
            click.echo(f"error: {exc}", err=True)
    if failed:
        raise click.ClickException(f"{len(failed)} of {len(files)} dumps failed ({', '.join(failed[:5])}"
                                   f"{', ...' if len(failed) > 5 else ''}); the others were written")


def _recompute_one(f, output, many, fmt, units_system, infile, overrides, qs, tables, strict):
    """Recompute one dump, write it, report warnings and the summary line."""
    from ..io.write_h5 import SUFFIXES, output_path_for, write_h5
    from ..io.write_native import write_phantom_dump
    from ..pipeline import recompute_dump
    from ..analysis.stored import summary_line as stored_summary_line

    dr = recompute_dump(f, infile=infile, overrides=overrides, quantities=qs, tables=tables, strict=strict)
    target = output_path_for(f, Path(output) if output else None, many, SUFFIXES[fmt])
    if fmt == "phantom":
        out, tags = write_phantom_dump(dr, target, system=units_system)
        renamed = {q: t for q, t in tags.items() if t.endswith("_eos")}
        if renamed:
            click.echo(f"note: {f.name}: the dump already stores {', '.join(t[:-4] for t in renamed.values())}; "
                       f"recomputed values written as {', '.join(renamed.values())}", err=True)
    else:
        out = write_h5(dr, target, system=units_system)
    for w in dr.warnings:
        click.echo(f"warning: {f.name}: {w}", err=True)
    for reason, count in dr.result.flags.items():
        click.echo(f"warning: {f.name}: {count} particle(s): {reason}", err=True)
    click.echo(_summary_line(dr, out))
    line = stored_summary_line(dr.stored)
    if line:
        click.echo(f"{f.name}: {line}")


def _summary_line(dr, out) -> str:
    import numpy as np

    parts = [f"{dr.dump.path.name}: ieos {dr.ieos} ({dr.model.name}), {dr.density.size} particles -> {out}"]
    t = dr.result.get("temperature")
    if t is not None and np.isfinite(t).any():
        parts.append(f"T {np.nanmin(t):.4g}..{np.nanmax(t):.4g} K")
    return "; ".join(parts)
