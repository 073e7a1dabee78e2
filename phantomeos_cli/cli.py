"""The ``phantom-eos`` command line: thin wrappers over the library.

Library errors (:class:`~phantomeos_cli.errors.PhantomEOSError`) become one-line messages with a
non-zero exit; nothing the user can cause prints a traceback.
"""
from __future__ import annotations

import functools
import re
import sys
from pathlib import Path

import click

QUANTITY_CHOICES = ("pressure", "sound_speed", "temperature", "gamma", "mu")
_DUMP_NAME = re.compile(r"^.+_\d+(\.h5)?$")


def _library_errors(func):
    """Turn library and I/O errors into click errors (one line, exit 1)."""

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        from .errors import PhantomEOSError

        try:
            return func(*args, **kwargs)
        except PhantomEOSError as exc:
            raise click.ClickException(str(exc)) from None
        except OSError as exc:
            raise click.ClickException(f"{exc.filename or ''}: {exc.strerror or exc}") from None
        except MemoryError:
            raise click.ClickException("out of memory; process fewer dumps at once or ask for fewer --quantities") from None

    return wrapper


def _check_tables_dir(ctx, param, value):
    """--tables must be a folder: a one-line error (click's own check printed the usage block)."""
    if value is not None and Path(value).exists() and not Path(value).is_dir():
        raise click.ClickException(f"--tables {value}: is a file; give the folder holding Phantom's table files "
                                   f"(a Phantom checkout, its data/eos, or the folder itself)")
    return value


def _check_infile(ctx, param, value):
    """--infile must be a file: a one-line error (click's own check printed the usage block)."""
    if value is not None and Path(value).is_dir():
        raise click.ClickException(f"--infile {value}: is a folder; give the run's .in file (e.g. {Path(value) / 'disc.in'})")
    return value


def parameter_options(func):
    """Options shared by every command that evaluates an EOS (defined once)."""
    func = click.option("--strict", is_flag=True,
                        help="Fail instead of writing NaN where Phantom would stop (fatal) or a solver fails.")(func)
    func = click.option("--tables", type=click.Path(), default=None, callback=_check_tables_dir,
                        help="Folder with Phantom's EOS tables (ieos 10, 15, 16, 24): a Phantom checkout, its "
                             "data/eos, or the folder itself. Default: $PHANTOM_EOS_TABLES.")(func)
    func = click.option("--set", "set_", multiple=True, metavar="NAME=VALUE",
                        help="Override a parameter (Phantom's names: ieos, mu, gamma, polyk, qfacdisc, X, Z, ...). "
                             "Beats the .in file, which beats the dump header, which beats Phantom's default. "
                             "Repeatable.")(func)
    func = click.option("--infile", type=click.Path(), default=None, callback=_check_infile,
                        help="The run's .in file (default: found beside the dump by Phantom's naming, "
                             "disc_00100 -> disc.in).")(func)
    return func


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


def _expand_dumps(paths) -> list[Path]:
    out = []
    for p in map(Path, paths):
        if p.is_dir():
            found = sorted(f for f in p.iterdir() if f.is_file() and _DUMP_NAME.match(f.name))
            if not found:
                raise click.ClickException(f"{p}: no Phantom dumps (files named like prefix_00100) in this folder")
            out.extend(found)
        else:
            out.append(p)
    return out


@cli.command()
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
@_library_errors
def recompute(dumps, output, quantities, units_system, fmt, infile, set_, tables, strict):
    """Recompute the EOS for each DUMP (files, or folders of dumps) and write DUMP.eos.h5 (or DUMP.eos).

    Each output holds density, pressure, sound_speed, temperature (and gamma, mu where the EOS
    yields them), one row per gas or boundary particle in dump order, with 'index' (1-based
    position in the dump) and every parameter used, with its source. Input dumps are never
    modified; outputs are written atomically.
    """
    from .errors import PhantomEOSError
    from .params import parse_set_options

    overrides = parse_set_options(set_)
    qs = [q.strip() for q in quantities.split(",") if q.strip()] if quantities else None
    files = _expand_dumps(dumps)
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
    from .output import SUFFIXES, output_path_for, write_h5
    from .output_phantom import write_phantom_dump
    from .pipeline import recompute_dump
    from .stored import summary_line as stored_summary_line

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


@cli.command()
@click.argument("dump", type=click.Path())
@parameter_options
@_library_errors
def info(dump, infile, set_, tables, strict):
    """Show what DUMP holds (particles, sinks, units, ieos) and each EOS parameter with its source."""
    import numpy as np

    from .eos import get_model
    from .errors import PhantomEOSError
    from .infile import infile_for_dump, read_infile
    from .params import parse_set_options, resolve
    from .pipeline import decide_ieos, gas_mask
    from .reader import read_dump

    d = read_dump(dump)
    overrides = parse_set_options(set_)
    inpath = Path(infile) if infile else infile_for_dump(d.path)
    indict = read_infile(inpath) if inpath else {}
    warns = []
    ieos = decide_ieos(d, indict, overrides, warns, inpath)
    # everything that can fail is done before printing, so a bad input gives only the error line
    try:
        model = get_model(ieos)
        overrides.pop("ieos", None)
        p = resolve(model, header=d.header, infile=indict, overrides=overrides, infile_name=str(inpath or ".in"))
    except PhantomEOSError as exc:
        raise PhantomEOSError(str(exc) if str(d.path) in str(exc) else f"{d.path}: {exc}") from None
    sink_rows = d.sink_array()
    u = d.units
    itype = d.itype()
    n_gas = int(np.count_nonzero(gas_mask(d)))
    click.echo(f"dump:      {d.path} ({d.format}; {d.file_identifier.strip()})")
    click.echo(f"time:      {d.header.get('time', float('nan'))}")
    types = ", ".join(f"itype {t}: {int(np.count_nonzero(itype == t))}" for t in np.unique(itype))
    click.echo(f"particles: {d.n} active ({types}); {n_gas} get EOS values")
    click.echo(f"sinks:     {d.nsink}")
    for i, row in enumerate(sink_rows, 1):
        click.echo(f"  sink {i}: x={row[0]:.6g} y={row[1]:.6g} z={row[2]:.6g} m={row[3]:.6g}")
    click.echo(f"units:     udist={u.udist:.6g} cm  umass={u.umass:.6g} g  utime={u.utime:.6g} s")
    click.echo(f"           density {u.unit_density:.6g} g/cm^3, pressure {u.unit_pressure:.6g} dyn/cm^2, "
               f"velocity {u.unit_velocity:.6g} cm/s, specific energy {u.unit_ergg:.6g} erg/g")
    click.echo(f"columns:   {', '.join(d.columns)}")
    click.echo(f"infile:    {inpath or 'none found (give --infile)'}")
    click.echo(f"ieos:      {ieos} ({model.name}); header says {d.header.get('ieos')}, .in says {indict.get('ieos')}")
    for w in warns:
        click.echo(f"warning:   {w}")
    click.echo("parameters:")
    for spec in model.parameters:
        click.echo(f"  {spec.name:<10} = {p.values[spec.name]!r:<24} [{p.sources[spec.name]}]  {spec.doc}")
    missing = []
    if "u" in model.needs and not d.has("u"):
        missing.append("u (not stored in this dump)")
    if "sinks" in model.needs and d.nsink == 0:
        missing.append("sink particles")
    if "tables" in model.needs | model.optional:
        from .tables import run_directories, search_bases

        with run_directories([d.path.parent]):
            where = search_bases(tables)
        click.echo(f"tables:    looked for in {', '.join(map(str, where))} (each as the folder itself, or a Phantom "
                   f"checkout / data/eos); set with --tables DIR or $PHANTOM_EOS_TABLES")
    click.echo(f"needs:     {', '.join(sorted(model.needs))}" + (f"; still missing: {', '.join(missing)}" if missing else ""))
    click.echo(f"yields:    {', '.join(sorted(model.yields))}")


@cli.command("list-eos")
@_library_errors
def list_eos():
    """List every supported ieos with what it needs and yields."""
    from .eos import all_models

    for ieos, m in all_models().items():
        click.echo(f"{ieos:>3}  {m.name}")
        click.echo(f"     needs {', '.join(sorted(m.needs))}; yields {', '.join(sorted(m.yields))}; "
                   f"parameters {', '.join(m.param_names()) or '-'}")


from .cli_extra import register_extra; register_extra(cli)  # noqa: E402,E702  plot, check


def main():  # console-script entry point
    cli(prog_name="phantom-eos")


if __name__ == "__main__":
    sys.exit(main())
