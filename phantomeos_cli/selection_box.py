"""``--box`` (as a selection's text and as a map's window) and the checks of a map window."""
from __future__ import annotations

import re

import numpy as np

from .errors import ParameterError
from .selection_grammar import LENGTH_UNITS

_BOX_PART = re.compile(r"^[+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?(?:\s*(?:" + "|".join(LENGTH_UNITS) + r"))?$",
                       re.IGNORECASE)


def box_expression(spec: str) -> str:
    """``xmin,xmax,ymin,ymax[,zmin,zmax]`` -> 'xmin <= x < xmax and ...'; a one-line error otherwise."""
    parts = [p.strip() for p in str(spec).split(",")]
    if len(parts) not in (4, 6) or not all(parts):
        raise ParameterError(f"--box {spec!r}: give xmin,xmax,ymin,ymax or xmin,xmax,ymin,ymax,zmin,zmax")
    for p in parts:
        if not _BOX_PART.match(p):
            raise ParameterError(f"--box {spec!r}: {p!r} is not a number (with an optional length unit, e.g. 10 au)")
    axes = "xyz"[: len(parts) // 2]
    return " and ".join(f"({parts[2 * i]}) <= {a} < ({parts[2 * i + 1]})" for i, a in enumerate(axes))


def box_window(spec: str, udist: float = 1.0) -> tuple:
    """The (xmin, xmax, ymin, ymax) of a --box in code units (``udist``: the dump's length unit, cm)."""
    box_expression(spec)  # the same one-line errors
    out = []
    for p in [p.strip() for p in str(spec).split(",")][:4]:
        m = re.fullmatch(r"([+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)\s*([A-Za-z]*)", p)
        unit = m.group(2).lower()
        if unit and udist == 1.0:
            raise ParameterError(f"--box {spec!r} gives a length unit but the dump is in units of 1 (udist = 1): "
                                 f"give plain numbers in code units")
        out.append(float(m.group(1)) * (LENGTH_UNITS[unit] / udist if unit else 1.0))
    return tuple(out)


#: the most a map window may be wider than high (or higher than wide): a map needs pixels both ways
MAX_WINDOW_ASPECT = 1e4


def check_window(win: tuple | list, what: str = "the map window") -> tuple:
    """``win`` = (xmin, xmax, ymin, ymax) as floats if it can be drawn: finite bounds, xmin < xmax and
    ymin < ymax, a finite width and height, an aspect ratio within :data:`MAX_WINDOW_ASPECT`; a
    one-line ParameterError otherwise (a reversed or zero box, 1e300 or -1e999 bounds, a centre at
    1e308 were internal errors)."""
    try:
        x0, x1, y0, y1 = (float(v) for v in win)
    except (TypeError, ValueError):
        raise ParameterError(f"{what}: give xmin,xmax,ymin,ymax") from None
    if not all(np.isfinite((x0, x1, y0, y1))):
        raise ParameterError(f"{what}: bounds ({x0:g}, {x1:g}, {y0:g}, {y1:g}) must be finite numbers")
    if not (x0 < x1 and y0 < y1):
        raise ParameterError(f"{what}: give xmin < xmax and ymin < ymax (got x {x0:g}..{x1:g}, y {y0:g}..{y1:g})")
    w, h = x1 - x0, y1 - y0
    if not (np.isfinite(w) and np.isfinite(h)) or max(w / h, h / w) > MAX_WINDOW_ASPECT:
        raise ParameterError(f"{what}: x {x0:g}..{x1:g} by y {y0:g}..{y1:g} cannot be drawn (width and height "
                             f"must be finite and within a factor {MAX_WINDOW_ASPECT:g} of each other)")
    return (x0, x1, y0, y1)


def empty_window_error(where: str, win: tuple, xyz: np.ndarray) -> ParameterError:
    """The one-line error of a map window that holds no gas particle: where the gas is."""
    x0, x1, y0, y1 = win
    span = ""
    ok = np.isfinite(xyz).all(axis=1) if len(xyz) else np.zeros(0, bool)
    if ok.any():
        lo, hi = xyz[ok, :2].min(axis=0), xyz[ok, :2].max(axis=0)
        span = f"; the gas spans x {lo[0]:.4g}..{hi[0]:.4g}, y {lo[1]:.4g}..{hi[1]:.4g} (code units)"
    return ParameterError(f"{where}: the map window x {x0:.4g}..{x1:.4g}, y {y0:.4g}..{y1:.4g} (code units) holds "
                          f"no gas particle, not even within 2h{span}; give a --box over the gas")
