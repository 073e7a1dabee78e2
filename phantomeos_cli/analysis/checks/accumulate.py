"""What the checks need, gathered chunk by chunk in memory that does not grow with N.

Held: a :class:`~phantomeos_cli.analysis.stats.RunningStats` per checked quantity (exact counts,
min, max, mean; a 4 MB bit-pattern histogram for the median), the stored comparison's few numbers
per quantity, per flag reason six numbers, and the physics checks' binned moments: the law's
regression sums, the disc's 13 x 800 fine-shell moments, the composition's 80-bin mass histogram,
the virial's eight sums.  Positions, velocities and ``poten`` are read per chunk only where a check
uses them.
"""
from __future__ import annotations

import math

import numpy as np

from ..stats import RunningStats
from .composition import X_DEFAULT, Z_DEFAULT, CompositionAccumulator
from .disc import DiscAccumulator
from .law import LawAccumulator
from .stored_check import pressure_scale, step_allowance
from .virial import VELOCITIES, VirialAccumulator, not_expected

#: outputs checked for NaN/inf and negative values, with density (the gas density the EOS used)
CHECKED = ("density", "pressure", "sound_speed", "temperature", "gamma", "mu")


def _number(text) -> float:
    return float(str(text).strip().replace("d", "e").replace("D", "e"))


def composition_inputs(pl, overrides, infile) -> tuple[float, float, list]:
    """X, Z for the composition estimate: the EOS's own, else --set, else the .in, else Phantom's
    defaults (recorded as assumptions)."""
    out, notes = [], []
    for name, default in (("X", X_DEFAULT), ("Z", Z_DEFAULT)):
        if name in pl.params:
            out.append(float(pl.params[name]))
        elif name in overrides:
            out.append(_number(overrides[name]))
            notes.append({"kind": "assumed", "name": name, "value": out[-1],
                          "text": f"{name} = {out[-1]:g} for the composition check only, from --set "
                                  f"(ieos {pl.ieos} does not use it)"})
        elif name in infile:
            out.append(_number(infile[name]))
        else:
            out.append(default)
            notes.append({"kind": "default", "name": name, "value": default,
                          "text": f"{name} = {default:g} for the composition check: Phantom's default "
                                  f"({'no .in' if pl.infile_path is None else 'the .in has no ' + name})"})
    return out[0], out[1], notes


class Accumulator:
    def __init__(self, pl, centre, sinks, *, infile: dict, overrides: dict, physical: bool, gcode: float = 1.0):
        from ..geometry import has_law
        from ..stored import StoredComparison

        self.pl = pl
        self.model = pl.model
        self.centre = np.asarray(centre.position, dtype=float)
        self.centre_label = centre.label
        self.sinks = sinks
        self.stats: dict = {}
        self.stored = StoredComparison()
        self.has_stored = bool(pl.stored_columns)
        self.flags: dict = {}
        self.n = 0
        self.result_warnings: list = []
        self.t_out = {"below": 0, "above": 0}
        self.assumptions: list = []
        have = set(pl.dump.source.dtypes)
        xyz_ok = all(k in have for k in "xyz")
        cs_ok = "sound_speed" in pl.quantities
        self.law = LawAccumulator(pl, self.centre, sinks) if has_law(pl.model) and xyz_ok else None
        point_mass = str(infile.get("iexternalforce", "0")).strip() not in ("0", "")
        disc_centre, disc_label = self.centre, centre.label
        if pl.model.centre is None and sinks.shape[0]:  # no law: the disc orbits the heaviest sink
            k = int(np.argmax(sinks[:, 3]))
            disc_centre, disc_label = np.asarray(sinks[k, :3], dtype=float), f"sink {k + 1} (the heaviest)"
        orbits = has_law(pl.model) or sinks.shape[0] > 0 or point_mass
        floor = pl.model.floor
        cs_floor = float(pl.params.get(floor, 0.0) or 0.0) if floor else None
        self.disc = DiscAccumulator(disc_centre, disc_label, cs_floor) if xyz_ok and cs_ok and orbits else None
        self.composition = None
        m = pl.model
        if (physical and "temperature" in m.yields and m.temperature_range is not None
                and ("mu" in m.yields or "mu" in pl.params)):
            X, Z, notes = composition_inputs(pl, overrides, infile)
            self.assumptions += notes
            mu = None if "mu" in m.yields else float(pl.params["mu"])
            self.composition = CompositionAccumulator(pl.dump.units.unit_density, X, Z, mu)
        self.step_columns = ("divv", "h") if "divv" in have and "pressure" in pl.stored_columns else ()
        self.virial = None
        if "pressure" in pl.quantities:
            vel = all(k in have for k in VELOCITIES)
            if "poten" in have:
                self.virial = VirialAccumulator("poten", gcode, vel)
            elif xyz_ok and physical and not_expected(pl, sinks, infile) is None:
                # an isolated adiabatic gas body whose dump holds no poten (the sample star): shells; not in
                # units of 1, where G in code units (6.67e-8, or 1 in a dimensionless test) is unknown
                self.virial = VirialAccumulator("shells", gcode, vel)

    def columns(self, cr, names) -> dict:
        """The gas rows of ``names`` in the chunk of ``cr``, in one read (float64)."""
        names = list(dict.fromkeys(names))
        if not names:
            return {}
        chunk = next(self.pl.dump.chunks(names, cr.stop - cr.start, cr.start, cr.stop))
        return {k: np.asarray(chunk.columns[k], dtype=np.float64)[cr.rows] for k in names}

    def _wanted(self, cr) -> list:
        """Every extra column this chunk's checks read (one read per chunk)."""
        res = cr.result
        shells = self.virial is not None and self.virial.mode == "shells"
        want = []
        if self.law is not None or self.disc is not None or res.flag_masks or shells:
            want += list("xyz")
        if cr.stored and "pressure" in cr.stored:
            want += list(self.step_columns)
        if self.virial is not None and "pressure" in res:
            want += list(self.virial.columns())
        return want

    def update(self, cr, t_range) -> None:
        res = cr.result
        n = cr.n
        if n == 0:
            return
        self.n += n
        mass = cr.mass
        cols = {"density": cr.density, **{q: res[q] for q in CHECKED[1:] if q in res}}
        for q, v in cols.items():
            self.stats.setdefault(q, RunningStats()).update(v, mass)
        for w in res.warnings:
            if w not in self.result_warnings:
                self.result_warnings.append(w)
        if t_range is not None and "temperature" in res:
            t = np.asarray(res["temperature"], dtype=float)
            self.t_out["below"] += int(np.count_nonzero(t < t_range[0]))
            self.t_out["above"] += int(np.count_nonzero(t > t_range[1]))
        extra = self.columns(cr, self._wanted(cr))
        if cr.stored:
            scale = pressure_scale(cr) if "pressure" in cr.stored else {}
            allow = step_allowance(self.pl, cr, extra, scale) if scale and self.step_columns else {}
            self.stored.update(cr.stored, res, cr.index, scale, allow)
        xyz = np.column_stack([extra[k] for k in "xyz"]) if "x" in extra else None
        self._flags(cr, xyz)
        if self.law is not None:
            self.law.update(cr, xyz, mass)
        if self.disc is not None and "sound_speed" in res:
            self.disc.update(xyz, mass, res["sound_speed"])
        if self.composition is not None:
            self.composition.update(cr.density, res, mass)
        if self.virial is not None and "pressure" in res:
            self.virial.update(extra, xyz, mass, cr.density, res["pressure"])

    def _flags(self, cr, xyz) -> None:
        for reason, m in cr.result.flag_masks.items():
            if not np.any(m):
                continue
            d = xyz[m] - self.centre
            r = np.sqrt((d * d).sum(axis=1))
            idx = cr.index[m]
            f = self.flags.setdefault(reason, {"count": 0, "index_min": math.inf, "index_max": -math.inf,
                                               "radius_min": math.inf, "radius_max": -math.inf})
            f["count"] += int(np.count_nonzero(m))
            f["index_min"] = min(f["index_min"], int(idx.min()))
            f["index_max"] = max(f["index_max"], int(idx.max()))
            fin = r[np.isfinite(r)]
            if fin.size:
                f["radius_min"] = min(f["radius_min"], float(fin.min()))
                f["radius_max"] = max(f["radius_max"], float(fin.max()))
