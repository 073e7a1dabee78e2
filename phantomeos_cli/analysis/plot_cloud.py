"""The particle cloud behind a profile: visible at any N from 10^3 to 10^8.

Up to :data:`SCATTER_MAX` particles every one is drawn as a point (rasterised), its size and opacity
falling with N so that a cloud stays grey where points pile up and dark where they do not; beyond
that, a 2-D histogram of every particle (counts per cell on a log grey scale), whose cost and file
size do not grow with N.  Either way no particle is left out (no subsample) and the cloud is drawn
above the percentile band and below the median and the law."""
from __future__ import annotations

import numpy as np

#: the most particles drawn one by one; beyond, a 2-D histogram
SCATTER_MAX = 100_000
#: cells of the 2-D histogram (x, y)
CELLS = (300, 200)
#: points per block where every particle is binned (cell counts, the phase diagram): no N-sized temporaries
BLOCK = 1 << 20
#: stacking order on a profile: band, cloud, median, law
Z_BAND, Z_CLOUD, Z_MEDIAN, Z_LAW = 1.0, 2.0, 3.0, 4.0


def point_style(n: int) -> tuple[float, float]:
    """(marker area in pt^2, alpha) for a cloud of ``n`` points: 10 pt^2 at 0.9 for 10^3 or fewer,
    down to 1 pt^2 at 0.1 (the floor, reached near 10^5)."""
    f = 1e3 / max(int(n), 1)
    return float(np.clip(10.0 * f ** 0.35, 1.0, 10.0)), float(np.clip(0.9 * f ** 0.5, 0.1, 0.9))


def _edges(v: np.ndarray, n: int, log: bool) -> np.ndarray:
    lo, hi = float(np.min(v)), float(np.max(v))
    if log and lo > 0:
        return np.geomspace(lo, hi * (1 + 1e-12), n + 1) if hi > lo else np.geomspace(lo * 0.99, lo * 1.01, n + 1)
    if hi <= lo:
        hi = lo + (abs(lo) if lo else 1.0) * 1e-6
    return np.linspace(lo, hi + (hi - lo) * 1e-12, n + 1)


def cell_counts(x: np.ndarray, y: np.ndarray, xe: np.ndarray, ye: np.ndarray, log_x: bool, log_y: bool,
                block: int | None = None) -> np.ndarray:
    """Counts of (x, y) in the cells of edges ``xe``, ``ye`` (evenly spaced, in log where ``log_*``):
    (len(xe)-1, len(ye)-1), by blocks of ``block`` points (default :data:`BLOCK`; no N-sized temporaries
    beyond a block)."""
    block = block or BLOCK
    nx, ny = xe.size - 1, ye.size - 1
    tx = (np.log10 if log_x else np.asarray)
    ty = (np.log10 if log_y else np.asarray)
    x0, dx = float(tx(xe[0])), float(tx(xe[-1]) - tx(xe[0])) / nx
    y0, dy = float(ty(ye[0])), float(ty(ye[-1]) - ty(ye[0])) / ny
    out = np.zeros(nx * ny, dtype=np.int64)
    for a in range(0, x.size, block):
        bx, by = x[a:a + block], y[a:a + block]
        ix = np.clip(((tx(bx) - x0) / dx).astype(np.int64), 0, nx - 1)
        iy = np.clip(((ty(by) - y0) / dy).astype(np.int64), 0, ny - 1)
        out += np.bincount(ix * ny + iy, minlength=nx * ny)
    return out.reshape(nx, ny)


def draw_cloud(ax, x: np.ndarray, y: np.ndarray, *, log_x: bool, log_y: bool) -> dict:
    """Draw the particles (x, y) on ``ax``; returns {'mode': 'points' or 'cells', 'label', 'artist',
    'size', 'alpha'} (size and alpha of points; cells: the counts and edges)."""
    from matplotlib.colors import LinearSegmentedColormap, LogNorm

    n = int(x.size)
    if n <= SCATTER_MAX:
        s, alpha = point_style(n)
        art = ax.scatter(x, y, s=s, c="0.3", alpha=alpha, linewidths=0, rasterized=True, zorder=Z_CLOUD,
                         label=f"particles (all {n})")
        return {"mode": "points", "label": art.get_label(), "artist": art, "size": s, "alpha": alpha}
    xe, ye = _edges(x, CELLS[0], log_x), _edges(y, CELLS[1], log_y)
    counts = cell_counts(x, y, xe, ye, log_x, log_y)
    grey = LinearSegmentedColormap.from_list("cloud", ["0.75", "0.1"])
    shown = np.ma.masked_where(counts == 0, counts).T
    art = ax.pcolormesh(xe, ye, shown, cmap=grey, norm=LogNorm(vmin=1, vmax=max(int(counts.max()), 2)),
                        rasterized=True, zorder=Z_CLOUD, linewidth=0)
    art.sticky_edges.x[:] = []  # the axes keep their margins, as about points
    art.sticky_edges.y[:] = []
    label = f"particles (all {n}, grey: count per cell, log)"
    ax.scatter([], [], s=9, c="0.3", label=label)  # the legend's entry
    return {"mode": "cells", "label": label, "artist": art, "counts": counts, "x_edges": xe, "y_edges": ye}
