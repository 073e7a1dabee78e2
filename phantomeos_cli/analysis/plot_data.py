"""Gathering what a figure draws: the dump evaluated chunk by chunk, only the plotted columns kept
(:class:`Gathered`); positions for a map's window; units of the axes."""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..errors import UnsupportedEOSError
from .plot_style import PLOT_QUANTITIES, canonical_quantity


# ------------------------------------------------------------------------------------------ gathering
@dataclass
class Gathered:
    """What a plot of one dump draws, gathered chunk by chunk (code units, T in K)."""

    plan: object
    xyz: np.ndarray
    values: dict  # {quantity: array}, density included
    mass: np.ndarray
    h: np.ndarray | None
    sinks: np.ndarray
    centre: object  # geometry.Centre
    eos_centre: object
    flags: dict = field(default_factory=dict)

    @property
    def dump(self):
        return self.plan.dump

    @property
    def model(self):
        return self.plan.model

    @property
    def n(self) -> int:
        return int(self.mass.shape[0])


def _plan(dump, quantities, infile=None, overrides=None, tables=None, select=None):
    from ..pipeline import plan

    return plan(dump, infile=infile, overrides=overrides, quantities=quantities, tables=tables, strict=False,
                select=select)


def window_selection(window, select=None) -> str:
    """The selection of the particles that contribute to a map window: inside it or within 2h of it
    (the kernel's support), and ``select`` if given."""
    x0, x1, y0, y1 = (float(v) for v in window)
    text = (f"x >= {x0!r} - 2*h and x <= {x1!r} + 2*h and y >= {y0!r} - 2*h and y <= {y1!r} + 2*h")
    return f"({select}) and {text}" if select else text


def _positions(dump, select=None, infile=None, overrides=None, tables=None, limit: int = 1_000_000):
    """(plan, xyz, mass, n_gas): positions and masses of the gas rows (a deterministic every-k-th
    subsample of at most ``limit``, enough for percentiles), read without evaluating the EOS."""
    from ..pipeline import DEFAULT_CHUNK

    pl = _plan(dump, None, infile, overrides, tables, select)
    cols = list(dict.fromkeys(pl.selection_columns + ["x", "y", "z"]))
    step = max(1, -(-pl.dump.n_rows // limit))
    xyz, mass, n_gas = [], [], 0
    mot = pl.dump.massoftype()
    for c in pl.dump.chunks(cols, DEFAULT_CHUNK):
        keep = pl.kept_rows(c)
        rows = np.flatnonzero(keep)
        n_gas += rows.size
        rows = rows[(c.start + rows) % step == 0]
        xyz.append(np.column_stack([np.asarray(c.columns[k], dtype=np.float64)[rows] for k in "xyz"]))
        it = c.columns.get("itype")
        mass.append(mot[np.asarray(it, dtype=np.int64)[rows] - 1] if it is not None else np.full(rows.size, mot[0]))
    xyz_all = np.concatenate(xyz) if xyz else np.zeros((0, 3))
    return pl, xyz_all, (np.concatenate(mass) if mass else np.zeros(0)), n_gas


def gather(dump, quantity: str = "temperature", *, infile=None, overrides=None, tables=None, centre=None,
           with_h: bool = False, window=None, chunk: int | None = None, threads: int | None = None,
           also=(), select=None) -> Gathered:
    """Evaluate ``dump`` chunk by chunk and keep the gas rows' positions, ``quantity`` (and ``also``),
    density and mass; ``select``: only the particles a selection keeps; with ``window`` ((xmin, xmax,
    ymin, ymax) code units) only the particles within 2h of it (for maps), with h: the EOS is
    evaluated for those alone."""
    from ..pipeline import DEFAULT_CHUNK
    from .geometry import eos_centre, parse_centre

    q = canonical_quantity(quantity)
    wanted = [x for x in dict.fromkeys([q, *map(canonical_quantity, also)]) if x != "density"]
    if window is not None:
        select = window_selection(window, select)
    pl = _plan(dump, None, infile, overrides, tables, select)
    from ..eos.derived.spec import DERIVED, unavailable

    for x in wanted:
        if x in DERIVED and unavailable(x, pl.model):
            raise UnsupportedEOSError(f"{pl.dump.path.name}: {unavailable(x, pl.model)}")
    missing = [x for x in wanted if x not in pl.model.yields and x not in DERIVED]
    if missing:
        yields = ", ".join(sorted(set(pl.model.yields) & set(PLOT_QUANTITIES)) + ["density"])
        raise UnsupportedEOSError(f"ieos={pl.ieos} ({pl.model.name}) gives no {missing[0]} for {pl.dump.path.name}; "
                                  f"choose -q from {yields}")
    pl = _plan(pl.dump, tuple(wanted) or None, infile, overrides, tables, pl.selection)
    sinks = pl.dump.sink_array()
    parts = {k: [] for k in ("xyz", "mass", "h", *wanted, "density")}
    flags: dict = {}
    for cr in pl.results(chunk or DEFAULT_CHUNK, threads):
        if cr.n == 0:
            continue
        cols = ["x", "y", "z"] + (["h"] if with_h or window is not None else [])
        c = next(pl.dump.chunks(cols, cr.stop - cr.start, cr.start, cr.stop)).columns
        xyz = np.column_stack([np.asarray(c[k], dtype=np.float64)[cr.rows] for k in "xyz"])
        keep = slice(None)
        h = np.abs(np.asarray(c["h"], dtype=np.float64)[cr.rows]) if "h" in c else None
        if window is not None:
            x0, x1, y0, y1 = window
            m2 = 2.0 * h
            keep = ((xyz[:, 0] >= x0 - m2) & (xyz[:, 0] <= x1 + m2) & (xyz[:, 1] >= y0 - m2) & (xyz[:, 1] <= y1 + m2)
                    & np.isfinite(h))
        parts["xyz"].append(xyz[keep])
        parts["mass"].append(np.broadcast_to(cr.mass, (cr.n,))[keep])
        if h is not None:
            parts["h"].append(h[keep])
        for x in wanted:
            parts[x].append(np.asarray(cr.result[x], dtype=np.float64)[keep])
        parts["density"].append(np.asarray(cr.density, dtype=np.float64)[keep])
        for reason, n in cr.result.flags.items():
            flags[reason] = flags.get(reason, 0) + n
    cat = {}
    for k in list(parts):  # one column at a time, its chunks freed as it is joined: a peak of one column more
        v = parts.pop(k)
        cat[k] = np.concatenate(v) if v else np.zeros((0, 3) if k == "xyz" else 0)
        del v
    if cat["mass"].size == 0 and window is None:
        from ..errors import DumpReadError

        what = (f"that the selection {pl.selection.text!r} keeps" if pl.selection is not None
                else "(itype 1 or 3 with h > 0)")
        raise DumpReadError(f"{pl.dump.path}: no gas particles {what} to plot")
    own = eos_centre(pl.model, pl.params, sinks)
    gas_com = _mass_centre(cat["xyz"], cat["mass"]) if cat["mass"].size and cat["mass"].sum() > 0 else None
    cen = parse_centre(centre, pl.model, pl.params, sinks, gas_com=gas_com)
    values = {x: cat[x] for x in wanted}
    values["density"] = cat["density"]
    return Gathered(pl, cat["xyz"], values, cat["mass"], cat["h"] if cat["h"].size else None, sinks, cen, own, flags)


def _mass_centre(xyz: np.ndarray, mass: np.ndarray) -> np.ndarray:
    """The mass-weighted mean position of the rows with finite positions, by blocks (no N-sized
    temporaries)."""
    from .geometry import BLOCK as block

    num, den = np.zeros(3), 0.0
    for a in range(0, mass.size, block):
        p, m = xyz[a:a + block], mass[a:a + block]
        ok = np.isfinite(p).all(axis=1)
        if not ok.all():
            p, m = p[ok], m[ok]
        num += m @ p
        den += float(m.sum())
    return num / den


