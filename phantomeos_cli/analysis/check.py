"""Sanity checks of a run's recomputed EOS values: :func:`check_dump` -> :class:`DumpCheck`,
:func:`check_run` -> a list of them with the run-level test added.  docs/check.md explains every
check, its threshold and why, the exit statuses and the JSON schema (:data:`SCHEMA_VERSION`).

Each dump is evaluated chunk by chunk (:meth:`phantomeos_cli.pipeline.Plan.results`): memory stays
bounded for any N (what is held: :mod:`.checks.accumulate`).  The checks live in
:mod:`phantomeos_cli.analysis.checks`, one module per purpose: what the dump holds and the EOS needs
(:mod:`.checks.basic`), the prescribed law (:mod:`.checks.law`), stored against recomputed
(:mod:`.checks.stored_check`), and the physics the dump carries: a disc's vertical hydrostatic
equilibrium (:mod:`.checks.disc`), the composition against T (:mod:`.checks.composition`), a
self-gravitating body's virial balance (:mod:`.checks.virial`); what was assumed
(:mod:`.checks.assumptions`); the run-level jump (:mod:`.checks.run`).

A check's status is ``pass``, ``warn``, ``fail`` or ``n/a``; a dump's status is the worst of its
checks, or ``error`` when it could not be read or evaluated.  The per-EOS facts (plausible
temperatures, the centre, the floor, the prescribed law) come from the registry.
"""
from __future__ import annotations

import math
from pathlib import Path

from .checks.accumulate import CHECKED  # noqa: F401
from .checks.law import FLOOR_WARN_FRACTION, LAW_RTOL, OFFSET_WARN, SLOPE_TOLERANCE  # noqa: F401
from .checks.report import (  # noqa: F401 - the public names of the check report
    _RANK,
    ERROR,
    EXIT_FAILED,
    EXIT_OK,
    EXIT_UNREADABLE,
    EXIT_USAGE,
    FAIL,
    NA,
    PASS,
    SCHEMA,
    SCHEMA_VERSION,
    WARN,
    Check,
    DumpCheck,
)
from .checks.run import JUMP_FACTOR, JUMP_STATISTICS, add_jump_checks  # noqa: F401


def check_dump(dump, *, infile=None, overrides=None, tables=None, tmin: float | None = None,
               tmax: float | None = None, chunk: int | None = None, threads: int | None = None,
               select=None) -> DumpCheck:
    """Check one dump (a path or a :class:`~phantomeos_cli.io.dump.Dump`).  Read or evaluation errors
    are returned in :attr:`DumpCheck.error` (status 'error'), not raised.  ``tmin``/``tmax`` [K]
    replace the registry's plausible range for the EOS (either alone keeps the other bound);
    ``select``: check only the particles a selection keeps (see :mod:`phantomeos_cli.selection`)."""
    from ..constants import gg
    from ..errors import PhantomEOSError
    from ..io.infile import read_infile
    from ..pipeline import DEFAULT_CHUNK, plan
    from ..quantities import QUANTITY_DIMENSIONS
    from ..units import code_unit_text
    from .checks import assumptions as asm
    from .checks import basic
    from .checks.accumulate import Accumulator
    from .checks.composition import composition_check
    from .checks.disc import disc_check
    from .checks.law import law_check
    from .checks.stored_check import stored_check
    from .checks.virial import virial_check
    from .display import has_physical_units, length_unit, time_record, time_text
    from .geometry import eos_centre

    path = Path(getattr(dump, "path", dump))
    rep = DumpCheck(dump=path)
    try:
        pl = plan(dump, infile=infile, overrides=overrides, tables=tables, strict=False, select=select)
        sinks = pl.dump.sink_array()
        centre = eos_centre(pl.model, pl.params, sinks)
        t_range = pl.model.temperature_range
        if tmin is not None or tmax is not None:
            lo, hi = t_range if t_range is not None else (0.0, math.inf)
            t_range = (float(tmin) if tmin is not None else lo, float(tmax) if tmax is not None else hi)
        infile_dict = {}
        if pl.infile_path is not None:
            try:
                infile_dict = read_infile(pl.infile_path)
            except (PhantomEOSError, OSError):
                infile_dict = {}
        physical = has_physical_units(pl.dump.units)
        units = pl.dump.units
        gcode = gg * units.umass * units.utime ** 2 / units.udist ** 3  # G in code units (Phantom's get_G_code)
        acc = Accumulator(pl, centre, sinks, infile=infile_dict, overrides=dict(overrides or {}), physical=physical,
                          gcode=gcode)
        for cr in pl.results(chunk or DEFAULT_CHUNK, threads):
            acc.update(cr, t_range)
    except (PhantomEOSError, OSError) as exc:
        rep.error = str(exc) if isinstance(exc, PhantomEOSError) else f"{exc.filename or path}: {exc.strerror or exc}"
        return rep
    except MemoryError:
        rep.error = "out of memory; give a smaller --chunk"
        return rep
    if acc.n == 0:
        rep.error = f"{pl.dump.path}: no gas particles (itype 1 or 3 with h > 0) to check"
        return rep
    units = pl.dump.units
    disc = pl.model.geometry == "disc" or sinks.shape[0] > 0
    length = length_unit(units, "physical", disc=disc)
    rep.ieos, rep.eos_name, rep.n_gas = pl.ieos, pl.model.name, acc.n
    rep.time = time_record(pl.dump.header.get("time"), units)
    rep.time_text = time_text(pl.dump.header.get("time"), units)
    rep.units = {"udist": units.udist, "umass": units.umass, "utime": units.utime, "physical": physical}
    rep.infile = str(pl.infile_path) if pl.infile_path else None
    for q, s in acc.stats.items():
        dim = "density" if q == "density" else QUANTITY_DIMENSIONS[q]
        d = s.as_dict()
        d["units"] = code_unit_text(dim)
        d["cgs_factor"] = units.cgs_factor(dim)
        rep.statistics[q] = d
    infile_check, covered = basic.infile_check(pl)
    rep.checks = [basic.finite_check(acc), basic.negative_check(acc), basic.flag_check(acc, length),
                  basic.temperature_check(acc, t_range, physical, asm.suspects(pl, "all")), basic.units_check(pl),
                  law_check(acc, length, asm.suspects(pl, "cs")),
                  stored_check(acc, asm.suspects(pl, "all")),
                  disc_check(acc, pl, sinks, infile_dict, gcode, length, asm.suspects(pl, "cs")),
                  composition_check(acc, pl, physical, asm.suspects(pl, "T")),
                  virial_check(acc, pl, sinks, infile_dict, asm.suspects(pl, "cs")),
                  infile_check, basic.needs_check(pl, sinks)]
    notes = [w for w in pl.warnings + acc.result_warnings if w not in covered and not w.startswith("no .in file")]
    rep.warnings = list(dict.fromkeys(pl.warnings + acc.result_warnings))
    if notes:
        rep.checks.append(Check("notes", WARN, "; ".join(notes), {"warnings": notes}))
    rep.assumptions = asm.parameter_assumptions(pl) + acc.assumptions + asm.not_applied(rep.checks)
    return rep


def check_run(dumps, *, jump_factor: float = JUMP_FACTOR, **kwargs) -> list:
    """:func:`check_dump` for each dump, then the run-level jump test when there are several."""
    reports = [check_dump(d, **kwargs) for d in dumps]
    if len(reports) > 1:
        add_jump_checks(reports, jump_factor)
    return reports


def exit_status(reports, strict: bool = False) -> int:
    """3 if a dump could not be read or evaluated, else 1 if a check failed (or warned, with
    ``strict``), else 0."""
    codes = [r.exit_status(strict) for r in reports]
    if EXIT_UNREADABLE in codes:
        return EXIT_UNREADABLE
    return EXIT_FAILED if EXIT_FAILED in codes else EXIT_OK


def to_json(reports, strict: bool = False) -> dict:
    """The JSON document ``check --json`` prints (schema in docs/check.md)."""
    from .._version import __version__

    return {"schema": SCHEMA, "schema_version": SCHEMA_VERSION, "phantom_eos_version": __version__,
            "strict": bool(strict), "exit_status": exit_status(reports, strict),
            "dumps": [r.as_dict() for r in reports]}
