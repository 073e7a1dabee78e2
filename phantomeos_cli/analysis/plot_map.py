"""The map figure: a cross-section (or column average) through the centre, by sarracen's SPH
interpolation of the particles in the window."""
from __future__ import annotations

import numpy as np

from .plot_data import _positions, gather
from .plot_style import (
    DEFAULT_DPI,
    DEFAULT_SIZE,
    PLOT_QUANTITIES,
    _finish,
    _length,
    _new_figure,
    _plain_axis,
    _title,
    _unit_for,
    canonical_quantity,
    fmt_value,
    is_constant,
    quantity_label,
    tick_text,
)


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
    from ..selection import check_window, empty_window_error

    win = check_window(win, f"{pos_plan.dump.path}: " + (f"--box {window}" if isinstance(window, str) else
                                                         "the map window" + (f" about --centre {centre}" if centre
                                                                             else "")))
    gas_xyz = xyz
    del xyz, mass
    g = gather(pos_plan.dump, q, infile=infile, overrides=overrides, tables=tables, centre=centre, window=win,
               chunk=chunk, select=select)
    if np.asarray(g.values[q]).size == 0:
        raise empty_window_error(str(pos_plan.dump.path), win, gas_xyz)
    del gas_xyz
    # sarracen (with seaborn and scipy.stats: about 2 s) only once the window is known to be drawable, so
    # that a window refused above is a prompt one-line error
    import pandas as pd
    import sarracen
    import sarracen.interpolate as interp
    from matplotlib.colors import LogNorm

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


