"""``phantom-eos recompute``: P, T and cs for each dump or run folder, written beside them (or to -o)."""
from __future__ import annotations

import sys
from pathlib import Path

import click

from .options import (
    QUANTITY_CHOICES,
    echo,
    library_errors,
    parameter_options,
    quantity_help,
    run_options,
    selection_options,
    selection_text,
    set_overrides,
)


@click.command()
@click.argument("dumps", nargs=-1, required=True, type=click.Path())
@click.option("-o", "--output", type=click.Path(), default=None,
              help="Output file (one dump), or folder (several dumps, or a path ending in /; created if "
                   "needed). Default: DUMP.eos.h5 beside each dump.")
@click.option("-q", "--quantities", default=None, metavar="LIST",
              help="Comma-separated subset, by name or alias, of: " + quantity_help(QUANTITY_CHOICES)
                   + " (default: all the EOS yields; the derived quantities, entropy onwards, only when asked, where "
                   "the EOS gives them: see list-eos).")
@click.option("--units", "units_system", type=click.Choice(["code", "cgs"]), default=None,
              help="Units of the written columns (temperature is always K). Default: code; cgs for --format "
                   "splash (splash shows the dump's own columns in physical units, and cannot label ours).")
@click.option("--format", "fmt", type=click.Choice(["h5", "splash", "phantom"]), default="h5", show_default=True,
              help="h5: DUMP.eos.h5 with the EOS columns only (h5py, swiftsimio). splash: DUMP.cols, a text "
                   "sidecar (about 17 bytes a value) that splash v4 shows beside the untouched native dump "
                   "(splash 3.x ignores it; splash 4.0.0 stops on MPI dumps). "
                   "phantom: DUMP.eos, a copy of the native dump with pressure, csound, temperature (...) "
                   "added as particle arrays, for any splash or sarracen (code units).")
@click.option("--force", is_flag=True, help="Redo outputs that are up to date (by default they are skipped).")
@click.option("--no-history", is_flag=True,
              help="Do not write the run summary phantom-eos-run.csv (T, P, cs statistics per dump).")
@selection_options
@run_options
@parameter_options
@library_errors
def recompute(dumps, output, quantities, units_system, fmt, force, no_history, select, box, jobs, scheduler,
              threads, chunk, quiet, profile, infile, set_, tables, strict):
    """Recompute the EOS for each DUMP (files, or run folders of dumps) and write DUMP.eos.h5 (or DUMP.cols, DUMP.eos).

    Each output holds density, pressure, sound_speed, temperature (and gamma, mu where the EOS
    yields them), one row per gas or boundary particle in dump order, with 'index' (1-based
    position in the dump) and every parameter used, with its source. Input dumps are never
    modified; outputs are written atomically.

    \b
    A run folder: every dump in it (prefix_NNNNN, native or .h5; the native one when both exist),
    oldest first, on -j worker processes (or a dask cluster, --scheduler), resumably: an output
    that records the same dump, .in file, version and options is skipped (--force redoes it).
    Ctrl-C or SIGTERM stop cleanly (no partial files); rerun to finish. A dump that fails does not
    stop the others; the run ends with one line per failure and exit status 1. The run's thermal
    history, one row per dump, goes to phantom-eos-run.csv in the run (or -o) folder.

    \b
    Examples:
      phantom-eos recompute disc_00100                 # disc_00100.eos.h5
      phantom-eos recompute disc_00100 --format splash # disc_00100.cols: splash disc_00100 shows them
      phantom-eos recompute run/ -j 2                  # every dump of run/, 2 processes
      phantom-eos recompute run/ -o eos/ --scheduler tcp://head:8786
      phantom-eos recompute disc_00100 --select 'R < 10 au and abs(z) < 0.1*R'
    """
    from ..batch import recompute_run

    overrides = set_overrides(set_)
    if units_system is None:
        units_system = "cgs" if fmt == "splash" else "code"
    qs = [q.strip() for q in quantities.split(",") if q.strip()] if quantities else None
    options = {"infile": infile, "overrides": overrides, "quantities": qs, "system": units_system, "fmt": fmt,
               "tables": tables, "strict": strict, "chunk": chunk, "threads": threads,
               "select": selection_text(select, box)}
    files = [Path(d) for d in dumps]
    from ..batch import too_many_jobs
    from ..parallel import available_cores

    if jobs is not None and not scheduler and jobs > available_cores():  # said before the work starts
        echo(f"warning: {too_many_jobs(jobs, available_cores())}", err=True)
        jobs = available_cores()
    bar = _Progress(quiet)
    report = recompute_run(files, output, jobs=jobs, scheduler=scheduler, force=force, history=not no_history,
                           on_result=lambda r: bar.result(r, profile), on_start=bar.start, **options)
    bar.close()
    for text, count in report.warnings.items():
        if count == 1:  # one dump's warning, with its name (the generic text says DUMP)
            echo(f"warning: {report.warning_examples.get(text, text)}", err=True)
        else:
            echo(f"warning: {text.replace('DUMP', 'each dump')} ({count} dumps)", err=True)
    single = report.total == 1
    if report.failed and single and not report.interrupted:
        raise click.ClickException(report.failed[0][1])  # one dump: its error is the one line
    if not single or report.interrupted:
        parts = [f"{len(report.done)} recomputed", f"{len(report.skipped)} up to date (skipped; --force redoes them)"]
        if report.failed:
            parts.append(f"{len(report.failed)} failed")
        rate = (f"; {report.particles / report.seconds:.3g} particles/s"
                if report.seconds > 0 and report.particles else "")
        echo(f"{report.total} dump(s): {', '.join(parts)}{rate}"
             + (f"; run summary: {report.history}" if report.history and report.history_written else ""),
             err=bool(quiet))
    if report.interrupted:
        echo(f"stopped by {report.interrupted}: {len(report.done) + len(report.skipped)} dump(s) done, "
             f"{report.left} left; no partial files remain; rerun the same command to finish", err=True)
        sys.exit(130 if report.interrupted == "SIGINT" else 143)
    for _name, error in report.failed:
        echo(f"error: {error}", err=True)
    if report.failed:
        names = ", ".join(n for n, _ in report.failed[:5]) + (", ..." if len(report.failed) > 5 else "")
        others = []
        if report.done:
            others.append(f"{len(report.done)} written")
        if report.skipped:
            others.append(f"{len(report.skipped)} up to date")
        rest = f"; the others: {', '.join(others)}" if others else "; nothing was written"
        raise click.ClickException(f"{len(report.failed)} of {report.total} dumps failed ({names}){rest}")


class _Progress:
    """A progress bar on a terminal (dumps done/total, particles/s, ETA), plain lines otherwise."""

    def __init__(self, quiet: bool):
        self.quiet = quiet
        self.bar = None
        self.tty = sys.stderr.isatty() and not quiet

    def start(self, total: int) -> None:
        if self.tty and total > 1:
            from tqdm import tqdm

            self.bar = tqdm(total=total, unit="dump", dynamic_ncols=True, file=sys.stderr,
                            bar_format="{l_bar}{bar}| {n_fmt}/{total_fmt} dumps [{elapsed}<{remaining}{postfix}]")
            self.particles = 0

    def result(self, r, profile: bool) -> None:
        """Terminal lines for one :class:`~phantomeos_cli.batch.DumpOutcome`."""
        from ..analysis.stored import summary_line as stored_line
        from ..batch import profile_line, summary_line

        name = r.name
        if r.status == "done":
            for tag in r.tags.values():
                if tag.endswith("_eos"):
                    self._line(f"note: {name}: the dump already stores {tag[:-4]}; recomputed values written as "
                               f"{tag}", err=True)
            for reason, count in r.flags.items():
                self._line(f"warning: {name}: {count} particle(s): {reason}", err=True)
            if not self.quiet:
                self._line(summary_line(r))
                line = stored_line(r.stored, r.ieos)
                if line:
                    self._line(f"{name}: {line}")
            if profile:
                self._line(profile_line(r), err=True)
        elif r.status == "skipped" and not self.quiet:
            self._line(f"{name}: up to date, skipped ({r.out})")
        if self.bar is not None:
            self.particles += r.n
            el = self.bar.format_dict.get("elapsed") or 0
            if el > 0:
                self.bar.set_postfix_str(f"{self.particles / el:.3g} particles/s", refresh=False)
            self.bar.update(1)

    def _line(self, text: str, err: bool = False) -> None:
        if self.bar is not None:
            self.bar.write(text, file=sys.stderr if err else sys.stdout)
        else:
            echo(text, err=err)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
