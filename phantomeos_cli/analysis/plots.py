"""Plots of recomputed EOS values a referee would accept, written as PNG (docs/plots.md).

Kinds (:data:`KINDS`):

* ``profile`` -- a quantity against radius from the EOS's own centre (registry: the origin, sink
  isink, the sinks' centre of mass), cylindrical R for discs, spherical r otherwise, x for shock tubes
  (see :func:`~phantomeos_cli.analysis.geometry.default_axis`); binned median with the 16-84
  percentile band over the particles; the prescribed law of locally isothermal EOS as a line; sinks
  marked;
* ``hist`` -- histogram of a quantity (a near-constant one: one bar labelled with its value);
* ``phase`` -- mass-weighted 2-D histogram of rho-T (or rho-P with ``quantity='pressure'``), log axes;
* ``map`` -- a cross-section (or density-weighted column average) of the quantity through the centre,
  rendered with sarracen's SPH interpolation; sinks marked;
* ``history`` -- T statistics (median, 16-84 band, min/max, mass-weighted mean) against time over a run.

Units: physical by default where the dump has them (au for discs, R_sun for stars, yr/d/h for time,
g/cm^3, dyn/cm^2, km/s; :mod:`.display`), ``system='cgs'`` or ``'code'`` otherwise.  Every figure's
title names the dump, its time, ieos and the EOS; every axis says its unit; no axis carries an offset.
``data=`` writes the numbers drawn as CSV (bin edges and statistics, counts, cells, pixels).

Modules: :mod:`.plot_data` gathers, :mod:`.plot_style` labels and formats, :mod:`.plot_figures`
draws profile/histogram/phase, :mod:`.plot_map` and :mod:`.plot_history` the map and the history;
this module picks the kind and writes the files.

Memory: the dump is evaluated chunk by chunk and only what the plot draws is kept (positions, the
quantity, density and mass: ~56 bytes per particle; a map keeps only the particles in its window).
matplotlib is used through its object interface with the Agg canvas (no pyplot); PNG and CSV files are
written atomically and never over an input.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..errors import ParameterError
from .plot_data import Gathered, gather
from .plot_figures import histogram_figure, phase_figure, profile_figure, radial_profile
from .plot_history import history_figure, history_table
from .plot_map import map_figure
from .plot_style import DEFAULT_DPI, DEFAULT_SIZE, PLOT_QUANTITIES, canonical_quantity, tick_text

KINDS = ("profile", "hist", "phase", "map", "history")
#: the figures' own modules: plot_data (gathering), plot_style (labels, ticks), plot_figures (profile,
#: histogram, phase), plot_map, plot_history; their public names are importable from here
__all__ = ["KINDS", "PLOT_QUANTITIES", "Gathered", "canonical_quantity", "default_plot_path", "gather",
           "histogram_figure", "history_figure", "history_table", "map_figure", "phase_figure", "plot",
           "plot_histogram", "plot_profile", "profile_figure", "radial_profile", "save_png", "tick_text",
           "write_data"]


# -------------------------------------------------------------------------------------------- writing
def default_plot_path(dump_path, quantity: str, kind: str) -> Path:
    """DUMP.<quantity>.<kind>.png beside the dump."""
    p = Path(dump_path)
    return p.with_name(f"{p.name}.{canonical_quantity(quantity)}.{kind}.png")


def save_png(fig, out_path, inputs=()) -> Path:
    """Write ``fig`` as PNG to ``out_path`` atomically, never over one of ``inputs``."""
    from ..io.atomic import atomic_output

    out_path = Path(out_path)
    if out_path.suffix.lower() != ".png":
        raise ParameterError(f"{out_path}: plots are written as PNG; give an output name ending in .png")
    with atomic_output(out_path, inputs) as tmp:
        fig.savefig(tmp, format="png", dpi=fig.dpi)
    return out_path


def write_data(data: dict, out_path, header_lines=(), inputs=()) -> Path:
    """The numbers drawn as CSV: '# ' comment lines, a header row, one row per bin/cell/pixel/dump."""
    import csv
    import io

    from ..io.atomic import atomic_output

    out_path = Path(out_path)
    if out_path.suffix.lower() != ".csv":
        raise ParameterError(f"{out_path}: --data is written as CSV; give a name ending in .csv")
    names = list(data)
    n = len(data[names[0]]) if names else 0
    buf = io.StringIO()
    from ..errors import one_line
    from ..io.text import csv_text, safe_text

    for line in header_lines:
        buf.write(f"# {one_line(safe_text(line))}\n")  # a newline or undecodable byte of a name stays in its line
    w = csv.writer(buf, lineterminator="\n")
    w.writerow([csv_text(k) for k in names])
    for i in range(n):
        w.writerow([_csv(data[k][i]) for k in names])
    with atomic_output(out_path, inputs) as tmp:
        Path(tmp).write_text(buf.getvalue(), encoding="utf-8")
    return out_path


def _csv(v):
    from ..io.text import csv_text

    if isinstance(v, str):
        return csv_text(v)  # text cells: no spreadsheet formulas, no undecodable bytes
    if isinstance(v, (float, np.floating)):
        return repr(float(v)) if math.isfinite(v) else "nan"
    if isinstance(v, (np.integer,)):
        return int(v)
    return v


def _inputs(g) -> list:
    return [g.dump.path] + ([g.plan.infile_path] if g.plan.infile_path else [])


def plot(dump, out_path=None, *, kind: str = "profile", quantity: str = "temperature", system: str = "physical",
         centre=None, axis=None, data=None, size=DEFAULT_SIZE, dpi: int = DEFAULT_DPI, column: bool = False,
         infile=None, overrides=None, tables=None, chunk=None, select=None, window=None) -> tuple[Path, dict]:
    """Make and write one plot of one dump (``kind`` other than history) or of a run (``history``:
    ``dump`` is a list of dumps); returns (PNG path, info).  Default path: DUMP.<quantity>.<kind>.png;
    ``data``: a CSV path for the numbers drawn."""
    if kind not in KINDS:
        raise ParameterError(f"plot kind {kind!r}: choose one of {', '.join(KINDS)}")
    if data is not None and Path(data).suffix.lower() != ".csv":  # before anything is drawn or written
        raise ParameterError(f"{data}: --data is written as CSV; give a name ending in .csv")
    if data is not None and out_path is not None and Path(data) == Path(out_path):
        raise ParameterError(f"{data}: --data and -o name the same file; give two names")
    q = canonical_quantity(quantity)
    common = dict(infile=infile, overrides=overrides, tables=tables)
    if kind == "history":
        dumps = list(dump) if isinstance(dump, (list, tuple)) else [dump]
        fig, info = history_figure(dumps, system=system, size=size, dpi=dpi, chunk=chunk, **common)
        first = Path(getattr(dumps[0], "path", dumps[0]))
        stem = first.stem if first.suffix == ".csv" else first.name.rsplit("_", 1)[0]  # a run summary, or dumps
        out = Path(out_path) if out_path is not None else first.with_name(f"{stem}.temperature.history.png")
        inputs = [Path(getattr(d, "path", d)) for d in dumps]
        head = [f"T statistics [K] of {info['n_dumps']} dumps against time ({info['time_unit']})"]
    elif kind == "map":
        fig, info = map_figure(dump, q, system=system, centre=centre, column=column, size=size, dpi=dpi,
                               chunk=chunk, window=window, select=select, **common)
        p = Path(getattr(dump, "path", dump))
        out = Path(out_path) if out_path is not None else default_plot_path(p, q, kind)
        inputs = [p]
        head = [f"{p.name}: {q} map [{info['unit']}], pixel centres x, y [{info['x_unit']}]; nan: no particle"]
    else:
        g = gather(dump, q, centre=centre, chunk=chunk, also=("temperature",) if kind == "phase" and q == "density"
                   else (), select=select, **common)
        if kind == "profile":
            fig, info = profile_figure(g, q, system=system, axis=axis, size=size, dpi=dpi)
            head = [f"{g.dump.path.name}: {q} [{info['y_unit']}] binned in {info['axis']} [{info['x_unit']}] "
                    f"about {info['centre']}; median and 16/84 percentiles per bin, drawn at each bin's median "
                    f"{info['axis']} (r_median)"
                    + (f"; law: the prescribed value (mid-plane) at each bin's median {info['axis']} (r_median)"
                       if info["law"] else ""),
                    f"bins holding fewer than {info['min_count']} particles (column count) have no r_median, "
                    f"median, percentiles or law: nan"]
        elif kind == "hist":
            fig, info = histogram_figure(g, q, system=system, size=size, dpi=dpi)
            head = [f"{g.dump.path.name}: histogram of {q} [{info['unit']}]; counts sum to {info['n_shown']}"]
        else:
            fig, info = phase_figure(g, q, system=system, size=size, dpi=dpi)
            head = [f"{g.dump.path.name}: mass fraction per cell (non-empty cells) of density [{info['x_unit']}] "
                    f"and {q} [{info['y_unit']}]"]
        out = Path(out_path) if out_path is not None else default_plot_path(g.dump.path, q, kind)
        inputs = _inputs(g)
    png = save_png(fig, out, inputs)
    if data is not None and info.get("data") is not None:
        try:
            info["data_path"] = write_data(info["data"], data, head, inputs + [png])
        except BaseException:  # the command failed: it leaves no half of its output behind
            Path(png).unlink(missing_ok=True)
            raise
    return png, info


def plot_profile(dump, out_path=None, *, quantity: str = "temperature", **kwargs) -> Path:
    """Profile plot of ``quantity`` against radius, written as PNG; returns its path."""
    return plot(dump, out_path, kind="profile", quantity=quantity, **kwargs)[0]


def plot_histogram(dump, out_path=None, *, quantity: str = "temperature", **kwargs) -> Path:
    """Histogram of ``quantity``, written as PNG; returns its path."""
    return plot(dump, out_path, kind="hist", quantity=quantity, **kwargs)[0]
