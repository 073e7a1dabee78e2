"""The ``law`` check of the locally isothermal EOS: the recomputed cs against the prescribed law about
the EOS's centre, the cs_min floor, the fitted slope and the gas's offset (docs/check.md)."""
from __future__ import annotations

import math

import numpy as np

from ..stats import RunningStats
from .report import FAIL, NA, PASS, WARN, Check

#: the recomputed cs may differ from the prescribed law by round-off only (the law is evaluated by
#: an independent restatement of the formula in the family module): relative tolerance
LAW_RTOL = 1e-12
#: a warning when this fraction of the gas (or more) sits at the cs_min floor
FLOOR_WARN_FRACTION = 0.25
#: a warning when the fitted d ln cs / d ln R about the centre differs from -q by more than this
SLOPE_TOLERANCE = 0.1
#: a warning when the gas centre of mass is this many median radii (or more) from the EOS's centre
OFFSET_WARN = 0.25


class LawAccumulator:
    """Per chunk: the largest deviation from the law, the floor count, the (ln R, ln cs) regression sums,
    the gas centre of mass and the radius statistics (a fixed few numbers and one histogram)."""

    def __init__(self, pl, centre, sinks):
        self.model, self.params, self.sinks = pl.model, pl.params, sinks
        self.centre = centre
        self.law_max_rel = 0.0
        self.law_worst = -1
        self.law_nonfinite = 0
        self.n_floor = 0
        self.reg = np.zeros(6)  # n, sx, sy, sxx, sxy, syy of (ln R, ln cs), off the floor
        self.com = np.zeros(4)  # sum m x, m y, m z, m
        self.radius = RunningStats()
        floor = pl.model.floor
        self.cs_min = float(pl.params.get(floor, 0.0)) if floor else None

    def update(self, cr, xyz, mass) -> None:
        from ..geometry import law_cs2

        res = cr.result
        if "sound_speed" not in res:
            return
        n = cr.n
        cs = np.asarray(res["sound_speed"], dtype=float)
        law = np.sqrt(law_cs2(self.model, xyz, self.sinks, self.params))
        ok = np.isfinite(cs) & np.isfinite(law) & (law > 0)
        self.law_nonfinite += int(np.count_nonzero(np.isfinite(cs) != np.isfinite(law)))
        if ok.any():
            rel = np.abs(cs[ok] - law[ok]) / law[ok]
            k = int(np.argmax(rel))
            if rel[k] > self.law_max_rel:
                self.law_max_rel, self.law_worst = float(rel[k]), int(cr.index[ok][k])
        floor2 = (self.cs_min or 0.0) ** 2
        at_floor = cs == np.sqrt(floor2)
        self.n_floor += int(np.count_nonzero(at_floor))
        d = xyz - self.centre
        R = np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1])
        fit = ok & ~at_floor & (R > 0) & (cs > 0)
        if fit.any():
            lx, ly = np.log(R[fit]), np.log(cs[fit])
            self.reg += [lx.size, lx.sum(), ly.sum(), (lx * lx).sum(), (lx * ly).sum(), (ly * ly).sum()]
        m = np.broadcast_to(mass, (n,))
        fm = np.isfinite(xyz).all(axis=1)
        self.com[:3] += (xyz[fm] * m[fm, None]).sum(axis=0)
        self.com[3] += float(m[fm].sum())
        self.radius.update(np.sqrt((d * d).sum(axis=1)))


def law_check(acc, length, suspects: str = "") -> Check:
    from ..geometry import law_text

    model, p = acc.model, acc.pl.params
    L = acc.law
    if L is None:
        return Check("law", NA, f"ieos {model.ieos} prescribes no cs(R)", {})
    n = acc.n
    frac = L.n_floor / n if n else 0.0
    n_fit, sx, sy, sxx, sxy, syy = L.reg
    slope = corr = math.nan
    if n_fit >= 3:
        vx, vy, cxy = sxx - sx * sx / n_fit, syy - sy * sy / n_fit, sxy - sx * sy / n_fit
        if vx > 0:
            slope = cxy / vx
            corr = cxy / math.sqrt(vx * vy) if vy > 0 else math.nan
    q = float(p.get("qfacdisc", math.nan))
    median_r = L.radius.median
    offset = math.nan
    if L.com[3] > 0:
        offset = float(np.linalg.norm(L.com[:3] / L.com[3] - acc.centre))
    numbers = {"law": law_text(model), "centre": acc.centre_label, "centre_xyz": list(acc.centre),
               "max_rel_deviation": L.law_max_rel, "worst_index": L.law_worst, "rtol": LAW_RTOL,
               "n_nonfinite_mismatch": L.law_nonfinite, "cs_min": L.cs_min, "n_floor": L.n_floor,
               "floor_fraction": frac, "slope_dlncs_dlnR": slope, "expected_slope": -q, "correlation": corr,
               "n_fit": int(n_fit), "gas_com_offset": offset, "median_radius": median_r}
    where = f"about {acc.centre_label}"
    if L.law_max_rel > LAW_RTOL or L.law_nonfinite:
        return Check("law", FAIL, f"recomputed cs differs from the prescribed law ({law_text(model)}) by up to "
                     f"{L.law_max_rel:.3g} relative (particle {L.law_worst}), over {LAW_RTOL:g}"
                     + (f"; {L.law_nonfinite} finite/non-finite mismatches" if L.law_nonfinite else ""), numbers)
    text = (f"cs follows the law {where} to {L.law_max_rel:.2g}; d ln cs/d ln R = {slope:.4f} (law: {-q:.4g}), "
            f"correlation {corr:.4f}; {L.n_floor} ({100 * frac:.3g}%) at the cs_min floor")
    warns = []
    if frac >= FLOOR_WARN_FRACTION:
        warns.append(f"{100 * frac:.3g}% of the gas at the cs_min floor (>= {100 * FLOOR_WARN_FRACTION:g}%): "
                     f"T there is the floor, not the law")
    if math.isfinite(slope) and math.isfinite(q) and abs(slope + q) > SLOPE_TOLERANCE:
        warns.append(f"fitted slope {slope:.3f} differs from -q = {-q:.4g} by more than {SLOPE_TOLERANCE:g}")
    if math.isfinite(offset) and median_r > 0 and offset >= OFFSET_WARN * median_r:
        warns.append(f"the gas centre of mass is {offset * length.factor:.3g} {length.name} from {acc.centre_label} "
                     f"({offset / median_r:.2g} median radii): the gas is not centred where the EOS is")
    if warns:
        return Check("law", WARN, "; ".join(warns) + (f": check {suspects}" if suspects else "") + f" ({text})",
                     numbers)
    return Check("law", PASS, text, numbers)
