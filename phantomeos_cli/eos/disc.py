"""Locally isothermal discs: ieos 3 (about the origin), 6 (about sink ``isink``), 13 (Farris et al.
2014 generalised to all sinks) and 14 (Farris et al. 2014, first two sinks).

All floor P/rho at cs_min^2 with gfortran's ``max`` (``max(nan, c) = c``).  A particle exactly on
the centre or a sink gets P/rho = inf, as in Phantom (the floor does not remove it); these are
counted in the result's flags.
"""
from __future__ import annotations

import numpy as np

from ..errors import MissingInputError, ParameterError
from .common import CS_MIN, ISINK, MU, POLYK, QFACDISC, fortran_max, temperature_from_ponrho
from .registry import EOSState, register

FLAG_ON_CENTRE = "particle at r = 0 from the temperature centre (Phantom gives P/rho = inf)"
FLAG_ON_SINK = "particle exactly on a sink (Phantom gives P/rho = inf)"
FLAG_NO_SINKS = "no sinks: 0/0 in Phantom, floored to cs_min^2 by gfortran's max"

_YIELDS = ("pressure", "sound_speed", "temperature")
_PARAMS = (POLYK, QFACDISC, CS_MIN, MU)


def _finish(ponrho: np.ndarray, state: EOSState, p, flags: dict) -> dict:
    """Apply the cs_min floor and derive cs and T (the common tail of cases 3, 6, 7, 13, 14)."""
    ponrho = fortran_max(ponrho, p.cs_min * p.cs_min)
    out = {"ponrho": ponrho, "sound_speed": np.sqrt(ponrho), "flags": flags}
    if "temperature" in state.quantities:
        out["temperature"] = temperature_from_ponrho(ponrho, p.mu, state.units)
    return out


def _r2_from(xyz: np.ndarray, cx: float = 0.0, cy: float = 0.0, cz: float = 0.0) -> np.ndarray:
    """(x-cx)^2 + (y-cy)^2 + (z-cz)^2 summed in Phantom's order."""
    dx = xyz[:, 0] - cx
    dy = xyz[:, 1] - cy
    dz = xyz[:, 2] - cz
    return dx * dx + dy * dy + dz * dz


_DISC = dict(geometry="disc", floor="cs_min", temperature_range=(2.7, 1e10))


@register(3, "locally isothermal disc (about the origin)", needs=("xyz",), yields=_YIELDS, parameters=_PARAMS,
          centre="origin", **_DISC)
def locally_isothermal(state: EOSState, p) -> dict:
    """P/rho = max(polyk (x^2+y^2+z^2)^(-qfacdisc), cs_min^2); r is spherical, from the origin."""
    r2 = _r2_from(state.xyz)
    with np.errstate(divide="ignore", over="ignore"):
        ponrho = p.polyk * np.power(r2, -p.qfacdisc)
    flags = {FLAG_ON_CENTRE: (r2 == 0.0) & (p.qfacdisc > 0)}
    return _finish(ponrho, state, p, flags)


def effective_isink(isink: int, nsink: int) -> int:
    """Phantom's init_eos turns isink = 0 into 1; anything outside 1..nsink is an error here."""
    i = 1 if int(isink) == 0 else int(isink)
    if not 1 <= i <= nsink:
        raise ParameterError(f"ieos=6: isink={isink} but there are {nsink} sink(s); "
                             f"set --set isink=N with 1 <= N <= {nsink}")
    return i


@register(6, "locally isothermal disc (about sink isink)", needs=("xyz", "sinks"), yields=_YIELDS,
          parameters=_PARAMS + (ISINK,), centre="sink isink", **_DISC)
def locally_isothermal_sink(state: EOSState, p) -> dict:
    """As ieos 3 but r measured from sink ``isink`` (1-based; 0 means 1, as init_eos sets it)."""
    sinks = state.sinks
    if sinks.shape[0] == 0:
        raise MissingInputError("ieos=6 needs sink particles but there are none; check ieos "
                                "(--set ieos=3 centres on the origin)")
    i = effective_isink(p.isink, sinks.shape[0])
    r2 = _r2_from(state.xyz, *sinks[i - 1, :3])
    with np.errstate(divide="ignore", over="ignore"):
        ponrho = p.polyk * np.power(r2, -p.qfacdisc)
    flags = {FLAG_ON_SINK: (r2 == 0.0) & (p.qfacdisc > 0)}
    return _finish(ponrho, state, p, flags)


def _farris(state: EOSState, p, sinks: np.ndarray) -> dict:
    """P/rho = polyk (sum m_i/r_i)^(2q) / (sum m_i)^(2q), summed over ``sinks`` in order."""
    n = state.rho.shape[0]
    mass_r = np.zeros(n)
    mass = 0.0
    on_sink = np.zeros(n, dtype=bool)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for x, y, z, m in sinks[:, :4]:  # a loop over sinks, not particles
            r = np.sqrt(_r2_from(state.xyz, x, y, z))
            on_sink |= r == 0.0
            mass_r = mass_r + m / r
            mass = mass + m
        q2 = 2 * p.qfacdisc
        ponrho = p.polyk * np.power(mass_r, q2) / np.power(mass, q2)
    flags = {FLAG_ON_SINK: on_sink}
    if sinks.shape[0] == 0:
        flags[FLAG_NO_SINKS] = np.ones(n, dtype=bool)
    return _finish(ponrho, state, p, flags)


@register(13, "locally isothermal, Farris et al. (2014) generalised to N sinks", needs=("xyz", "sinks"),
          yields=_YIELDS, parameters=_PARAMS, centre="all sinks (mass-weighted)", **_DISC)
def farris_nsinks(state: EOSState, p) -> dict:
    """Case 13: the Farris prescription summed over every sink."""
    return _farris(state, p, state.sinks)


@register(14, "locally isothermal, Farris et al. (2014) binary", needs=("xyz", "sinks"), yields=_YIELDS,
          parameters=_PARAMS, centre="sinks 1 and 2 (mass-weighted)", **_DISC)
def farris_binary(state: EOSState, p) -> dict:
    """Case 14: the Farris prescription with sinks 1 and 2 only, whatever nptmass is.

    With a single sink Phantom reads a zeroed second row (m2 = 0 at the origin); we do the same."""
    sinks = state.sinks
    if sinks.shape[0] == 0:
        raise MissingInputError("ieos=14 needs sink particles (a binary) but there are none; check ieos "
                                "(--set ieos=3 centres on the origin)")
    two = np.zeros((2, 4))
    k = min(2, sinks.shape[0])
    two[:k] = sinks[:k, :4]
    out = _farris(state, p, two)
    if k == 1:
        out["warnings"] = ["ieos=14 with one sink: Phantom uses a zero-mass second sink at the origin; so do we"]
    return out


# -- the prescribed laws, as pure functions of position (checks and plots compare the recomputed values
# with them, and draw them as lines): cs^2 before the cs_min floor, code units.  They restate the
# formulas above independently of the model functions (which stay the compiled path's reference).

def _sink_rows(sinks) -> np.ndarray:
    return np.zeros((0, 4)) if sinks is None else np.asarray(sinks, dtype=float).reshape(-1, 4)


def prescribed_cs2_origin(xyz, sinks, p) -> np.ndarray:
    """ieos 3: cs^2 = polyk r^(-2q), r spherical from the origin."""
    with np.errstate(divide="ignore", over="ignore"):
        return p.polyk * np.power(_r2_from(np.asarray(xyz, dtype=float)), -p.qfacdisc)


def prescribed_cs2_sink(xyz, sinks, p) -> np.ndarray:
    """ieos 6: cs^2 = polyk r^(-2q), r spherical from sink isink."""
    s = _sink_rows(sinks)
    c = s[effective_isink(p.isink, s.shape[0]) - 1, :3]
    with np.errstate(divide="ignore", over="ignore"):
        return p.polyk * np.power(_r2_from(np.asarray(xyz, dtype=float), *c), -p.qfacdisc)


def _farris_cs2(xyz, s: np.ndarray, p) -> np.ndarray:
    xyz = np.asarray(xyz, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        mass_r = sum((m / np.sqrt(_r2_from(xyz, x, y, z)) for x, y, z, m in s), np.zeros(xyz.shape[0]))
        return p.polyk * (mass_r / s[:, 3].sum()) ** (2 * p.qfacdisc)


def prescribed_cs2_farris_all(xyz, sinks, p) -> np.ndarray:
    """ieos 13: cs^2 = polyk (sum m_i/r_i / sum m_i)^(2q) over every sink."""
    return _farris_cs2(xyz, _sink_rows(sinks), p)


def prescribed_cs2_farris_binary(xyz, sinks, p) -> np.ndarray:
    """ieos 14: as ieos 13 over sinks 1 and 2 (a missing second sink: zero mass at the origin)."""
    s = np.zeros((2, 4))
    rows = _sink_rows(sinks)[:2]
    s[:rows.shape[0]] = rows
    return _farris_cs2(xyz, s, p)


locally_isothermal.prescribed_cs2 = prescribed_cs2_origin
locally_isothermal.law_text = r"$c_s^2 = K\,r^{-2q}$, r from the origin"
locally_isothermal_sink.prescribed_cs2 = prescribed_cs2_sink
locally_isothermal_sink.law_text = r"$c_s^2 = K\,r^{-2q}$, r from sink isink"
farris_nsinks.prescribed_cs2 = prescribed_cs2_farris_all
farris_nsinks.law_text = r"$c_s^2 = K\,(\sum m_i/r_i\,/\sum m_i)^{2q}$, all sinks"
farris_binary.prescribed_cs2 = prescribed_cs2_farris_binary
farris_binary.law_text = r"$c_s^2 = K\,(\sum m_i/r_i\,/\sum m_i)^{2q}$, sinks 1 and 2"
