"""Locally isothermal discs: ieos 3 (about the origin), 6 (about sink ``isink``), 13 (Farris et al.
2014 generalised to all sinks) and 14 (Farris et al. 2014, first two sinks).

All floor P/rho at cs_min^2 with gfortran's ``max`` (``max(nan, c) = c``).  A particle exactly on
the centre or a sink gets P/rho = inf, as in Phantom (the floor does not remove it); these are
counted in the result's flags.

One compiled pass (:func:`_disc`) does everything per particle: rho from h when the state carries h
(``from_h``), r^2 (or the sum over sinks of m/r) in Phantom's order, the power law, the floor, P, cs,
T and a status code; mu may be per particle.  The powers call the C library's pow, as gfortran's code
does (numpy's vectorised power, which the numpy code before this kernel used, differs from it in the
last bit for ~1% of arguments on AVX-512 machines).  The numpy statement of the same formulas is the
test oracle ``tests/oracles/closed_forms.py``; the tests hold the two bit for bit equal.
"""
from __future__ import annotations

import numpy as np

from ..errors import MissingInputError, ParameterError
from ..params import Params
from .backend import kernel
from .common import (
    BLOCK,
    CS_MIN,
    ISINK,
    MU,
    POLYK,
    QFACDISC,
    check_types,
    density_args,
    density_block,
    density_of,
    first,
    flags_from_status,
    outputs,
    per_particle,
    scalar,
    unclean,
)
from .registry import EOSState, register

FLAG_ON_CENTRE = "particle at r = 0 from the temperature centre (Phantom gives P/rho = inf)"
FLAG_ON_SINK = "particle exactly on a sink (Phantom gives P/rho = inf)"
FLAG_NO_SINKS = "no sinks: 0/0 in Phantom, floored to cs_min^2 by gfortran's max"

_YIELDS = ("pressure", "sound_speed", "temperature")
_PARAMS = (POLYK, QFACDISC, CS_MIN, MU)

ST_ON_CENTRE, ST_NO_SINKS = 1, 2  # ST_ON_CENTRE is "on the sink" for ieos 6, 13, 14
KIND_POWER_LAW, KIND_FARRIS = 3, 13


@kernel(inline=True)
def _loop(kind, from_h, ms, d, x, y, z, centre, sinks, polyk, mq, qpos, q2, pmass, floor, mu, tcoef, o):
    """Blocks of particles in phases, so that the pow calls run in a tight loop of their own and the rest
    vectorises: (1) the base of the power law, polyk's r^2 = (x-cx)^2 + (y-cy)^2 + (z-cz)^2 (kind 3) or
    sum_i m_i/r_i in sink order (kind 13, sinks outer so that particles vectorise), with the status;
    (2) base**(-q) or base**(2q); (3) P/rho = polyk*that (/(sum m)^(2q) for kind 13), the floor
    (gfortran's max: cs_min^2 unless P/rho > it), P, cs, T.  ``o`` ends with the block's scratch (base,
    status: float64 and uint8 arrays of BLOCK elements) made by the caller: an allocation inside the kernel
    makes loading it from numba's cache import numba's array module, about 40 ms of a fresh process."""
    dens, pres, cs, temp, status, base, sb = o
    cx, cy, cz = centre
    nsink = sinks.shape[0]
    expo = mq if kind == 3 else q2
    nflag = 0
    nbad_type = 0
    nunclean = 0
    mu0 = first(mu)  # see common.first
    n = pres.shape[0]
    for blk in range((n + BLOCK - 1) // BLOCK):
        b0 = blk * BLOCK
        m = min(BLOCK, n - b0)
        nbad_type += density_block(from_h, d, dens, b0, m)
        if kind == 3:
            for j in range(m):
                i = b0 + j
                dx = x[i] - cx
                dy = y[i] - cy
                dz = z[i] - cz
                r2 = dx * dx + dy * dy + dz * dz
                base[j] = r2
                sb[j] = 1 if (r2 == 0.0) & qpos else 0
        else:
            for j in range(m):
                base[j] = 0.0
                sb[j] = 2 if nsink == 0 else 0
            for k in range(nsink):
                sx = sinks[k, 0]
                sy = sinks[k, 1]
                sz = sinks[k, 2]
                sm = sinks[k, 3]
                for j in range(m):
                    i = b0 + j
                    dx = x[i] - sx
                    dy = y[i] - sy
                    dz = z[i] - sz
                    r = np.sqrt(dx * dx + dy * dy + dz * dz)
                    sb[j] = 1 if r == 0.0 else sb[j]
                    base[j] = base[j] + sm / r
        for j in range(m):
            base[j] = base[j] ** expo
        for j in range(m):
            i = b0 + j
            r = density_of(i, from_h, d, dens)
            ponrho = polyk * base[j] if kind == 3 else polyk * base[j] / pmass
            ponrho = ponrho if ponrho > floor else floor  # gfortran's max(ponrho, cs_min**2)
            P = ponrho * r
            c = np.sqrt(ponrho)
            T = (tcoef * (mu0 if ms == 0 else mu[i * ms])) * ponrho
            pres[i] = P
            cs[i] = c
            temp[i] = T
            st = sb[j]
            if st != 0:  # status is zeroed (calloc: untouched pages cost nothing)
                status[i] = st
            nflag += st != 0
            nunclean += unclean(r, st, P, c, T)
    return nflag, nbad_type, nunclean


@kernel
def _disc(kind, from_h, d, x, y, z, centre, sinks, polyk, qfacdisc, floor, mu, ms, tcoef, o):
    """Every particle in one pass (``d``: common.density_args' tuple; ``o``: density, P, cs, T, status and
    the block's scratch, see _loop);
    returns (particles with a nonzero status, particles of unknown type).  kind 3: the power law about
    ``centre`` (ieos 3, 6); kind 13: Farris over ``sinks`` (ieos 13, 14)."""
    mq = -qfacdisc
    qpos = qfacdisc > 0
    q2 = 2 * qfacdisc
    mass = 0.0
    for k in range(sinks.shape[0]):
        mass = mass + sinks[k, 3]
    pmass = mass ** q2
    if kind == 3:
        if ms == 0:
            if from_h:
                return _loop(3, True, 0, d, x, y, z, centre, sinks, polyk, mq, qpos, q2, pmass, floor, mu, tcoef, o)
            return _loop(3, False, 0, d, x, y, z, centre, sinks, polyk, mq, qpos, q2, pmass, floor, mu, tcoef, o)
        if from_h:
            return _loop(3, True, ms, d, x, y, z, centre, sinks, polyk, mq, qpos, q2, pmass, floor, mu, tcoef, o)
        return _loop(3, False, ms, d, x, y, z, centre, sinks, polyk, mq, qpos, q2, pmass, floor, mu, tcoef, o)
    if from_h:
        return _loop(13, True, ms, d, x, y, z, centre, sinks, polyk, mq, qpos, q2, pmass, floor, mu, tcoef, o)
    return _loop(13, False, ms, d, x, y, z, centre, sinks, polyk, mq, qpos, q2, pmass, floor, mu, tcoef, o)


def _run(kind: int, ieos: int, state: EOSState, p, centre=(0.0, 0.0, 0.0), sinks=None, reasons=None) -> dict:
    n, from_h, d, dens = density_args(state)
    x, y, z = state.positions()
    mu, ms = per_particle(p.mu, n)
    sinks = np.zeros((0, 4)) if sinks is None else np.ascontiguousarray(sinks[:, :4], dtype=np.float64)
    cs_min = scalar(p, "cs_min", ieos)
    pres, cs, temp = outputs(n, 3, state)
    status = np.zeros(n, dtype=np.uint8)
    polyk, qfacdisc = scalar(p, "polyk", ieos), scalar(p, "qfacdisc", ieos)
    nflag, nbad_type, nunclean = _disc(kind, from_h, d, x, y, z, tuple(float(c) for c in centre), sinks, polyk,
                                       qfacdisc, cs_min * cs_min, mu, ms, state.units.temperature_coef,
                                       (dens, pres, cs, temp, status, np.empty(BLOCK), np.empty(BLOCK, np.uint8)))
    check_types(nbad_type, state)
    out = {"pressure": pres, "sound_speed": cs, "temperature": temp,
           "flags": flags_from_status(status, nflag, reasons), "nothing_to_flag": nunclean == 0}
    if from_h:
        out["density"] = dens
    return out


_DISC = dict(geometry="disc", floor="cs_min", temperature_range=(2.7, 1e10))


def _r2_from(xyz: np.ndarray, cx: float = 0.0, cy: float = 0.0, cz: float = 0.0) -> np.ndarray:
    """(x-cx)^2 + (y-cy)^2 + (z-cz)^2 summed in Phantom's order."""
    dx = xyz[:, 0] - cx
    dy = xyz[:, 1] - cy
    dz = xyz[:, 2] - cz
    return dx * dx + dy * dy + dz * dz


def _sink_rows(sinks: np.ndarray | None) -> np.ndarray:
    return np.zeros((0, 4)) if sinks is None else np.asarray(sinks, dtype=float).reshape(-1, 4)


def prescribed_cs2_origin(xyz: np.ndarray, sinks: np.ndarray | None, p: Params) -> np.ndarray:
    """ieos 3: cs^2 = polyk r^(-2q), r spherical from the origin."""
    with np.errstate(divide="ignore", over="ignore"):
        return p.polyk * np.power(_r2_from(np.asarray(xyz, dtype=float)), -p.qfacdisc)


def prescribed_cs2_sink(xyz: np.ndarray, sinks: np.ndarray | None, p: Params) -> np.ndarray:
    """ieos 6: cs^2 = polyk r^(-2q), r spherical from sink isink."""
    s = _sink_rows(sinks)
    c = s[effective_isink(p.isink, s.shape[0]) - 1, :3]
    with np.errstate(divide="ignore", over="ignore"):
        return p.polyk * np.power(_r2_from(np.asarray(xyz, dtype=float), *c), -p.qfacdisc)


def _farris_cs2(xyz: np.ndarray, s: np.ndarray, p: Params) -> np.ndarray:
    xyz = np.asarray(xyz, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        mass_r = sum((m / np.sqrt(_r2_from(xyz, x, y, z)) for x, y, z, m in s), np.zeros(xyz.shape[0]))
        return p.polyk * (mass_r / s[:, 3].sum()) ** (2 * p.qfacdisc)


def prescribed_cs2_farris_all(xyz: np.ndarray, sinks: np.ndarray | None, p: Params) -> np.ndarray:
    """ieos 13: cs^2 = polyk (sum m_i/r_i / sum m_i)^(2q) over every sink."""
    return _farris_cs2(xyz, _sink_rows(sinks), p)


def prescribed_cs2_farris_binary(xyz: np.ndarray, sinks: np.ndarray | None,
                                 p: Params) -> np.ndarray:
    """ieos 14: as ieos 13 over sinks 1 and 2 (a missing second sink: zero mass at the origin)."""
    s = np.zeros((2, 4))
    rows = _sink_rows(sinks)[:2]
    s[:rows.shape[0]] = rows
    return _farris_cs2(xyz, s, p)


@register(3, "locally isothermal disc (about the origin)", needs=("xyz",), yields=_YIELDS, parameters=_PARAMS,
          centre="origin", from_h=True, **_DISC,
          cs2_law=prescribed_cs2_origin, law_text=r"$c_s^2 = K\,r^{-2q}$, r from the origin")
def locally_isothermal(state: EOSState, p: Params) -> dict:
    """P/rho = max(polyk (x^2+y^2+z^2)^(-qfacdisc), cs_min^2); r is spherical, from the origin."""
    return _run(KIND_POWER_LAW, 3, state, p, reasons={ST_ON_CENTRE: FLAG_ON_CENTRE})


def effective_isink(isink: int, nsink: int) -> int:
    """Phantom's init_eos turns isink = 0 into 1; anything outside 1..nsink is an error here."""
    i = 1 if int(isink) == 0 else int(isink)
    if not 1 <= i <= nsink:
        raise ParameterError(f"ieos=6: isink={isink} but there are {nsink} sink(s); "
                             f"set --set isink=N with 1 <= N <= {nsink}")
    return i


@register(6, "locally isothermal disc (about sink isink)", needs=("xyz", "sinks"), yields=_YIELDS,
          parameters=_PARAMS + (ISINK,), centre="sink isink", from_h=True, **_DISC,
          cs2_law=prescribed_cs2_sink, law_text=r"$c_s^2 = K\,r^{-2q}$, r from sink isink")
def locally_isothermal_sink(state: EOSState, p: Params) -> dict:
    """As ieos 3 but r measured from sink ``isink`` (1-based; 0 means 1, as init_eos sets it)."""
    sinks = state.sinks
    if sinks.shape[0] == 0:
        raise MissingInputError("ieos=6 needs sink particles but there are none; check ieos "
                                "(--set ieos=3 centres on the origin)")
    i = effective_isink(p.isink, sinks.shape[0])
    return _run(KIND_POWER_LAW, 6, state, p, centre=sinks[i - 1, :3], reasons={ST_ON_CENTRE: FLAG_ON_SINK})


@register(13, "locally isothermal, Farris et al. (2014) generalised to N sinks", needs=("xyz", "sinks"),
          yields=_YIELDS, parameters=_PARAMS, centre="all sinks (mass-weighted)", from_h=True, **_DISC,
          cs2_law=prescribed_cs2_farris_all, law_text=r"$c_s^2 = K\,(\sum m_i/r_i\,/\sum m_i)^{2q}$, all sinks")
def farris_nsinks(state: EOSState, p: Params) -> dict:
    """Case 13: the Farris prescription summed over every sink."""
    return _run(KIND_FARRIS, 13, state, p, sinks=state.sinks,
                reasons={ST_ON_CENTRE: FLAG_ON_SINK, ST_NO_SINKS: FLAG_NO_SINKS})


@register(14, "locally isothermal, Farris et al. (2014) binary", needs=("xyz", "sinks"), yields=_YIELDS,
          parameters=_PARAMS, centre="sinks 1 and 2 (mass-weighted)", from_h=True, **_DISC,
          cs2_law=prescribed_cs2_farris_binary, law_text=r"$c_s^2 = K\,(\sum m_i/r_i\,/\sum m_i)^{2q}$, sinks 1 and 2")
def farris_binary(state: EOSState, p: Params) -> dict:
    """Case 14: the Farris prescription with sinks 1 and 2 only, whatever nptmass is.

    With a single sink Phantom reads a zeroed second row (m2 = 0 at the origin); we do the same."""
    sinks = state.sinks
    if sinks.shape[0] == 0:
        raise MissingInputError("ieos=14 needs sink particles (a binary) but there are none; check ieos "
                                "(--set ieos=3 centres on the origin)")
    two = np.zeros((2, 4))
    k = min(2, sinks.shape[0])
    two[:k] = sinks[:k, :4]
    out = _run(KIND_FARRIS, 14, state, p, sinks=two, reasons={ST_ON_CENTRE: FLAG_ON_SINK})
    if k == 1:
        out["warnings"] = ["ieos=14 with one sink: Phantom uses a zero-mass second sink at the origin; so do we"]
    return out


# -- the prescribed laws, as pure functions of position (checks and plots compare the recomputed values
# with them, and draw them as lines): cs^2 before the cs_min floor, code units.  They restate the
# formulas independently of the compiled kernels above (an independent check of them, in numpy).

