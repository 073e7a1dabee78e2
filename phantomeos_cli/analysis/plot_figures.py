"""The figures of one dump drawn from gathered values: radial profile, histogram, phase diagram."""
from __future__ import annotations

import numpy as np

from ..errors import ParameterError
from . import plot_cloud
from .plot_cloud import Z_BAND, Z_LAW, Z_MEDIAN, draw_cloud
from .plot_data import Gathered
from .plot_style import (
    DEFAULT_DPI,
    DEFAULT_SIZE,
    PLOT_QUANTITIES,
    _empty,
    _excluded,
    _finish,
    _length,
    _new_figure,
    _plain_axis,
    _subtitle,
    _title,
    _unit_for,
    canonical_quantity,
    fmt_value,
    is_constant,
    quantity_label,
    wants_log,
)


def _scales(ax, log_x: bool, log_y: bool) -> None:
    """Log axes where asked, plain (no offset, no scientific multiplier) elsewhere."""
    for log, set_scale, axis in ((log_x, ax.set_xscale, ax.xaxis), (log_y, ax.set_yscale, ax.yaxis)):
        if log:
            set_scale("log")
        else:
            _plain_axis(axis)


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
    which = np.searchsorted(edges, r, side="right")
    which -= 1
    np.clip(which, 0, nbins - 1, out=which)
    order = np.argsort(which, kind="stable")
    counts = np.bincount(which, minlength=nbins)
    del which
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    med, p16, p84, r_med = (np.full(nbins, np.nan) for _ in range(4))
    for b in range(nbins):  # a loop over bins, not particles; a bin's values copied, not all of them sorted
        if counts[b] >= min_count:
            rows = order[starts[b]:starts[b] + counts[b]]
            p16[b], med[b], p84[b] = np.percentile(v[rows], [16.0, 50.0, 84.0])
            r_med[b] = np.median(r[rows])
    return {"edges": edges, "centres": centres, "count": counts, "median": med, "p16": p16, "p84": p84,
            "r_median": r_med}


#: the fewest particles a profile bin needs for its median and percentiles (fewer: NaN, said in --data)
PROFILE_MIN_COUNT = 3
_AXIS_WORDS = {"R": "cylindrical radius R", "r": "spherical radius r", "x": "x", "y": "y", "z": "z"}


def profile_figure(g: Gathered, quantity: str = "temperature", *, system: str = "physical", axis: str | None = None,
                   nbins: int = 30, max_points: int = 20000, size=DEFAULT_SIZE, dpi: int = DEFAULT_DPI):
    """(Figure, info) for ``quantity`` against radius (or x, y, z); ``info['data']`` the numbers drawn,
    ``info['cloud']`` how the particles were drawn (:func:`.plot_cloud.draw_cloud`: every one of them;
    ``max_points`` is accepted for compatibility and no longer subsamples)."""
    from .geometry import axis_values, default_axis, has_law, law_text, midplane_law_cs

    q = canonical_quantity(quantity)
    axis = axis or default_axis(g.model, g.xyz, g.centre.position, g.dump.header)
    unit = _unit_for(g, PLOT_QUANTITIES[q][0], system)
    length = _length(g, system)
    r_code = axis_values(g.xyz, axis, g.centre.position)
    keep, excluded = _excluded(g.values[q], ~np.isfinite(r_code))
    everyone, n_shown = bool(keep.all()), int(keep.sum())
    if everyone:  # no copies of every particle beside the scaled values (r_code is ours unless it is x, y or z)
        rk = r_code * length.factor if np.shares_memory(r_code, g.xyz) else r_code
        if rk is r_code:
            rk *= length.factor
        vk = g.values[q] * unit.factor
    else:
        rk, vk = r_code[keep], g.values[q][keep]
        rk *= length.factor
        vk *= unit.factor
    del r_code, keep
    fig = _new_figure(size, dpi)
    ax = fig.add_subplot(1, 1, 1)
    about = f" from {g.centre.label}" if axis in "Rr" else ""
    ax.set_xlabel(f"{_AXIS_WORDS[axis]}{about}{length.bracket()}")
    ax.set_ylabel(quantity_label(q, unit))
    info = {"kind": "profile", "quantity": q, "axis": axis, "centre": g.centre.label, "n_shown": n_shown,
            "excluded": excluded, "x_unit": length.name, "y_unit": unit.name, "law": None,
            "min_count": PROFILE_MIN_COUNT}
    ax.set_title(_title(g, f"{PLOT_QUANTITIES[q][2]} against {_AXIS_WORDS[axis].split()[-1]}", system)
                 + "\n" + _subtitle(info["n_shown"], excluded), fontsize=9)
    if rk.size == 0:
        _empty(ax)
        info.update(log_x=False, log_y=False, profile=None, data=None)
        return fig, info
    log_x = wants_log(rk)
    constant = is_constant(vk)
    log_y = wants_log(vk) and not constant
    prof = radial_profile(rk, vk, nbins=nbins, log=log_x, min_count=PROFILE_MIN_COUNT)
    ok = np.isfinite(prof["median"])
    ax.fill_between(prof["r_median"][ok], prof["p16"][ok], prof["p84"][ok], color="tab:blue", alpha=0.3,
                    linewidth=0, label="16-84 percentile", zorder=Z_BAND)
    info["cloud"] = draw_cloud(ax, rk, vk, log_x=log_x, log_y=log_y)  # every particle, visible at any N
    ax.plot(prof["r_median"][ok], prof["median"][ok], color="tab:blue", lw=1.5, zorder=Z_MEDIAN,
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
        ax.plot(rr, law * unit.factor, color="tab:red", lw=1.2, ls="--", zorder=Z_LAW,
                label=f"prescribed: {law_text(g.model).replace('sink isink', g.centre.label)} (mid-plane)")
        cs_b = midplane_law_cs(g.model, prof["r_median"] / length.factor, g.centre.position, g.sinks, g.plan.params)
        data["law"] = (cs_b if q == "sound_speed" else
                       g.dump.units.temperature_coef * float(g.plan.params.get("mu")) * cs_b * cs_b) * unit.factor
        info["law"] = law_text(g.model)
    _mark_sinks_1d(ax, g, axis, length, rk)
    _scales(ax, log_x, log_y)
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
    vk = g.values[q] * unit.factor if keep.all() else g.values[q][keep] * unit.factor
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
    x, y, m = g.values["density"], g.values[q], g.mass  # code units; scaled below, by blocks where they are binned
    keep = np.isfinite(x) & np.isfinite(y) & np.isfinite(m)
    n_bad = int(keep.size - np.count_nonzero(keep))
    excluded = {"NaN or inf": n_bad} if n_bad else {}
    everyone = n_bad == 0
    fig = _new_figure(size, dpi)
    ax = fig.add_subplot(1, 1, 1)
    info = {"kind": "phase", "quantity": q, "n_shown": int(keep.size - n_bad), "excluded": excluded,
            "x_unit": ux.name, "y_unit": uy.name}
    ax.set_xlabel(quantity_label("density", ux))
    ax.set_ylabel(quantity_label(q, uy))
    ax.set_title(_title(g, f"density-{PLOT_QUANTITIES[q][2]} phase diagram (mass-weighted)", system) + "\n"
                 + _subtitle(info["n_shown"], excluded), fontsize=9)
    if n_bad == keep.size:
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

    def shown(v, factor, kept):  # the kept values in the shown unit: one array of them at a time
        return v * factor if everyone else v[kept] * factor

    vx = shown(x, ux.factor, keep)
    ex, log_x, cx = edges_for(vx)
    x_const = float(np.median(vx)) if cx else None
    del vx
    vy = shown(y, uy.factor, keep)
    ey, log_y, cy = edges_for(vy)
    y_const = float(np.median(vy)) if cy else None
    del vy
    total = float(m.sum() if everyone else m[keep].sum())
    H = np.zeros((ex.size - 1, ey.size - 1))
    block = plot_cloud.BLOCK  # binned by blocks: no N-sized temporaries beyond a block
    for a in range(0, keep.size, block):
        sl = slice(a, a + block)
        kb = keep[sl]
        bx, by, bm = x[sl] * ux.factor, y[sl] * uy.factor, m[sl] / total
        if not kb.all():
            bx, by, bm = bx[kb], by[kb], bm[kb]
        H += np.histogram2d(bx, by, bins=[ex, ey], weights=bm)[0]
    del keep
    Hm = np.ma.masked_where(H <= 0, H)
    vmin = float(H[H > 0].min()) if (H > 0).any() else 1e-6
    mesh = ax.pcolormesh(ex, ey, Hm.T, norm=LogNorm(vmin=vmin, vmax=float(H.max())), cmap="viridis",
                         rasterized=True)
    cb = fig.colorbar(mesh, ax=ax)
    cb.set_label("fraction of the gas mass per cell")
    _scales(ax, log_x, log_y)
    for v0, axis_obj in ((x_const, ax.xaxis), (y_const, ax.yaxis)):
        if v0 is not None:
            axis_obj.set_ticks([v0])
            axis_obj.set_ticklabels([fmt_value(v0)])
    ax.grid(True, alpha=0.3)
    _finish(fig)
    ii, jj = np.nonzero(H)
    info.update(log_x=log_x, log_y=log_y, hist=H, x_edges=ex, y_edges=ey,
                data={"x_lo": ex[ii], "x_hi": ex[ii + 1], "y_lo": ey[jj], "y_hi": ey[jj + 1],
                      "mass_fraction": H[ii, jj]})
    return fig, info


