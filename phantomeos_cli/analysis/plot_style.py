"""What every figure shares: the quantities a plot shows (from the quantity table), labels,
ticks without offsets, log-or-linear decisions, titles, the Agg figure (no pyplot)."""
from __future__ import annotations

import math
from collections.abc import Iterator, Mapping

import numpy as np

from ..errors import ParameterError
from ..quantities import QUANTITIES, canonical_name, plottable


class _PlotQuantities(Mapping):
    """{quantity: (dimension, symbol, words)} of the plottable quantities of quantities.QUANTITIES, read
    from the table on each access (a quantity added there is plottable here)."""

    def __getitem__(self, q: str) -> tuple:
        if q not in plottable():
            raise KeyError(q)
        x = QUANTITIES[q]
        return x.dimension, x.symbol, x.label

    def __iter__(self) -> Iterator[str]:
        return iter(plottable())

    def __len__(self) -> int:
        return len(plottable())


#: quantities a plot can show -> (dimension, symbol, words)
PLOT_QUANTITIES = _PlotQuantities()
#: relative spread (max - min)/max|v| under which a quantity counts as constant
CONSTANT_RTOL = 1e-6
DEFAULT_SIZE = (800, 550)  # pixels
DEFAULT_DPI = 100


def canonical_quantity(quantity: str) -> str:
    """The plottable quantity a name or alias (``pres``, ``T``, ``rho``) means; a one-line error otherwise."""
    q = canonical_name(quantity) or quantity
    if q not in PLOT_QUANTITIES:
        raise ParameterError(f"cannot plot {quantity!r}; choose one of {', '.join(PLOT_QUANTITIES)}")
    return q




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
    from .plot_ticks import plain_axis

    plain_axis(axis)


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


def shown_name(name) -> str:
    """A file name as figure text: undecodable bytes as escapes (matplotlib refused them: TypeError)
    and '$' escaped (two of them started mathtext)."""
    from ..io.text import safe_text

    return safe_text(name).replace("$", r"\$")


def _title(g, what: str, system: str) -> str:
    from .display import has_physical_units, time_text

    note = ("; units of 1: T is not a physical temperature" if not has_physical_units(g.dump.units)
            and "temperature" in what else "")
    return (f"{shown_name(g.dump.path.name)}, {time_text(g.dump.header.get('time'), g.dump.units, system)}: {what}\n"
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

    from .plot_ticks import declutter, style_log_axes

    style_log_axes(fig)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # tight_layout's "not compatible" notes on tiny test figures
        declutter(fig, layout=fig.tight_layout)  # laid out, then thinned until no two tick labels overlap


def _empty(ax, text="no finite values to plot") -> None:
    ax.text(0.5, 0.5, text, transform=ax.transAxes, ha="center", va="center")


