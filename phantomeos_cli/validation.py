"""Checks of parameter values, the same wherever a value comes from (``--set``, the run's ``.in``
file, ``compute()``'s ``params``, scalars or per-particle arrays).

* Text is read with Fortran's number syntax, as Phantom reads its ``.in`` file (list-directed
  ``read(valstring,*)``): ASCII digits, an optional sign, point and exponent (``e``, ``d`` or ``q``,
  or a signed exponent without a letter: ``1.5+3``); ``1_000``, Unicode digits and ``0x10``, which
  Python's ``float()`` takes, are refused.  ``NaN``/``Inf`` are read and then refused as not finite.
* Ranges: ``ParamSpec.minimum``/``maximum`` (inclusive; ``minimum_exclusive`` makes the minimum a
  strict bound, e.g. mu > 0) hold for every value of a per-particle array too.
* Composition: where a model has both X and Z, Y = 1 - X - Z must not be negative.
"""
from __future__ import annotations

import math
import re
from collections.abc import Callable
from typing import Any

import numpy as np

from .errors import ParameterError

_REAL = re.compile(r"[+-]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eEdDqQ][+-]?[0-9]+|[+-][0-9]+)?", re.ASCII)
_SPECIAL = re.compile(r"([+-]?)(inf|infinity|nan(?:\([A-Za-z0-9_]*\))?)", re.ASCII | re.IGNORECASE)


def fortran_real(text: str) -> float:
    """A number written as Fortran reads one (see the module docstring); ValueError otherwise."""
    t = str(text).strip()
    if _REAL.fullmatch(t):
        mantissa, exponent = t, ""
        m = re.search(r"[eEdDqQ]|(?<=[0-9.])[+-]", t)
        if m:
            mantissa, exponent = t[: m.start()], t[m.end():] if t[m.start()] not in "+-" else t[m.start():]
        return float(f"{mantissa}e{exponent}" if exponent else mantissa)  # float(): no OverflowError (inf)
    m = _SPECIAL.fullmatch(t)
    if m:
        return float(m.group(1) + ("nan" if m.group(2).lower().startswith("nan") else "inf"))
    raise ValueError(f"not a Fortran number: {t!r}")


def fortran_integral(text: str) -> float:
    """An integer as text: Fortran's integer syntax, or (kept from earlier releases) a real of
    integral value (``2.0``, ``3d0``); the value as a float, checked by the caller."""
    return fortran_real(text)


def shown(value: Any, limit: int = 60) -> str:
    """repr of ``value`` for a one-line message, shortened to about ``limit`` characters."""
    r = repr(value)
    return r if len(r) <= limit else r[: limit - 3] + "..."


def _bounds_text(spec) -> str:
    lo = "" if spec.minimum is None else (f"> {spec.minimum}" if getattr(spec, "minimum_exclusive", False)
                                          else f">= {spec.minimum}")
    hi = "" if spec.maximum is None else f"<= {spec.maximum}"
    return " and ".join(b for b in (lo, hi) if b)


def _outside(spec, a: np.ndarray) -> np.ndarray:
    bad = ~np.isfinite(a)
    with np.errstate(invalid="ignore"):
        if spec.minimum is not None:
            bad |= (a <= spec.minimum) if getattr(spec, "minimum_exclusive", False) else (a < spec.minimum)
        if spec.maximum is not None:
            bad |= a > spec.maximum
    return bad


def check_value(spec: Any, val: Any, where: str) -> None:
    """A one-line ParameterError if ``val`` (scalar or per-particle array) is not finite or outside the
    spec's range."""
    if isinstance(val, bool) or spec.kind in (bool, str):
        return
    if isinstance(val, np.ndarray) and val.ndim > 0:
        a = np.asarray(val, dtype=np.float64)
        bad = _outside(spec, a)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            rng = _bounds_text(spec)
            raise ParameterError(f"{where}: {spec.name}: {int(bad.sum())} of {a.size} per-particle value(s) are "
                                 f"not finite{' or not ' + rng if rng else ''} (the first at index {i}: {a[i]!r});"
                                 f" fix those values")
        return
    if isinstance(val, (int, float, np.integer, np.floating)):
        x = float(val)
        if not math.isfinite(x):
            raise ParameterError(f"{where}: {spec.name}={x} is not a finite number; give e.g. "
                                 f"{spec.name}={spec.default if spec.default is not None else 1}")
        if _outside(spec, np.float64(x)):
            lo_word = "at or below" if getattr(spec, "minimum_exclusive", False) else "below"
            if spec.minimum is not None and (x <= spec.minimum if getattr(spec, "minimum_exclusive", False)
                                             else x < spec.minimum):
                raise ParameterError(f"{where}: {spec.name}={val} is {lo_word} its minimum {spec.minimum} "
                                     f"(it must be {_bounds_text(spec)})")
            raise ParameterError(f"{where}: {spec.name}={val} is above its maximum {spec.maximum}")


def check_composition(params: Any, where_of: Callable[[str], str]) -> None:
    """Y = 1 - X - Z >= 0 where both X and Z are parameters (scalars or per-particle arrays);
    ``where_of(name)`` names the source of a value for the message."""
    if "X" not in params or "Z" not in params:
        return
    X, Z = params["X"], params["Z"]
    try:
        y = 1.0 - np.asarray(X, dtype=np.float64) - np.asarray(Z, dtype=np.float64)
    except (TypeError, ValueError):
        return
    with np.errstate(invalid="ignore"):
        # a little round-off is allowed: X = 0.7, Z = 0.3 gives Y = -5.6e-17
        bad = y < -4 * np.finfo(float).eps
    if np.any(bad):
        src = where_of("X") if where_of("X") == where_of("Z") else f"{where_of('X')} and {where_of('Z')}"
        if np.ndim(y) == 0:
            raise ParameterError(f"{src}: X={X} and Z={Z} give a helium fraction Y = 1 - X - Z = {float(y):.3g} < 0;"
                                 f" X + Z must not exceed 1")
        i = int(np.flatnonzero(np.broadcast_to(bad, np.shape(y)))[0])
        raise ParameterError(f"{src}: X + Z exceeds 1 (Y = 1 - X - Z < 0) for {int(np.sum(bad))} of {np.size(y)} "
                             f"particle(s) (the first at index {i}); X + Z must not exceed 1")
