"""Ticks every figure shares: labels written in full (no offset, no multiplier, as many digits as
neighbouring ticks need to differ), log axes labelled at decades, 1-2-5 or every integer mantissa
(whichever set is the densest that fits the axis), and a last pass after the layout that thins any
axis whose visible tick labels still overlap (:func:`declutter`), so no two labels collide at any
range or figure size."""
from __future__ import annotations

import math

import numpy as np
from matplotlib.ticker import Formatter, LogLocator, MaxNLocator, NullFormatter

#: mantissas per decade of a log axis, densest first
_LOG_SUBS = ((1, 2, 3, 4, 5, 6, 7, 8, 9), (1, 2, 3, 5), (1, 2, 5), (1, 3), (1,))
#: at most this many labelled ticks on one axis (fewer where the axis is short: get_tick_space)
MAX_TICKS = 9
#: pixels kept free between two tick labels
PAD_PX = 2.0


def full_text(v: float, digits: int = 6) -> str:
    """``v`` with ``digits`` significant digits (trailing zeros dropped): 0.25, 13.72 from 1e-3 to
    1e5, else $2.5\\times10^{6}$ or $10^{-7}$."""
    if v == 0:
        return "0"
    digits = max(int(digits), 1)
    a = abs(v)
    if 1e-3 <= a < 1e5:
        return f"{float(f'{v:.{digits - 1}e}'):.12g}"  # rounded to ``digits``, written without exponent
    mant, exp = f"{v:.{digits - 1}e}".split("e")
    mant = mant.rstrip("0").rstrip(".") if "." in mant else mant
    exp = int(exp)
    if mant in ("1", "-1"):
        return f"${'-' if mant == '-1' else ''}10^{{{exp}}}$"
    return f"${mant}\\times10^{{{exp}}}$"


def _digits_needed(values) -> int:
    """The fewest significant digits (1..10) at which every value is written exactly enough: within
    1e-9 of the largest |value| (so 0.30000000000000004 is 0.3 and 1.025e6 keeps its 5)."""
    v = np.asarray([x for x in values if np.isfinite(x)], dtype=float)
    if v.size == 0:
        return 1
    scale = float(np.max(np.abs(v))) or 1.0
    for d in range(1, 11):
        rounded = np.array([float(f"{x:.{d - 1}e}") for x in v])
        if np.all(np.abs(rounded - v) <= 1e-9 * scale):
            return d
    return 10


class FullTicks(Formatter):
    """Each tick labelled with its full value (:func:`full_text`), with the digits its neighbours need."""

    def __call__(self, x, pos=None):
        locs = [t for t in getattr(self, "locs", ()) if np.isfinite(t)]
        return full_text(x, _digits_needed(locs + [x]) if locs else 6)

    def format_ticks(self, values):
        self.set_locs(values)
        d = _digits_needed(values)
        return [full_text(v, d) for v in values]


class LogTicks(MaxNLocator):
    """Major ticks of a log axis: the densest of 1..9, 1-2-3-5, 1-2-5, 1-3 or 1 per decade (every k-th
    decade beyond) with at most ``numticks`` ticks in view (default: what the axis length holds, at
    most :data:`MAX_TICKS`); over a range so narrow that fewer than three such ticks fall in view,
    evenly spaced round values as on a linear axis."""

    def __init__(self, numticks: int | None = None):
        super().__init__()
        self.numticks = numticks

    def _max_ticks(self) -> int:
        if self.numticks is not None:
            return max(1, int(self.numticks))
        try:
            space = int(self.axis.get_tick_space()) if self.axis is not None else MAX_TICKS
        except (AttributeError, TypeError, ValueError):
            space = MAX_TICKS
        return max(2, min(space, MAX_TICKS))

    def __call__(self):
        vmin, vmax = self.axis.get_view_interval()
        return self.tick_values(vmin, vmax)

    def tick_values(self, vmin, vmax):
        vmin, vmax = sorted((float(vmin), float(vmax)))
        if not (vmax > 0 and np.isfinite(vmax)):
            return np.array([])
        if not (vmin > 0 and np.isfinite(vmin)):
            vmin = vmax * 1e-3
        nmax = self._max_ticks()
        lo, hi = math.floor(math.log10(vmin)) - 1, math.ceil(math.log10(vmax)) + 1
        tol = 1e-9

        def inside(t):
            return vmin * (1 - tol) <= t <= vmax * (1 + tol)

        best: list = []
        for subs in _LOG_SUBS:  # the densest set that fits
            ticks = [m * 10.0 ** e for e in range(lo, hi + 1) for m in subs if inside(m * 10.0 ** e)]
            if len(ticks) <= nmax:
                best = ticks
                break
        else:  # even the decades do not fit: every k-th decade, at multiples of k
            decades = [e for e in range(lo, hi + 1) if inside(10.0 ** e)]
            k = math.ceil(len(decades) / nmax)
            best = [10.0 ** e for e in decades if e % k == 0]
        if len(best) >= min(3, nmax):
            return np.array(best)
        # a narrow range (within a factor of a few): round values spaced evenly, all positive
        lin = MaxNLocator(nbins=max(nmax - 1, 1), steps=[1, 2, 2.5, 5, 10]).tick_values(vmin, vmax)
        lin = [t for t in lin if t > 0 and inside(t)]
        return np.array(lin if len(best) < len(lin) <= nmax else best)


def log_axis(axis) -> None:
    """A log axis labelled by :class:`LogTicks` and :class:`FullTicks`; minor ticks unlabelled."""
    axis.set_major_locator(LogTicks())
    axis.set_major_formatter(FullTicks())
    axis.set_minor_locator(LogLocator(subs="auto"))
    axis.set_minor_formatter(NullFormatter())


def style_log_axes(fig) -> None:
    """Every log axis of ``fig`` (colour bars too) labelled as :func:`log_axis` says."""
    for ax in fig.axes:
        cb = getattr(ax, "_colorbar", None)
        for axis in (ax.xaxis, ax.yaxis):
            if axis.get_scale() != "log" or isinstance(axis.get_major_locator(), LogTicks):
                continue
            if cb is not None and axis is (ax.yaxis if cb.orientation == "vertical" else ax.xaxis):
                cb.locator, cb.formatter = LogTicks(), FullTicks()
                cb.minorlocator, cb.minorformatter = LogLocator(subs="auto"), NullFormatter()
            else:
                log_axis(axis)


def plain_axis(axis) -> None:
    """A linear axis: every tick labelled with its full value (no offset, no multiplier)."""
    axis.set_major_formatter(FullTicks())


# ------------------------------------------------------------------------------------ the last pass
def visible_tick_labels(axis) -> list:
    """The tick labels drawn on ``axis`` (after a draw): visible, non-empty, their tick in view."""
    lo, hi = sorted(axis.get_view_interval())
    span = (hi - lo) or 1.0
    out = []
    for ticks in (axis.get_major_ticks(), axis.get_minor_ticks()):
        for t in ticks:
            loc = t.get_loc()
            if loc is None or not (lo - 1e-9 * span <= loc <= hi + 1e-9 * span):
                continue
            for lab in (t.label1, t.label2):
                if lab.get_visible() and lab.get_text().strip():
                    out.append(lab)
    return out


def overlapping(labels, renderer, pad: float = PAD_PX) -> bool:
    """Whether any two of ``labels`` (Text) overlap on the canvas, ``pad`` pixels kept between them."""
    boxes = [lab.get_window_extent(renderer) for lab in labels]
    for i in range(len(boxes)):
        for j in range(i + 1, len(boxes)):
            a, b = boxes[i], boxes[j]
            if (a.x0 < b.x1 + pad and b.x0 < a.x1 + pad and a.y0 < b.y1 + pad and b.y0 < a.y1 + pad):
                return True
    return False


def _thin(axis) -> bool:
    """One step fewer labels on ``axis``; False when nothing is left to remove."""
    if not isinstance(axis.get_minor_formatter(), NullFormatter) and any(
            lab.get_visible() and lab.get_text().strip() for t in axis.get_minor_ticks() for lab in (t.label1,)):
        axis.set_minor_formatter(NullFormatter())
        return True
    n = len([lab for lab in visible_tick_labels(axis)])
    loc = axis.get_major_locator()
    if isinstance(loc, LogTicks):
        if n <= 1:
            return False
        loc.numticks = n - 1
        return True
    if type(loc).__name__ in ("AutoLocator", "MaxNLocator"):
        if n <= 2:
            return False
        axis.set_major_locator(MaxNLocator(nbins=max(n - 2, 1), steps=[1, 2, 2.5, 5, 10]))
        return True
    return False


def declutter(fig, layout=None, rounds: int = 12) -> None:
    """Wherever an axis's visible tick labels overlap, thin that axis (minor labels first, then fewer
    major ticks) and look again, until none overlap; ``layout`` (e.g. ``fig.tight_layout``) is run
    before each look, so the labels are measured where they will be drawn."""
    for _ in range(rounds):
        if layout is not None:
            layout()
        fig.draw_without_rendering()
        renderer = fig.canvas.get_renderer()
        changed = False
        for ax in fig.axes:
            for axis in (ax.xaxis, ax.yaxis):
                if overlapping(visible_tick_labels(axis), renderer) and _thin(axis):
                    changed = True
        if not changed:
            return
