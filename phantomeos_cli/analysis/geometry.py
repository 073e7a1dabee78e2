"""Where an EOS is centred, which radius a profile uses, and the prescribed law of locally isothermal EOS.

Everything here reads the registry: an entry's ``centre`` (one of
:data:`~phantomeos_cli.eos.registry.CENTRES`, or None), ``geometry`` and ``floor``, and, for the
locally isothermal models, the entry's ``cs2_law`` and ``law_text`` (written in ``eos/disc.py`` and
``eos/stratified.py``).  No ieos numbers appear here.

Centres: 'origin' -> (0, 0, 0); 'sink isink' -> sink ``isink`` (0 means 1, as Phantom's init_eos);
'all sinks (mass-weighted)' -> the centre of mass of every sink; 'sinks 1 and 2 (mass-weighted)'
-> that of the first two.  An EOS without a spatial law (centre None) is centred on the origin.
``--centre`` takes x,y,z (code units), sinkN (1-based) or com (the sinks' centre of mass; the gas's
when there are no sinks).
"""
from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from ..errors import ParameterError

AXES = ("x", "y", "z", "R", "r")
#: rows per block where a per-particle result is computed by blocks (no N x 3 temporaries)
BLOCK = 1 << 20


@dataclass(frozen=True)
class Centre:
    position: tuple  # (x, y, z) code units
    label: str  # words, e.g. 'sink 1', 'the origin'


def sink_com(sinks: np.ndarray, first: int | None = None) -> np.ndarray:
    s = np.asarray(sinks, dtype=float)[:first]
    m = s[:, 3]
    if s.shape[0] == 0 or not m.sum() > 0:
        return np.zeros(3)
    return (s[:, :3] * m[:, None]).sum(axis=0) / m.sum()


def eos_centre(model, params, sinks) -> Centre:
    """The centre of ``model``'s spatial law (see the module docstring)."""
    sinks = np.zeros((0, 4)) if sinks is None else np.asarray(sinks, dtype=float).reshape(-1, 4)
    c = model.centre
    if c is None or c == "origin":
        return Centre((0.0, 0.0, 0.0), "the origin")
    if c == "sink isink":
        from ..eos.disc import effective_isink

        i = effective_isink(params.get("isink", 0), sinks.shape[0])
        return Centre(tuple(map(float, sinks[i - 1, :3])), f"sink {i}")
    if c == "all sinks (mass-weighted)":
        return Centre(tuple(map(float, sink_com(sinks))), "the sinks' centre of mass")
    if c == "sinks 1 and 2 (mass-weighted)":
        return Centre(tuple(map(float, sink_com(sinks, 2))), "the centre of mass of sinks 1 and 2")
    raise ValueError(f"unknown centre {c!r}")  # the registry refuses others


def parse_centre(text: str | None, model, params, sinks, gas_com=None) -> Centre:
    """``--centre``: None (the EOS's own), 'x,y,z', 'sinkN' or 'com'."""
    if text is None:
        return eos_centre(model, params, sinks)
    sinks = np.zeros((0, 4)) if sinks is None else np.asarray(sinks, dtype=float).reshape(-1, 4)
    t = str(text).strip().lower()
    m = re.fullmatch(r"sink\s*(\d+)", t)
    if m:
        i = int(m.group(1))
        if not 1 <= i <= sinks.shape[0]:
            raise ParameterError(f"--centre {text}: the dump has {sinks.shape[0]} sink(s); give sink1..sink"
                                 f"{sinks.shape[0]}" if sinks.shape[0] else f"--centre {text}: the dump has no sinks")
        return Centre(tuple(map(float, sinks[i - 1, :3])), f"sink {i}")
    if t == "com":
        if sinks.shape[0]:
            return Centre(tuple(map(float, sink_com(sinks))), "the sinks' centre of mass")
        if gas_com is None:
            raise ParameterError("--centre com: the dump has no sinks")
        return Centre(tuple(map(float, gas_com)), "the gas centre of mass")
    try:
        xyz = tuple(float(v) for v in t.split(","))
    except ValueError:
        xyz = ()
    if len(xyz) != 3 or not all(np.isfinite(xyz)):
        raise ParameterError(f"--centre {text!r}: give x,y,z (code units), sinkN or com")
    return Centre(xyz, f"({xyz[0]:g}, {xyz[1]:g}, {xyz[2]:g})")


def axis_values(xyz: np.ndarray, axis: str, centre) -> np.ndarray:
    """Cylindrical R or spherical r about ``centre``, or the plain x, y or z coordinate."""
    if axis not in AXES:
        raise ParameterError(f"--axis {axis!r}: choose one of {', '.join(AXES)}")
    if axis in "xyz":
        return np.asarray(xyz[:, "xyz".index(axis)], dtype=float)
    xyz = np.asarray(xyz, dtype=float)
    c = np.asarray(centre, dtype=float)
    out = np.empty(xyz.shape[0])
    for a in range(0, xyz.shape[0], BLOCK):  # by blocks: no N x 3 temporaries beside the result
        d = xyz[a:a + BLOCK] - c
        r2 = d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1]
        if axis == "r":
            r2 = r2 + d[:, 2] * d[:, 2]
        np.sqrt(r2, out=out[a:a + BLOCK])
    return out


def is_flat(xyz: np.ndarray, centre, ratio: float = 0.3) -> bool:
    """A flattened distribution about ``centre`` (rms |z| < ratio x rms R): a disc."""
    d = np.asarray(xyz, dtype=float) - np.asarray(centre, dtype=float)
    if d.shape[0] < 2:
        return False
    rms_z = np.sqrt(np.nanmean(d[:, 2] ** 2))
    rms_r = np.sqrt(np.nanmean(d[:, 0] ** 2 + d[:, 1] ** 2))
    return bool(rms_z < ratio * rms_r)


def elongated_axis(xyz: np.ndarray, factor: float = 3.0) -> str | None:
    """'x' (or y, z) when the particles' extent (1st-99th percentile) along it is at least ``factor``
    times that along both others: a shock tube; else None."""
    if xyz.shape[0] < 2:
        return None
    lo, hi = np.nanpercentile(xyz, [1.0, 99.0], axis=0)
    ext = hi - lo
    for k in range(3):
        others = np.delete(ext, k)
        if ext[k] > 0 and np.all(factor * others <= ext[k]):
            return "xyz"[k]
    return None


def box_elongated_axis(header, factor: float = 3.0) -> str | None:
    """As :func:`elongated_axis` for the box the header gives (xmin..zmax, written by Phantom for
    periodic or bounded setups such as shock tubes, whose box reaches far beyond the gas in x)."""
    try:
        ext = np.array([float(header[f"{a}max"]) - float(header[f"{a}min"]) for a in "xyz"])
    except (KeyError, TypeError, ValueError):
        return None
    for k in range(3):
        others = np.delete(ext, k)
        if np.all(np.isfinite(ext)) and ext[k] > 0 and np.all(others > 0) and np.all(factor * others <= ext[k]):
            return "xyz"[k]
    return None


def default_axis(model, xyz: np.ndarray, centre, header=None) -> str:
    """R for discs (the registry's geometry 'disc', or a flattened distribution), x (y, z) for shock
    tubes (the header's box or the particles elongated along one axis), r otherwise."""
    if model.geometry == "disc":
        return "R"
    long = (box_elongated_axis(header) if header is not None else None) or elongated_axis(xyz)
    if long is not None:
        return long
    return "R" if is_flat(xyz, centre) else "r"


def has_law(model) -> bool:
    """The model has a prescribed cs(R) law (registry ``cs2_law``) to draw and check against."""
    return model.floor is not None and model.cs2_law is not None


def law_cs2(model, xyz, sinks, params) -> np.ndarray:
    """The prescribed cs^2 at ``xyz``, with the floor applied as Phantom does (max(cs2, floor^2))."""
    cs2 = np.asarray(model.cs2_law(xyz, sinks, params), dtype=float)
    if model.floor is not None:
        f = float(params.get(model.floor, 0.0))
        cs2 = np.where(cs2 > f * f, cs2, np.where(np.isnan(cs2), cs2, f * f))
    return cs2


def law_text(model) -> str:
    return model.law_text or "prescribed law"


def midplane_law_cs(model, radii, centre, sinks, params, n_phi: int = 64) -> np.ndarray:
    """The prescribed cs on circles of radius ``radii`` about ``centre`` in its mid-plane, averaged
    over ``n_phi`` azimuths (exactly the law for ieos with one centre; the azimuthal mean for the
    Farris weights, which depend on the angle to the binary)."""
    radii = np.asarray(radii, dtype=float)
    phi = (np.arange(n_phi) + 0.5) * (2 * np.pi / n_phi)
    c = np.asarray(centre, dtype=float)
    pts = np.empty((radii.size * n_phi, 3))
    pts[:, 0] = (radii[:, None] * np.cos(phi)[None, :]).ravel() + c[0]
    pts[:, 1] = (radii[:, None] * np.sin(phi)[None, :]).ravel() + c[1]
    pts[:, 2] = c[2]
    cs = np.sqrt(law_cs2(model, pts, sinks, params)).reshape(radii.size, n_phi)
    return cs.mean(axis=1)
