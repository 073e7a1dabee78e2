"""Plots of recomputed EOS values: radial profiles and histograms, written as PNG.

Library functions take a :class:`~phantomeos_cli.pipeline.DumpResult` (what
:func:`~phantomeos_cli.pipeline.recompute_dump` returns)::

    dr = recompute_dump("disc_00100")
    plot_profile(dr)                       # -> disc_00100.temperature.profile.png beside the dump
    plot_histogram(dr, "T.png", quantity="pressure", system="cgs")
    fig, info = profile_figure(dr)         # a matplotlib Figure, to adjust or save yourself

Radius: spherical r from the origin for stars and spheres, cylindrical R = sqrt(x^2 + y^2) from the
origin for discs; a dump counts as a disc when it has sink particles or its EOS's registry entry
says geometry 'disc' (the locally isothermal discs).  ``geometry=`` overrides.  Particles whose value (or radius) is
NaN or infinite are left out of the plot and counted in its title.  An axis is logarithmic when
every shown value is positive and the 1st-99th percentile range spans at least a factor 10.

matplotlib is imported inside the functions (the CLI's ``--help`` stays fast) and only through its
object interface with the Agg canvas: no pyplot, so a caller's interactive backend is untouched.
PNG files are written atomically (temporary file in the same folder, then rename), never over an
input (the dump or the .in file), and not into folders without write bits.
"""
from __future__ import annotations

from pathlib import Path

import numpy as np

from ..quantities import QUANTITY_DIMENSIONS
from ..errors import ParameterError, UnsupportedEOSError

#: quantities a plot can show, with their physical dimension
PLOT_QUANTITIES = {
    "temperature": "temperature",
    "pressure": "pressure",
    "sound_speed": "velocity",
    "density": "density",
}
_ALIASES = {"T": "temperature", "P": "pressure", "cs": "sound_speed", "rho": "density", "spsound": "sound_speed"}
GEOMETRIES = ("spherical", "cylindrical")
KINDS = ("profile", "hist")

_PRETTY = {"temperature": "temperature T", "pressure": "pressure P", "sound_speed": "sound speed c_s",
           "density": "gas density rho"}


def canonical_quantity(quantity: str) -> str:
    q = _ALIASES.get(quantity, quantity)
    if q not in PLOT_QUANTITIES:
        raise ParameterError(f"cannot plot {quantity!r}; choose one of {', '.join(PLOT_QUANTITIES)}")
    return q


def geometry_for(dr, geometry: str | None = None) -> str:
    """'cylindrical' for discs (the EOS's registry geometry is 'disc', or the dump has sinks), else
    'spherical'; or ``geometry``."""
    if geometry is not None:
        if geometry not in GEOMETRIES:
            raise ParameterError(f"radius {geometry!r}: choose spherical or cylindrical")
        return geometry
    return "cylindrical" if (dr.dump.nsink > 0 or dr.model.geometry == "disc") else "spherical"


def gas_positions(dr) -> np.ndarray:
    """(N, 3) positions (code units) of the rows of ``dr``, in the same order."""
    from ..pipeline import gas_mask

    mask = gas_mask(dr.dump)
    if not np.array_equal(dr.dump.index[mask], dr.index):
        raise ValueError(f"{dr.dump.path}: cannot match the result rows to the dump's particles")
    return dr.dump.xyz()[mask]


def radius(dr, geometry: str) -> np.ndarray:
    """Spherical r or cylindrical R from the origin, code units, one per row of ``dr``."""
    xyz = gas_positions(dr)
    r2 = xyz[:, 0] * xyz[:, 0] + xyz[:, 1] * xyz[:, 1]
    if geometry == "spherical":
        r2 = r2 + xyz[:, 2] * xyz[:, 2]
    return np.sqrt(r2)


def _unit_text(dimension: str, units, system: str) -> str:
    from ..units import dataset_units

    if dimension == "length":  # not a written dataset, so not in output's table
        return "cm" if system == "cgs" else f"code units, udist = {units.udist:.4g} cm"
    text, _ = dataset_units(dimension, units, system)
    return text


def quantity_values(dr, quantity: str, system: str = "code") -> tuple[np.ndarray, str]:
    """(values in ``system`` units, axis label with units) of ``quantity`` for every row of ``dr``."""
    q = canonical_quantity(quantity)
    if system not in ("code", "cgs"):
        raise ParameterError(f"units {system!r}: choose code or cgs")
    if q == "density":
        arr = np.asarray(dr.density, dtype=np.float64)
    elif q in dr.result:
        arr = np.asarray(dr.result[q], dtype=np.float64)
    else:
        yields = ", ".join(sorted(set(dr.model.yields) & set(PLOT_QUANTITIES)) + ["density"])
        raise UnsupportedEOSError(f"ieos={dr.ieos} ({dr.model.name}) gave no {q} for {dr.dump.path.name}; "
                              f"choose -q from {yields}")
    dim = PLOT_QUANTITIES[q]
    assert q == "density" or QUANTITY_DIMENSIONS[q] == dim
    if system == "cgs":
        arr = arr * dr.dump.units.cgs_factor(dim)
    return arr, f"{_PRETTY[q]} [{_unit_text(dim, dr.dump.units, system)}]"


def wants_log(values: np.ndarray, factor: float = 10.0) -> bool:
    """Log axis when every value is positive and the 1st-99th percentile range spans >= ``factor``."""
    v = np.asarray(values)
    if v.size < 2 or not np.all(v > 0):
        return False
    lo, hi = np.percentile(v, [1.0, 99.0])
    return bool(hi >= factor * lo)


def radial_profile(r: np.ndarray, values: np.ndarray, *, nbins: int = 30, log: bool = False,
                   min_count: int = 3) -> dict:
    """Median and 16th/84th percentiles of ``values`` in ``nbins`` bins of ``r`` (finite inputs).

    Bins are log-spaced when ``log`` (r > 0 required) and linear otherwise, spanning [min r, max r];
    bins with fewer than ``min_count`` particles get NaN.  Returns edges, centres, count, median,
    p16, p84 (arrays; centres geometric for log bins)."""
    r = np.asarray(r, dtype=np.float64)
    v = np.asarray(values, dtype=np.float64)
    lo, hi = float(r.min()), float(r.max())
    if hi <= lo:
        hi = lo + (abs(lo) if lo else 1.0) * 1e-6
    if log:
        edges = np.geomspace(lo, hi, nbins + 1)
        centres = np.sqrt(edges[:-1] * edges[1:])
    else:
        edges = np.linspace(lo, hi, nbins + 1)
        centres = 0.5 * (edges[:-1] + edges[1:])
    which = np.clip(np.searchsorted(edges, r, side="right") - 1, 0, nbins - 1)
    order = np.argsort(which, kind="stable")
    counts = np.bincount(which, minlength=nbins)
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    med = np.full(nbins, np.nan)
    p16 = np.full(nbins, np.nan)
    p84 = np.full(nbins, np.nan)
    vs = v[order]
    for b in range(nbins):  # a loop over bins, not particles
        if counts[b] >= min_count:
            p16[b], med[b], p84[b] = np.percentile(vs[starts[b]:starts[b] + counts[b]], [16.0, 50.0, 84.0])
    return {"edges": edges, "centres": centres, "count": counts, "median": med, "p16": p16, "p84": p84}


def _excluded(values: np.ndarray, extra_bad: np.ndarray | None = None) -> tuple[np.ndarray, dict]:
    """Mask of plottable rows and {what: count} of excluded ones."""
    nan = np.isnan(values)
    inf = np.isinf(values)
    keep = ~(nan | inf)
    counts = {"NaN": int(nan.sum()), "inf": int(inf.sum())}
    if extra_bad is not None:
        bad_r = extra_bad & keep
        counts["non-finite radius"] = int(bad_r.sum())
        keep &= ~extra_bad
    return keep, {k: v for k, v in counts.items() if v}


def _subtitle(n_shown: int, excluded: dict) -> str:
    if excluded:
        ex = ", ".join(f"{v} {k}" for k, v in excluded.items())
        return f"{n_shown} particles shown; excluded: {ex}"
    return f"{n_shown} particles shown; none excluded (no NaN or inf)"


def _title(dr, quantity: str) -> str:
    t = dr.dump.header.get("time")
    tt = f", t = {float(t):.4g}" if t is not None else ""
    return f"{dr.dump.path.name}{tt}: {quantity} -- ieos {dr.ieos}, {dr.model.name}"


def _new_figure(figsize, dpi):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=figsize, dpi=dpi)
    FigureCanvasAgg(fig)
    return fig


def profile_figure(dr, quantity: str = "temperature", *, system: str = "code", geometry: str | None = None,
                   nbins: int = 30, max_points: int = 20000, figsize=(8.0, 5.5), dpi: int = 100):
    """(Figure, info) for ``quantity`` against radius: particle scatter, binned median, 16-84% band.

    ``info``: geometry, n_shown, excluded ({'NaN': n, 'inf': n, ...}), log_x, log_y, profile
    (:func:`radial_profile` output, in plotted units)."""
    q = canonical_quantity(quantity)
    geometry = geometry_for(dr, geometry)
    values, ylabel = quantity_values(dr, q, system)
    r = radius(dr, geometry)
    if system == "cgs":
        r = r * dr.dump.units.udist
    keep, excluded = _excluded(values, ~np.isfinite(r))
    rk, vk = r[keep], values[keep]
    fig = _new_figure(figsize, dpi)
    ax = fig.add_subplot(1, 1, 1)
    info = {"geometry": geometry, "n_shown": int(keep.sum()), "excluded": excluded, "quantity": q}
    rname = "spherical radius r" if geometry == "spherical" else "cylindrical radius R"
    ax.set_xlabel(f"{rname} from the origin [{_unit_text('length', dr.dump.units, system)}]")
    ax.set_ylabel(ylabel)
    ax.set_title(_title(dr, q) + "\n" + _subtitle(info["n_shown"], excluded), fontsize=10)
    if rk.size == 0:
        ax.text(0.5, 0.5, "no finite values to plot", transform=ax.transAxes, ha="center", va="center")
        info.update(log_x=False, log_y=False, profile=None)
        return fig, info
    log_x, log_y = wants_log(rk), wants_log(vk)
    prof = radial_profile(rk, vk, nbins=nbins, log=log_x)
    if rk.size > max_points:
        pick = np.sort(np.random.default_rng(0).choice(rk.size, max_points, replace=False))
        scat_label = f"particles ({max_points} of {rk.size} drawn)"
    else:
        pick = slice(None)
        scat_label = f"particles ({rk.size})"
    ax.scatter(rk[pick], vk[pick], s=5, c="0.35", alpha=0.3, linewidths=0, rasterized=True, label=scat_label)
    ok = np.isfinite(prof["median"])
    ax.fill_between(prof["centres"][ok], prof["p16"][ok], prof["p84"][ok], color="tab:blue", alpha=0.3,
                    linewidth=0, label="16-84 percentile")
    ax.plot(prof["centres"][ok], prof["median"][ok], color="tab:blue", lw=2, label=f"median ({nbins} bins)")
    if log_x:
        ax.set_xscale("log")
    if log_y:
        ax.set_yscale("log")
    ax.grid(True, which="major", alpha=0.3)
    leg = ax.legend(loc="best", fontsize=9, framealpha=0.85, markerscale=3)
    for h in leg.legend_handles:  # the scatter's faint alpha would make its legend marker invisible
        h.set_alpha(0.8)
    fig.tight_layout()
    info.update(log_x=log_x, log_y=log_y, profile=prof)
    return fig, info


def histogram_figure(dr, quantity: str = "temperature", *, system: str = "code", nbins: int = 60,
                     figsize=(8.0, 5.5), dpi: int = 100):
    """(Figure, info) histogram of ``quantity`` (log-spaced bins when the values span decades)."""
    q = canonical_quantity(quantity)
    values, xlabel = quantity_values(dr, q, system)
    keep, excluded = _excluded(values)
    vk = values[keep]
    fig = _new_figure(figsize, dpi)
    ax = fig.add_subplot(1, 1, 1)
    info = {"n_shown": int(keep.sum()), "excluded": excluded, "quantity": q}
    ax.set_xlabel(xlabel)
    ax.set_ylabel("particles per bin")
    ax.set_title(_title(dr, q) + "\n" + _subtitle(info["n_shown"], excluded), fontsize=10)
    if vk.size == 0:
        ax.text(0.5, 0.5, "no finite values to plot", transform=ax.transAxes, ha="center", va="center")
        info.update(log_x=False, counts=None, edges=None)
        return fig, info
    log_x = wants_log(vk)
    lo, hi = float(vk.min()), float(vk.max())
    if hi <= lo:
        hi = lo + (abs(lo) if lo else 1.0) * 1e-6
    edges = np.geomspace(lo, hi, nbins + 1) if log_x else np.linspace(lo, hi, nbins + 1)
    counts, _ = np.histogram(vk, bins=edges)
    ax.stairs(counts, edges, fill=True, color="tab:blue", alpha=0.6, label=f"{vk.size} particles")
    p16, med, p84 = np.percentile(vk, [16.0, 50.0, 84.0])
    ax.axvline(med, color="k", lw=1.5, label=f"median {med:.4g}")
    ax.axvspan(p16, p84, color="0.5", alpha=0.15, label=f"16-84 percentile {p16:.4g} .. {p84:.4g}")
    if log_x:
        ax.set_xscale("log")
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=9, framealpha=0.85)
    fig.tight_layout()
    info.update(log_x=log_x, counts=counts, edges=edges)
    return fig, info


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


def _inputs(dr) -> list:
    return [dr.dump.path] + ([dr.infile_path] if dr.infile_path else [])


def plot(dr, out_path=None, *, kind: str = "profile", quantity: str = "temperature", system: str = "code",
         geometry: str | None = None, **kwargs) -> tuple[Path, dict]:
    """Make and write one plot; returns (PNG path, info).  Default path: DUMP.<quantity>.<kind>.png."""
    if kind not in KINDS:
        raise ParameterError(f"plot kind {kind!r}: choose profile or hist")
    if kind == "profile":
        fig, info = profile_figure(dr, quantity, system=system, geometry=geometry, **kwargs)
    else:
        fig, info = histogram_figure(dr, quantity, system=system, **kwargs)
    out = Path(out_path) if out_path is not None else default_plot_path(dr.dump.path, quantity, kind)
    return save_png(fig, out, _inputs(dr)), info


def plot_profile(dr, out_path=None, *, quantity: str = "temperature", **kwargs) -> Path:
    """Profile plot of ``quantity`` against radius, written as PNG; returns its path."""
    return plot(dr, out_path, kind="profile", quantity=quantity, **kwargs)[0]


def plot_histogram(dr, out_path=None, *, quantity: str = "temperature", **kwargs) -> Path:
    """Histogram of ``quantity``, written as PNG; returns its path."""
    return plot(dr, out_path, kind="hist", quantity=quantity, **kwargs)[0]
