"""``phantom-eos info``: what a dump holds and what its EOS needs, each parameter with its source."""
from __future__ import annotations

from pathlib import Path

import click

from .options import echo, library_errors, parameter_options, set_overrides


@click.command()
@click.argument("dump", type=click.Path())
@parameter_options
@library_errors
def info(dump, infile, set_, tables, strict):
    """Show what DUMP holds (particles, sinks, units, ieos) and each EOS parameter with its source."""
    import numpy as np

    from ..eos import get_model
    from ..errors import PhantomEOSError
    from ..io.infile import infile_for_dump, read_infile
    from ..io.read import read_dump
    from ..params import resolve
    from ..pipeline import decide_ieos, gas_mask, temperature_start

    d = read_dump(dump)
    overrides = set_overrides(set_)
    inpath = Path(infile) if infile else infile_for_dump(d.path)
    indict = read_infile(inpath) if inpath else {}
    warns = []
    ieos = decide_ieos(d, indict, overrides, warns, inpath)
    # everything that can fail is done before printing, so a bad input gives only the error line
    try:
        model = get_model(ieos)
        overrides.pop("ieos", None)
        p = resolve(model, header=d.header, infile=indict, overrides=overrides, infile_name=str(inpath or ".in"),
                    strict=strict)
    except PhantomEOSError as exc:
        raise type(exc)(str(exc) if str(d.path) in str(exc) else f"{d.path}: {exc}") from None
    sink_rows = d.sink_array()
    u = d.units
    itype = d.itype()
    n_gas = int(np.count_nonzero(gas_mask(d)))
    echo(f"dump:      {d.path} ({d.format}; {d.file_identifier.strip()})")
    echo(f"time:      {d.header.get('time', float('nan'))}")
    types = ", ".join(f"itype {t}: {int(np.count_nonzero(itype == t))}" for t in np.unique(itype))
    echo(f"particles: {d.n} active ({types}); {n_gas} get EOS values")
    echo(f"sinks:     {d.nsink}")
    for i, row in enumerate(sink_rows, 1):
        echo(f"  sink {i}: x={row[0]:.6g} y={row[1]:.6g} z={row[2]:.6g} m={row[3]:.6g}")
    echo(f"units:     udist={u.udist:.6g} cm  umass={u.umass:.6g} g  utime={u.utime:.6g} s")
    echo(f"           density {u.unit_density:.6g} g/cm^3, pressure {u.unit_pressure:.6g} dyn/cm^2, "
               f"velocity {u.unit_velocity:.6g} cm/s, specific energy {u.unit_ergg:.6g} erg/g")
    echo(f"columns:   {', '.join(d.columns)}")
    echo(f"infile:    {inpath or 'none found (give --infile)'}")
    echo(f"ieos:      {ieos} ({model.name}); header says {d.header.get('ieos')}, .in says {indict.get('ieos')}")
    for w in warns:
        echo(f"warning:   {w}")
    echo("parameters:")
    for spec in model.parameters:
        echo(f"  {spec.name:<10} = {p.values[spec.name]!r:<24} [{p.sources[spec.name]}]  {spec.doc}")
    missing = []
    if "u" in model.needs and not d.has("u"):
        missing.append("u (not stored in this dump)")
    if "sinks" in model.needs and d.nsink == 0:
        missing.append("sink particles")
    if "tables" in model.needs | model.optional:
        from ..eos.tables import run_directories, search_bases

        with run_directories([d.path.parent]):
            where = search_bases(tables)
        echo(f"tables:    looked for in {', '.join(map(str, where))} (each as the folder itself, or a Phantom "
                   f"checkout / data/eos); set with --tables DIR or $PHANTOM_EOS_TABLES")
    echo(f"needs:     {', '.join(sorted(model.needs))}" + (f"; still missing: {', '.join(missing)}" if missing else ""))
    echo(f"yields:    {', '.join(sorted(model.yields))}")
    from ..eos.derived.spec import provided

    if provided(model):
        echo(f"derived:   {', '.join(provided(model))} (ask with -q)")
    start = temperature_start(model, d.has("temperature"))
    if start is not None:
        echo(f"T start:   {start}")
