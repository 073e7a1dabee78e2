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

Memory: the dump is evaluated chunk by chunk and only what the plot draws is kept (positions, the
quantity, density and mass: ~56 bytes per particle; a map keeps only the particles in its window).
matplotlib is used through its object interface with the Agg canvas (no pyplot); PNG and CSV files are
written atomically and never over an input.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import ParameterError, UnsupportedEOSError

KINDS = ("profile", "hist", "phase", "map", "history")
#: quantities a plot can show -> (dimension, symbol, words)
PLOT_QUANTITIES = {
    "temperature": ("temperature", "T", "temperature"),
    "pressure": ("pressure", "P", "pressure"),
    "sound_speed": ("velocity", "c_s", "sound speed"),
    "density": ("density", r"\rho", "gas density"),
}
_ALIASES = {"T": "temperature", "P": "pressure", "cs": "sound_speed", "rho": "density", "spsound": "sound_speed"}


def _derived_plot_quantities() -> dict:
    """The derived quantities (entropy, ionisation fractions, ...) from the quantity table."""
    from ..quantities import DERIVED_OUTPUTS, QUANTITIES

    return {q: (QUANTITIES[q].dimension, QUANTITIES[q].symbol, QUANTITIES[q].label) for q in DERIVED_OUTPUTS}


PLOT_QUANTITIES.update(_derived_plot_quantities())
#: relative spread (max - min)/max|v| under which a quantity counts as constant
CONSTANT_RTOL = 1e-6
DEFAULT_SIZE = (800, 550)  # pixels
DEFAULT_DPI = 100


def canonical_quantity(quantity: str) -> str:
    from ..quantities import canonical_name

    q = _ALIASES.get(quantity, canonical_name(quantity) or quantity)
    if q not in PLOT_QUANTITIES:
        raise ParameterError(f"cannot plot {quantity!r}; choose one of {', '.join(PLOT_QUANTITIES)}")
    return q


# ------------------------------------------------------------------------------------------ gathering
@dataclass
class Gathered:
    """What a plot of one dump draws, gathered chunk by chunk (code units, T in K)."""

    plan: object
    xyz: np.ndarray
    values: dict  # {quantity: array}, density included
    mass: np.ndarray
    h: np.ndarray | None
    sinks: np.ndarray
    centre: object  # geometry.Centre
    eos_centre: object
    flags: dict = field(default_factory=dict)

    @property
    def dump(self):
        return self.plan.dump

    @property
    def model(self):
        return self.plan.model

    @property
    def n(self) -> int:
        return int(self.mass.shape[0])


def _plan(dump, quantities, infile=None, overrides=None, tables=None, select=None):
    from ..pipeline import plan

    return plan(dump, infile=infile, overrides=overrides, quantities=quantities, tables=tables, strict=False,
                select=select)


def window_selection(window, select=None) -> str:
    """The selection of the particles that contribute to a map window: inside it or within 2h of it
    (the kernel's support), and ``select`` if given."""
    x0, x1, y0, y1 = (float(v) for v in window)
    text = (f"x >= {x0!r} - 2*h and x <= {x1!r} + 2*h and y >= {y0!r} - 2*h and y <= {y1!r} + 2*h")
    return f"({select}) and {text}" if select else text


def _positions(dump, select=None, infile=None, overrides=None, tables=None, limit: int = 1_000_000):
    """(plan, xyz, mass, n_gas): positions and masses of the gas rows (a deterministic every-k-th
    subsample of at most ``limit``, enough for percentiles), read without evaluating the EOS."""
    from ..pipeline import DEFAULT_CHUNK

    pl = _plan(dump, None, infile, overrides, tables, select)
    cols = list(dict.fromkeys(pl.selection_columns + ["x", "y", "z"]))
    step = max(1, -(-pl.dump.n_rows // limit))
    xyz, mass, n_gas = [], [], 0
    mot = pl.dump.massoftype()
    for c in pl.dump.chunks(cols, DEFAULT_CHUNK):
        keep = pl.kept_rows(c)
        rows = np.flatnonzero(keep)
        n_gas += rows.size
        rows = rows[(c.start + rows) % step == 0]
        xyz.append(np.column_stack([np.asarray(c.columns[k], dtype=np.float64)[rows] for k in "xyz"]))
        it = c.columns.get("itype")
        mass.append(mot[np.asarray(it, dtype=np.int64)[rows] - 1] if it is not None else np.full(rows.size, mot[0]))
    xyz_all = np.concatenate(xyz) if xyz else np.zeros((0, 3))
    return pl, xyz_all, (np.concatenate(mass) if mass else np.zeros(0)), n_gas


def gather(dump, quantity: str = "temperature", *, infile=None, overrides=None, tables=None, centre=None,
           with_h: bool = False, window=None, chunk: int | None = None, threads: int | None = None,
           also=(), select=None) -> Gathered:
    """Evaluate ``dump`` chunk by chunk and keep the gas rows' positions, ``quantity`` (and ``also``),
    density and mass; ``select``: only the particles a selection keeps; with ``window`` ((xmin, xmax,
    ymin, ymax) code units) only the particles within 2h of it (for maps), with h: the EOS is
    evaluated for those alone."""
    from ..pipeline import DEFAULT_CHUNK
    from .geometry import eos_centre, parse_centre

    q = canonical_quantity(quantity)
    wanted = [x for x in dict.fromkeys([q, *map(canonical_quantity, also)]) if x != "density"]
    if window is not None:
        select = window_selection(window, select)
    pl = _plan(dump, None, infile, overrides, tables, select)
    from ..eos.derived.spec import DERIVED, unavailable

    for x in wanted:
        if x in DERIVED and unavailable(x, pl.model):
            raise UnsupportedEOSError(f"{pl.dump.path.name}: {unavailable(x, pl.model)}")
    missing = [x for x in wanted if x not in pl.model.yields and x not in DERIVED]
    if missing:
        yields = ", ".join(sorted(set(pl.model.yields) & set(PLOT_QUANTITIES)) + ["density"])
        raise UnsupportedEOSError(f"ieos={pl.ieos} ({pl.model.name}) gives no {missing[0]} for {pl.dump.path.name}; "
                                  f"choose -q from {yields}")
    pl = _plan(pl.dump, tuple(wanted) or None, infile, overrides, tables, pl.selection)
    sinks = pl.dump.sink_array()
    parts = {k: [] for k in ("xyz", "mass", "h", *wanted, "density")}
    flags: dict = {}
    for cr in pl.results(chunk or DEFAULT_CHUNK, threads):
        if cr.n == 0:
            continue
        cols = ["x", "y", "z"] + (["h"] if with_h or window is not None else [])
        c = next(pl.dump.chunks(cols, cr.stop - cr.start, cr.start, cr.stop)).columns
        xyz = np.column_stack([np.asarray(c[k], dtype=np.float64)[cr.rows] for k in "xyz"])
        keep = slice(None)
        h = np.abs(np.asarray(c["h"], dtype=np.float64)[cr.rows]) if "h" in c else None
        if window is not None:
            x0, x1, y0, y1 = window
            m2 = 2.0 * h
            keep = ((xyz[:, 0] >= x0 - m2) & (xyz[:, 0] <= x1 + m2) & (xyz[:, 1] >= y0 - m2) & (xyz[:, 1] <= y1 + m2)
                    & np.isfinite(h))
        parts["xyz"].append(xyz[keep])
        parts["mass"].append(np.broadcast_to(cr.mass, (cr.n,))[keep])
        if h is not None:
            parts["h"].append(h[keep])
        for x in wanted:
            parts[x].append(np.asarray(cr.result[x], dtype=np.float64)[keep])
        parts["density"].append(np.asarray(cr.density, dtype=np.float64)[keep])
        for reason, n in cr.result.flags.items():
            flags[reason] = flags.get(reason, 0) + n
    cat = {k: (np.concatenate(v) if v else np.zeros((0, 3) if k == "xyz" else 0)) for k, v in parts.items()}
    if cat["mass"].size == 0 and window is None:
        from ..errors import DumpReadError

        what = (f"that the selection {pl.selection.text!r} keeps" if pl.selection is not None
                else "(itype 1 or 3 with h > 0)")
        raise DumpReadError(f"{pl.dump.path}: no gas particles {what} to plot")
    own = eos_centre(pl.model, pl.params, sinks)
    gas_com = None
    if cat["mass"].size and cat["mass"].sum() > 0:
        ok = np.isfinite(cat["xyz"]).all(axis=1)
        gas_com = (cat["xyz"][ok] * cat["mass"][ok, None]).sum(axis=0) / cat["mass"][ok].sum()
    cen = parse_centre(centre, pl.model, pl.params, sinks, gas_com=gas_com)
    values = {x: cat[x] for x in wanted}
    values["density"] = cat["density"]
    return Gathered(pl, cat["xyz"], values, cat["mass"], cat["h"] if parts["h"] else None, sinks, cen, own, flags)


# --------------------------------------------------------------------------------------------- helpers
def _unit_for(g, dimension: str, system: str):
    from .display import quantity_unit

    return quantity_unit(dimension, g.dump.units, system)


def _is_disc(g) -> bool:
    from .geometry import is_flat

    return g.model.geometry == "disc" or (g.sinks.shape[0] > 0 and is_flat(g.xyz, g.centre.position))


def _length(g, system: str):
    from .display import length_unit

    return length_unit(g.dump.units, system, disc=_is_disc(g))


def quantity_label(q: str, unit) -> str:
    _, sym, words = PLOT_QUANTITIES[q]
    return f"{words} ${sym}${unit.bracket()}"


def wants_log(values: np.ndarray, factor: float = 10.0) -> bool:
    """Log axis when every value is positive and the 1st-99th percentile range spans >= ``factor``."""
    v = np.asarray(values)
    if v.size < 2 or not np.all(v > 0):
        return False
    lo, hi = np.percentile(v, [1.0, 99.0])
    return bool(hi >= factor * lo)


def is_constant(values: np.ndarray, rtol: float = CONSTANT_RTOL) -> bool:
    v = np.asarray(values)
    if v.size == 0:
        return False
    scale = float(np.max(np.abs(v)))
    return bool(float(np.ptp(v)) <= rtol * scale) if scale > 0 else True


def tick_text(v: float) -> str:
    """A tick label without offset or multiplier: 0.25, 13.72, or $2\\times10^{6}$."""
    if v == 0:
        return "0"
    a = abs(v)
    if 1e-3 <= a < 1e5:
        return f"{v:.6g}"
    exp = int(math.floor(math.log10(a)))
    mant = v / 10.0 ** exp
    m = f"{mant:.3g}"
    return f"$10^{{{exp}}}$" if m == "1" else (f"$-10^{{{exp}}}$" if m == "-1" else f"${m}\\times10^{{{exp}}}$")


def _plain_axis(axis) -> None:
    """Every tick of a linear axis labelled with its full value: no offset, no multiplier."""
    from matplotlib.ticker import FuncFormatter

    axis.set_major_formatter(FuncFormatter(lambda v, _pos: tick_text(v)))


def fmt_value(x: float) -> str:
    return f"{x:.6g}"


def _excluded(values: np.ndarray, extra_bad: np.ndarray | None = None) -> tuple[np.ndarray, dict]:
    nan = np.isnan(values)
    inf = np.isinf(values)
    keep = ~(nan | inf)
    counts = {"NaN": int(nan.sum()), "inf": int(inf.sum())}
    if extra_bad is not None:
        counts["non-finite position"] = int((extra_bad & keep).sum())
        keep &= ~extra_bad
    return keep, {k: v for k, v in counts.items() if v}


def _subtitle(n_shown: int, excluded: dict) -> str:
    if excluded:
        return f"{n_shown} particles shown; excluded: " + ", ".join(f"{v} {k}" for k, v in excluded.items())
    return f"{n_shown} particles shown (none NaN or inf)"


def _title(g, what: str, system: str) -> str:
    from .display import has_physical_units, time_text

    note = ("; units of 1: T is not a physical temperature" if not has_physical_units(g.dump.units)
            and "temperature" in what else "")
    return (f"{g.dump.path.name}, {time_text(g.dump.header.get('time'), g.dump.units, system)}: {what}\n"
            f"ieos {g.plan.ieos}, {g.model.name}{note}")


def _new_figure(size, dpi):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    w, h = size
    fig = Figure(figsize=(w / dpi, h / dpi), dpi=dpi)
    FigureCanvasAgg(fig)
    return fig


def _finish(fig) -> None:
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # tight_layout's "not compatible" notes on tiny test figures
        fig.tight_layout()


def _empty(ax, text="no finite values to plot") -> None:
    ax.text(0.5, 0.5, text, transform=ax.transAxes, ha="center", va="center")


# --------------------------------------------------------------------------------------------- profile
def radial_profile(r: np.ndarray, values: np.ndarray, *, nbins: int = 30, log: bool = False,
                   min_count: int = 3, edges=None) -> dict:
    """Median and 16th/84th percentiles of ``values`` in ``nbins`` bins of ``r`` (finite inputs).

    Bins are log-spaced when ``log`` (r > 0 required) and linear otherwise, spanning [min r, max r];
    bins with fewer than ``min_count`` particles get NaN.  Returns edges, centres, count, median,
    p16, p84 and r_median, the median r of each bin's particles (arrays; centres geometric for log
    bins).  Profiles are drawn at r_median: where the values follow a monotonic law of r, the median
    value is the law at the median r, while at the bin's centre it is off by the law's change across
    half a bin (1% for a disc's T over 30 log bins)."""
    r = np.asarray(r, dtype=np.float64)
    v = np.asarray(values, dtype=np.float64)
    if edges is None:
        lo, hi = float(r.min()), float(r.max())
        if hi <= lo:
            hi = lo + (abs(lo) if lo else 1.0) * 1e-6
        edges = np.geomspace(lo, hi, nbins + 1) if log else np.linspace(lo, hi, nbins + 1)
    edges = np.asarray(edges, dtype=float)
    nbins = edges.size - 1
    centres = np.sqrt(edges[:-1] * edges[1:]) if log else 0.5 * (edges[:-1] + edges[1:])
    which = np.clip(np.searchsorted(edges, r, side="right") - 1, 0, nbins - 1)
    order = np.argsort(which, kind="stable")
    counts = np.bincount(which, minlength=nbins)
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    med, p16, p84, r_med = (np.full(nbins, np.nan) for _ in range(4))
    vs, rs = v[order], r[order]
    for b in range(nbins):  # a loop over bins, not particles
        if counts[b] >= min_count:
            sl = slice(starts[b], starts[b] + counts[b])
            p16[b], med[b], p84[b] = np.percentile(vs[sl], [16.0, 50.0, 84.0])
            r_med[b] = np.median(rs[sl])
    return {"edges": edges, "centres": centres, "count": counts, "median": med, "p16": p16, "p84": p84,
            "r_median": r_med}


_AXIS_WORDS = {"R": "cylindrical radius R", "r": "spherical radius r", "x": "x", "y": "y", "z": "z"}


def profile_figure(g: Gathered, quantity: str = "temperature", *, system: str = "physical", axis: str | None = None,
                   nbins: int = 30, max_points: int = 20000, size=DEFAULT_SIZE, dpi: int = DEFAULT_DPI):
    """(Figure, info) for ``quantity`` against radius (or x, y, z); ``info['data']`` the numbers drawn."""
    from .geometry import axis_values, default_axis, has_law, law_text, midplane_law_cs

    q = canonical_quantity(quantity)
    axis = axis or default_axis(g.model, g.xyz, g.centre.position, g.dump.header)
    unit = _unit_for(g, PLOT_QUANTITIES[q][0], system)
    length = _length(g, system)
    r_code = axis_values(g.xyz, axis, g.centre.position)
    keep, excluded = _excluded(g.values[q], ~np.isfinite(r_code))
    rk, vk = r_code[keep] * length.factor, g.values[q][keep] * unit.factor
    fig = _new_figure(size, dpi)
    ax = fig.add_subplot(1, 1, 1)
    about = f" from {g.centre.label}" if axis in "Rr" else ""
    ax.set_xlabel(f"{_AXIS_WORDS[axis]}{about}{length.bracket()}")
    ax.set_ylabel(quantity_label(q, unit))
    info = {"kind": "profile", "quantity": q, "axis": axis, "centre": g.centre.label, "n_shown": int(keep.sum()),
            "excluded": excluded, "x_unit": length.name, "y_unit": unit.name, "law": None}
    ax.set_title(_title(g, f"{PLOT_QUANTITIES[q][2]} against {_AXIS_WORDS[axis].split()[-1]}", system)
                 + "\n" + _subtitle(info["n_shown"], excluded), fontsize=9)
    if rk.size == 0:
        _empty(ax)
        info.update(log_x=False, log_y=False, profile=None, data=None)
        return fig, info
    log_x = wants_log(rk)
    constant = is_constant(vk)
    log_y = wants_log(vk) and not constant
    prof = radial_profile(rk, vk, nbins=nbins, log=log_x)
    if rk.size > max_points:
        pick = np.sort(np.random.default_rng(0).choice(rk.size, max_points, replace=False))
        scat_label = f"particles ({max_points} of {rk.size} drawn)"
    else:
        pick = slice(None)
        scat_label = f"particles ({rk.size})"
    ax.scatter(rk[pick], vk[pick], s=4, c="0.35", alpha=0.3, linewidths=0, rasterized=True, label=scat_label)
    ok = np.isfinite(prof["median"])
    ax.fill_between(prof["r_median"][ok], prof["p16"][ok], prof["p84"][ok], color="tab:blue", alpha=0.3,
                    linewidth=0, label="16-84 percentile")
    ax.plot(prof["r_median"][ok], prof["median"][ok], color="tab:blue", lw=2,
            label=f"median ({nbins} bins, at each bin's median {axis})")
    data = {"bin_lo": prof["edges"][:-1], "bin_hi": prof["edges"][1:], "bin_centre": prof["centres"],
            "r_median": prof["r_median"], "count": prof["count"], "median": prof["median"], "p16": prof["p16"],
            "p84": prof["p84"]}
    # the prescribed law, about the EOS's own centre only, for cs and T (P also depends on rho)
    if has_law(g.model) and axis in "Rr" and q in ("sound_speed", "temperature") \
            and np.allclose(g.centre.position, g.eos_centre.position):
        rr = np.geomspace(max(rk.min(), 1e-300), rk.max(), 200) if log_x else np.linspace(rk.min(), rk.max(), 200)
        cs = midplane_law_cs(g.model, rr / length.factor, g.centre.position, g.sinks, g.plan.params)
        law = cs if q == "sound_speed" else g.dump.units.temperature_coef * float(g.plan.params.get("mu")) * cs * cs
        ax.plot(rr, law * unit.factor, color="tab:red", lw=1.5, ls="--",
                label=f"prescribed: {law_text(g.model).replace('sink isink', g.centre.label)} (mid-plane)")
        cs_b = midplane_law_cs(g.model, prof["r_median"] / length.factor, g.centre.position, g.sinks, g.plan.params)
        data["law"] = (cs_b if q == "sound_speed" else
                       g.dump.units.temperature_coef * float(g.plan.params.get("mu")) * cs_b * cs_b) * unit.factor
        info["law"] = law_text(g.model)
    _mark_sinks_1d(ax, g, axis, length, rk)
    if log_x:
        ax.set_xscale("log")
    else:
        _plain_axis(ax.xaxis)
    if log_y:
        ax.set_yscale("log")
    else:
        _plain_axis(ax.yaxis)
    if constant:
        v0 = float(np.median(vk))
        ax.set_ylim(v0 - 0.05 * abs(v0), v0 + 0.05 * abs(v0)) if v0 else ax.set_ylim(-1, 1)
        ax.text(0.02, 0.04, f"constant: {PLOT_QUANTITIES[q][1].strip(chr(92))} = {fmt_value(v0)} {unit.name}"
                f" for every particle", transform=ax.transAxes, fontsize=9)
    ax.grid(True, which="major", alpha=0.3)
    leg = ax.legend(loc="best", fontsize=8, framealpha=0.85, markerscale=3)
    for hnd in leg.legend_handles:
        hnd.set_alpha(0.8)
    _finish(fig)
    info.update(log_x=log_x, log_y=log_y, constant=constant, profile=prof, data=data)
    return fig, info


def _mark_sinks_1d(ax, g, axis, length, rk) -> None:
    """Vertical lines at the sinks' positions on the profile's axis, within the data's range."""
    from .geometry import axis_values

    if g.sinks.shape[0] == 0:
        return
    pos = axis_values(g.sinks[:, :3], axis, g.centre.position) * length.factor
    lo, hi = float(rk.min()), float(rk.max())
    for i, p in enumerate(pos, start=1):
        if lo <= p <= hi and p > 0:
            ax.axvline(p, color="k", lw=0.8, ls=":", alpha=0.8)
            ax.text(p, 0.98, f" sink {i}", transform=ax.get_xaxis_transform(), fontsize=8, va="top")


# ------------------------------------------------------------------------------------------- histogram
def histogram_figure(g: Gathered, quantity: str = "temperature", *, system: str = "physical", nbins: int = 60,
                     size=DEFAULT_SIZE, dpi: int = DEFAULT_DPI):
    """(Figure, info) histogram of ``quantity``; log-spaced bins when the values span decades, one
    bar labelled with the value when they are constant."""
    q = canonical_quantity(quantity)
    unit = _unit_for(g, PLOT_QUANTITIES[q][0], system)
    keep, excluded = _excluded(g.values[q])
    vk = g.values[q][keep] * unit.factor
    fig = _new_figure(size, dpi)
    ax = fig.add_subplot(1, 1, 1)
    info = {"kind": "hist", "quantity": q, "n_shown": int(keep.sum()), "excluded": excluded, "unit": unit.name}
    ax.set_xlabel(quantity_label(q, unit))
    ax.set_ylabel("particles per bin")
    ax.set_title(_title(g, f"histogram of {PLOT_QUANTITIES[q][2]}", system) + "\n"
                 + _subtitle(info["n_shown"], excluded), fontsize=9)
    if vk.size == 0:
        _empty(ax)
        info.update(log_x=False, counts=None, edges=None, data=None, constant=False)
        return fig, info
    constant = is_constant(vk)
    if constant:
        v0 = float(np.median(vk))
        lo, hi = float(vk.min()), float(vk.max())
        counts, edges = np.array([vk.size]), np.array([lo, hi])
        half = 0.01 * abs(v0) if v0 else 0.01
        ax.bar([v0], [vk.size], width=2 * half, color="tab:blue", alpha=0.7,
               label=f"all {vk.size} particles: {fmt_value(v0)} {unit.name}")
        ax.set_xlim(v0 - 5 * half, v0 + 5 * half)
        ax.set_xticks([v0 - 4 * half, v0, v0 + 4 * half])
        ax.set_xticklabels([fmt_value(v0 - 4 * half), fmt_value(v0), fmt_value(v0 + 4 * half)])
        log_x = False
    else:
        log_x = wants_log(vk)
        lo, hi = float(vk.min()), float(vk.max())
        edges = np.geomspace(lo, hi, nbins + 1) if log_x else np.linspace(lo, hi, nbins + 1)
        counts, _ = np.histogram(vk, bins=edges)
        ax.stairs(counts, edges, fill=True, color="tab:blue", alpha=0.6, label=f"{vk.size} particles")
        p16, med, p84 = np.percentile(vk, [16.0, 50.0, 84.0])
        ax.axvline(med, color="k", lw=1.5, label=f"median {med:.4g} {unit.name}")
        ax.axvspan(p16, p84, color="0.5", alpha=0.15, label=f"16-84 percentile {p16:.4g} .. {p84:.4g}")
        if log_x:
            ax.set_xscale("log")
        else:
            _plain_axis(ax.xaxis)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8, framealpha=0.85)
    _finish(fig)
    info.update(log_x=log_x, counts=counts, edges=edges, constant=constant,
                data={"bin_lo": edges[:-1], "bin_hi": edges[1:], "count": counts})
    return fig, info


# ----------------------------------------------------------------------------------------------- phase
def phase_figure(g: Gathered, quantity: str = "temperature", *, system: str = "physical", nbins: int = 80,
                 size=DEFAULT_SIZE, dpi: int = DEFAULT_DPI):
    """(Figure, info): mass-weighted 2-D histogram of density (x) and ``quantity`` (y: T or P); the
    colour is the fraction of the gas mass in each cell, on a log scale."""
    from matplotlib.colors import LogNorm

    q = canonical_quantity(quantity)
    if q not in ("temperature", "pressure"):
        raise ParameterError(f"phase diagram of {q}: choose -q temperature or pressure (against density)")
    ux = _unit_for(g, "density", system)
    uy = _unit_for(g, PLOT_QUANTITIES[q][0], system)
    x = g.values["density"] * ux.factor
    y = g.values[q] * uy.factor
    m = g.mass
    keep = np.isfinite(x) & np.isfinite(y) & np.isfinite(m)
    excluded = {"NaN or inf": int((~keep).sum())} if (~keep).any() else {}
    xk, yk, mk = x[keep], y[keep], m[keep]
    fig = _new_figure(size, dpi)
    ax = fig.add_subplot(1, 1, 1)
    info = {"kind": "phase", "quantity": q, "n_shown": int(keep.sum()), "excluded": excluded,
            "x_unit": ux.name, "y_unit": uy.name}
    ax.set_xlabel(quantity_label("density", ux))
    ax.set_ylabel(quantity_label(q, uy))
    ax.set_title(_title(g, f"density-{PLOT_QUANTITIES[q][2]} phase diagram (mass-weighted)", system) + "\n"
                 + _subtitle(info["n_shown"], excluded), fontsize=9)
    if xk.size == 0:
        _empty(ax)
        info.update(data=None, log_x=False, log_y=False)
        return fig, info

    def edges_for(v):
        const = is_constant(v)
        pos = bool(np.all(v > 0))
        lo, hi = float(v.min()), float(v.max())
        if const:
            v0 = float(np.median(v))
            half = 0.05 * abs(v0) if v0 else 1.0
            return np.linspace(v0 - half, v0 + half, 2), False, True
        if pos and hi > lo and wants_log(v):
            return np.geomspace(lo, hi * (1 + 1e-12), nbins + 1), True, False
        return np.linspace(lo, hi if hi > lo else lo + 1.0, nbins + 1), False, False

    ex, log_x, cx = edges_for(xk)
    ey, log_y, cy = edges_for(yk)
    total = float(mk.sum())
    H, _, _ = np.histogram2d(xk, yk, bins=[ex, ey], weights=mk / total)
    Hm = np.ma.masked_where(H <= 0, H)
    vmin = float(H[H > 0].min()) if (H > 0).any() else 1e-6
    mesh = ax.pcolormesh(ex, ey, Hm.T, norm=LogNorm(vmin=vmin, vmax=float(H.max())), cmap="viridis",
                         rasterized=True)
    cb = fig.colorbar(mesh, ax=ax)
    cb.set_label("fraction of the gas mass per cell")
    if log_x:
        ax.set_xscale("log")
    else:
        _plain_axis(ax.xaxis)
    if log_y:
        ax.set_yscale("log")
    else:
        _plain_axis(ax.yaxis)
    for const, axis_obj, v in ((cx, ax.xaxis, xk), (cy, ax.yaxis, yk)):
        if const:
            v0 = float(np.median(v))
            axis_obj.set_ticks([v0])
            axis_obj.set_ticklabels([fmt_value(v0)])
    ax.grid(True, alpha=0.3)
    _finish(fig)
    ii, jj = np.nonzero(H)
    info.update(log_x=log_x, log_y=log_y, hist=H, x_edges=ex, y_edges=ey,
                data={"x_lo": ex[ii], "x_hi": ex[ii + 1], "y_lo": ey[jj], "y_hi": ey[jj + 1],
                      "mass_fraction": H[ii, jj]})
    return fig, info


# ------------------------------------------------------------------------------------------------- map
def map_window(xyz: np.ndarray, centre, axis_hint: str | None = None) -> tuple:
    """(xmin, xmax, ymin, ymax) code units: a square about ``centre`` holding 99.9 % of the particles,
    or, for an elongated (shock-tube) distribution, the 0.5-99.5 percentile box."""
    from .geometry import elongated_axis

    ok = np.isfinite(xyz).all(axis=1)
    p = xyz[ok]
    if axis_hint in ("x", "y", "z") or elongated_axis(p) is not None:
        lo, hi = np.percentile(p[:, :2], [0.5, 99.5], axis=0)
        pad = 0.02 * (hi - lo)
        return (lo[0] - pad[0], hi[0] + pad[0], lo[1] - pad[1], hi[1] + pad[1])
    c = np.asarray(centre, dtype=float)
    half = float(np.percentile(np.max(np.abs(p[:, :2] - c[:2]), axis=1), 99.9)) * 1.05
    half = half if half > 0 else 1.0
    return (c[0] - half, c[0] + half, c[1] - half, c[1] + half)


def map_figure(dump, quantity: str = "temperature", *, system: str = "physical", centre=None, column: bool = False,
               pixels: int = 300, size=DEFAULT_SIZE, dpi: int = DEFAULT_DPI, infile=None, overrides=None,
               tables=None, chunk=None, window=None, select=None):
    """(Figure, info): a cross-section through the centre (z = centre z, x-y plane), or with
    ``column`` the density-weighted column average along z, of ``quantity``, rendered with
    sarracen's SPH interpolation from the particles within 2h of the window.  Pixels whose kernel
    coverage (the interpolated sum of m/rho W) is under 0.1 are left blank.  The window (``window``:
    (xmin, xmax, ymin, ymax) code units; default: 99.9 % of the gas about the centre) is found from the
    positions alone; the EOS is then evaluated only for the particles within 2h of it."""
    import pandas as pd
    import sarracen
    import sarracen.interpolate as interp
    from matplotlib.colors import LogNorm

    from .geometry import default_axis, parse_centre

    q = canonical_quantity(quantity)
    pos_plan, xyz, mass, n_gas = _positions(dump, select, infile, overrides, tables)
    gas_com = ((xyz * mass[:, None]).sum(axis=0) / mass.sum()) if mass.size and mass.sum() > 0 else None
    cen = parse_centre(centre, pos_plan.model, pos_plan.params, pos_plan.dump.sink_array(), gas_com=gas_com)
    if window is None:
        ax_hint = default_axis(pos_plan.model, xyz, cen.position, pos_plan.dump.header)
        win = map_window(xyz, cen.position, ax_hint) if len(xyz) else (-1.0, 1.0, -1.0, 1.0)
    elif isinstance(window, str):  # a --box, perhaps with length units
        from ..selection import box_window

        win = box_window(window, pos_plan.dump.units.udist)
    else:
        win = tuple(float(v) for v in window)
    del xyz, mass
    g = gather(pos_plan.dump, q, infile=infile, overrides=overrides, tables=tables, centre=centre, window=win,
               chunk=chunk, select=select)
    unit = _unit_for(g, PLOT_QUANTITIES[q][0], system)
    length = _length(g, system)
    good = np.isfinite(g.values[q]) & np.isfinite(g.h) & (g.h > 0)
    excluded = {"NaN or inf": int((~good).sum())} if (~good).any() else {}
    sdf = sarracen.SarracenDataFrame(pd.DataFrame({"x": g.xyz[good, 0], "y": g.xyz[good, 1], "z": g.xyz[good, 2],
                                                   "h": g.h[good], "m": g.mass[good], "q": g.values[q][good],
                                                   "one": np.ones(int(good.sum()))}),
                                     params={"hfact": float(g.dump.header["hfact"])})
    w, h = win[1] - win[0], win[3] - win[2]
    nx = int(pixels) if w >= h else max(int(round(pixels * w / h)), 8)
    ny = int(pixels) if h >= w else max(int(round(pixels * h / w)), 8)
    kw = dict(x="x", y="y", x_pixels=nx, y_pixels=ny, xlim=(win[0], win[1]), ylim=(win[2], win[3]), normalize=False)
    zc = float(g.centre.position[2])
    import warnings

    with warnings.catch_warnings(), np.errstate(invalid="ignore", divide="ignore"):
        warnings.simplefilter("ignore")
        if good.sum() == 0:
            img = np.full((ny, nx), np.nan)
            cover = np.zeros((ny, nx))
        elif column:
            num = interp.interpolate_3d_proj(sdf, "q", dens_weight=True, **kw)
            den = interp.interpolate_3d_proj(sdf, "one", dens_weight=True, **kw)
            img = num / den
            cover = np.where(den > 0, 1.0, 0.0)
        else:
            num = interp.interpolate_3d_cross(sdf, "q", z="z", z_slice=zc, **kw)
            cover = interp.interpolate_3d_cross(sdf, "one", z="z", z_slice=zc, **kw)
            img = num / cover
    img = np.where(cover >= 0.1, img, np.nan) * unit.factor
    fig = _new_figure(size, dpi)
    ax = fig.add_subplot(1, 1, 1)
    ext = [win[0] * length.factor, win[1] * length.factor, win[2] * length.factor, win[3] * length.factor]
    fin = img[np.isfinite(img)]
    log_c = fin.size > 1 and np.all(fin > 0) and fin.max() >= 3 * fin.min()
    constant = fin.size > 0 and is_constant(fin)
    if constant:
        v0 = float(np.median(fin))
        norm = None
        vmin, vmax = v0 - 0.05 * abs(v0), v0 + 0.05 * abs(v0)
    else:
        vmin = vmax = None
        norm = LogNorm(vmin=float(fin.min()), vmax=float(fin.max())) if log_c else None
    im = ax.imshow(img, origin="lower", extent=ext, cmap="inferno", norm=norm, vmin=vmin, vmax=vmax,
                   interpolation="nearest", aspect="equal")
    cb = fig.colorbar(im, ax=ax)
    zshow = zc * length.factor if abs(zc) > 1e-3 * max(w, h) else 0.0
    what = ("density-weighted column average along z" if column else
            f"slice through {g.centre.label} (z = {tick_text(zshow).strip('$')} {length.label})")
    cb.set_label(quantity_label(q, unit) + ("" if not column else ", column average"))
    if not log_c:
        _plain_axis(cb.ax.yaxis)
    if constant:
        cb.set_ticks([v0])
        cb.set_ticklabels([fmt_value(v0)])
    ax.set_xlabel(f"x{length.bracket()}")
    ax.set_ylabel(f"y{length.bracket()}")
    _plain_axis(ax.xaxis)
    _plain_axis(ax.yaxis)
    n_shown = int(good.sum())
    ax.set_title(_title(g, f"{PLOT_QUANTITIES[q][2]}, {what}", system) + "\n"
                 + f"{n_shown} of the dump's {n_gas} gas particles (within 2h of the window) evaluated and rendered "
                 f"(sarracen); blank: no particle"
                 + (f"; excluded: {', '.join(f'{v} {k}' for k, v in excluded.items())}" if excluded else ""),
                 fontsize=9)
    for i, s in enumerate(g.sinks, start=1):
        sx, sy = s[0] * length.factor, s[1] * length.factor
        if ext[0] <= sx <= ext[1] and ext[2] <= sy <= ext[3]:
            ax.plot([sx], [sy], marker="*", ms=10, mfc="cyan", mec="k", mew=0.6, ls="none")
            ax.annotate(f"sink {i}", (sx, sy), xytext=(5, 5), textcoords="offset points", fontsize=8, color="k",
                        bbox={"boxstyle": "round,pad=0.15", "fc": "w", "ec": "none", "alpha": 0.7})
    if not np.allclose(g.centre.position[:2], [0.0, 0.0]) or g.model.centre not in (None, "origin"):
        cx, cy = g.centre.position[0] * length.factor, g.centre.position[1] * length.factor
        ax.plot([cx], [cy], marker="+", ms=10, color="w", mew=1.2, ls="none")
    _finish(fig)
    xs = np.linspace(ext[0], ext[1], nx + 1)
    ys = np.linspace(ext[2], ext[3], ny + 1)
    xc, yc = 0.5 * (xs[:-1] + xs[1:]), 0.5 * (ys[:-1] + ys[1:])
    XX, YY = np.meshgrid(xc, yc)
    info = {"kind": "map", "quantity": q, "n_shown": n_shown, "n_evaluated": int(g.values[q].size), "n_gas": n_gas,
            "excluded": excluded, "window_code": win,
            "pixels": (nx, ny), "column": column, "image": img, "unit": unit.name, "x_unit": length.name,
            "data": {"x": XX.ravel(), "y": YY.ravel(), "value": img.ravel()}, "log_c": bool(log_c)}
    return fig, info


# --------------------------------------------------------------------------------------------- history

def _eos_name(ieos) -> str:
    """The registry's name of ``ieos`` (a run summary CSV stores only the number)."""
    from ..eos import get_model

    try:
        return get_model(int(ieos)).name
    except (ValueError, TypeError, LookupError):
        return f"ieos {ieos}"

def history_from_summary(path) -> dict:
    """The same table from a run summary CSV written by ``phantom-eos recompute RUN_DIR``
    (phantom-eos-run.csv): nothing is recomputed."""
    from ..batch import read_history
    from ..units import Units

    rows = []
    units = None
    for r in read_history(Path(path)):
        u = Units(float(r.get("udist") or 1.0), float(r.get("umass") or 1.0), float(r.get("utime") or 1.0))
        units = units or u
        nan = math.nan
        rows.append({"dump": r["dump"], "time": r["time_code"] if r["time_code"] is not None else nan, "n": r["n"],
                     "n_finite": r["n"] - (r.get("T_n_nonfinite") or 0),
                     **{k: (r.get(c) if r.get(c) is not None else nan) for k, c in
                        (("min", "T_min"), ("p16", "T_p16"), ("median", "T_median"), ("p84", "T_p84"),
                         ("max", "T_max"), ("mean_mass_weighted", "T_mean_mw"))},
                     "ieos": r["ieos"], "eos": _eos_name(r["ieos"]), "units": u})
    rows.sort(key=lambda r: (r["time"], r["dump"]))
    return {"rows": rows, "units": units}


def history_table(dumps, *, infile=None, overrides=None, tables=None, chunk=None, threads=None) -> dict:
    """T statistics of each dump (computed chunk by chunk): time (code), n, min, p16, median, p84, max,
    mass-weighted mean; rows sorted by time.  A run summary CSV (phantom-eos-run.csv) given as the only
    'dump' is read instead of recomputing."""
    from ..pipeline import DEFAULT_CHUNK
    from .stats import RunningStats

    if len(dumps) == 1 and str(getattr(dumps[0], "path", dumps[0])).endswith(".csv"):
        return history_from_summary(dumps[0])

    rows = []
    units = None
    for d in dumps:
        pl = _plan(d, ("temperature",), infile, overrides, tables)
        if "temperature" not in pl.model.yields:
            raise UnsupportedEOSError(f"ieos={pl.ieos} ({pl.model.name}) gives no temperature; no T history")
        units = units or pl.dump.units
        s = RunningStats()
        for cr in pl.results(chunk or DEFAULT_CHUNK, threads):
            if cr.n:
                s.update(cr.result["temperature"], cr.mass)
        rows.append({"dump": pl.dump.path.name, "time": float(pl.dump.header.get("time", math.nan)), "n": s.n,
                     "n_finite": s.n_finite, "min": s.min if s.n_finite else math.nan, "p16": s.quantile(0.16),
                     "median": s.median, "p84": s.quantile(0.84), "max": s.max if s.n_finite else math.nan,
                     "mean_mass_weighted": s.mean_mass_weighted, "ieos": pl.ieos, "eos": pl.model.name,
                     "units": pl.dump.units})
    rows.sort(key=lambda r: (r["time"], r["dump"]))
    return {"rows": rows, "units": units}


def history_figure(dumps, *, system: str = "physical", size=DEFAULT_SIZE, dpi: int = DEFAULT_DPI, **kwargs):
    """(Figure, info): T statistics against time over the dumps of a run."""
    from .display import time_unit

    tab = history_table(dumps, **kwargs)
    rows = tab["rows"]
    tu = time_unit(tab["units"], system)
    t = np.array([r["time"] for r in rows]) * tu.factor
    col = {k: np.array([r[k] for r in rows], dtype=float) for k in ("min", "p16", "median", "p84", "max",
                                                                    "mean_mass_weighted")}
    fig = _new_figure(size, dpi)
    ax = fig.add_subplot(1, 1, 1)
    mark = "o" if len(rows) < 40 else None
    ax.fill_between(t, col["p16"], col["p84"], color="tab:blue", alpha=0.25, linewidth=0, label="16-84 percentile")
    ax.plot(t, col["median"], color="tab:blue", lw=2, marker=mark, ms=4, label="median")
    ax.plot(t, col["mean_mass_weighted"], color="tab:orange", lw=1.5, ls="--", marker=mark, ms=3,
            label="mass-weighted mean")
    ax.plot(t, col["min"], color="0.3", lw=1, ls=":", label="min, max")
    ax.plot(t, col["max"], color="0.3", lw=1, ls=":")
    ax.set_xlabel(f"time t{tu.bracket()}")
    ax.set_ylabel("temperature $T$ [K]")
    allv = np.concatenate([v[np.isfinite(v)] for v in col.values()])
    if allv.size and wants_log(allv) and np.all(allv > 0):
        ax.set_yscale("log")
    else:
        _plain_axis(ax.yaxis)
        if allv.size and is_constant(allv):
            v0 = float(np.median(allv))
            ax.set_ylim(v0 - 0.05 * abs(v0), v0 + 0.05 * abs(v0))
    _plain_axis(ax.xaxis)
    names = f"{rows[0]['dump']} .. {rows[-1]['dump']}" if len(rows) > 1 else rows[0]["dump"]
    ieos = sorted({r["ieos"] for r in rows})
    eos = rows[0]["eos"] if len(ieos) == 1 else "several EOS"
    ax.set_title(f"{names} ({len(rows)} dumps): temperature statistics against time\n"
                 f"ieos {', '.join(map(str, ieos))}, {eos}", fontsize=9)
    ax.grid(True, alpha=0.3)
    ax.legend(loc="best", fontsize=8, framealpha=0.85)
    _finish(fig)
    data = {"dump": [r["dump"] for r in rows], "time_code": [r["time"] for r in rows], f"time_{tu.name}": list(t),
            "n": [r["n"] for r in rows], **{k: list(v) for k, v in col.items()}}
    return fig, {"kind": "history", "n_dumps": len(rows), "time_unit": tu.name, "rows": rows, "data": data}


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
    for line in header_lines:
        buf.write(f"# {line}\n")
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(names)
    for i in range(n):
        w.writerow([_csv(data[k][i]) for k in names])
    with atomic_output(out_path, inputs) as tmp:
        Path(tmp).write_text(buf.getvalue())
    return out_path


def _csv(v):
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
                    f"about {info['centre']}; median and 16/84 percentiles per bin"
                    + ("; law: the prescribed value at the bin centre (mid-plane)" if info["law"] else "")]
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
        info["data_path"] = write_data(info["data"], data, head, inputs + [png])
    return png, info


def plot_profile(dump, out_path=None, *, quantity: str = "temperature", **kwargs) -> Path:
    """Profile plot of ``quantity`` against radius, written as PNG; returns its path."""
    return plot(dump, out_path, kind="profile", quantity=quantity, **kwargs)[0]


def plot_histogram(dump, out_path=None, *, quantity: str = "temperature", **kwargs) -> Path:
    """Histogram of ``quantity``, written as PNG; returns its path."""
    return plot(dump, out_path, kind="hist", quantity=quantity, **kwargs)[0]
