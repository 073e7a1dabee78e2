"""``disc_hydrostatic``: a disc's measured scale height against cs/Omega (vertical hydrostatic equilibrium).

A disc in vertical hydrostatic equilibrium about a central mass M has rho ~ exp(-z^2 / 2 H^2) with
H = cs / Omega, Omega = sqrt(G M / R^3).  The particles give H (their mass-weighted dispersion out of
the disc's own plane), the EOS gives cs: a wrong polyk, qfacdisc, ieos or gamma changes cs and not the
particles, so the ratio H_measured / (cs/Omega) shows it even when the dump stores no temperature.

What is held (bounded memory for any N): per fine shell of spherical radius r about the EOS's centre
(:data:`FINE_BINS` log-spaced shells over :data:`LOG_R_RANGE`), 13 mass moments: n, sum m, sum m d
(3), sum m d d^T (6), sum m r, sum m cs^2 r^3 (d = position - centre).  After the pass neighbouring
shells are merged into radial bins of at least :data:`MIN_PER_BIN` particles.  In each bin:

* the disc's own plane is the bin's: the normal is the eigenvector of the smallest eigenvalue of the
  mass-weighted covariance of d (a ring's in-plane spread is ~R^2/2, its vertical one H^2), so tilted
  and warped discs are measured in their local plane; H_measured^2 is that eigenvalue;
* (cs/Omega)^2 = <cs^2 r^3>_m / (G M): mass-weighted over the bin, r ~ R to O((H/R)^2);
* bins whose measured H exceeds :data:`THICK` r (thick tori: the thin-disc relation does not hold)
  are left out and counted (judged on the particles, not on the EOS under test).

M is the mass of the sinks inside the disc's inner edge (the radius holding 1% of the gas mass)
about the centre, or the .in's external point mass (``mass1``, iexternalforce 1, 9, 11, ...).
Self-gravity (disc mass over :data:`SELF_GRAVITY` M) compresses the disc below cs/Omega: there the
check only warns.  Thresholds are in docs/check.md with the measurements behind them.
"""
from __future__ import annotations

import math

import numpy as np

from .report import FAIL, NA, PASS, WARN, Check

LOG_R_RANGE = (-8.0, 8.0)  #: log10 r [code units] covered by the fine shells
FINE_BINS = 800  #: 0.02 dex each
MIN_PER_BIN = 50  #: particles per merged radial bin (at least; also n_gas / MAX_BINS)
MAX_BINS = 20
THICK = 0.5  #: bins with a measured H > THICK r are not thin-disc and are left out
#: a disc is a disc when its mass-weighted H/r (median over bins) is below this
FLAT = 0.3
#: mass-weighted H_measured/(cs/Omega): pass within [1/WARN_RATIO, WARN_RATIO], fail beyond FAIL_RATIO
WARN_RATIO = 1.33
FAIL_RATIO = 2.0
#: |d ln(ratio) / d ln r| over the bins: a warning above SLOPE_WARN, a failure above SLOPE_FAIL
SLOPE_WARN = 0.15
SLOPE_FAIL = 0.3
#: disc mass / central mass above which self-gravity matters (warn only)
SELF_GRAVITY = 0.1
#: the external forces whose central point mass is the .in's mass1 (Phantom writes mass1 for them)
POINT_MASS_FORCES = {1: "star", 4: "prdrag", 9: "Lense-Thirring", 11: "Einstein precession", 14: "gnewton"}

_NMOM = 14
#: bins where more than this mass fraction sits at the EOS's cs floor are left out: there cs is the
#: floor (a numerical device), which Phantom's disc setup does not use for H (mpidisc_ieos3: 60 % of the gas)
FLOOR_BIN = 0.5


class DiscAccumulator:
    """The fine-shell moments of one dump (see the module docstring)."""

    def __init__(self, centre, label: str = "the centre", cs_floor: float | None = None):
        self.centre = np.asarray(centre, dtype=float)
        self.label = label
        self.cs_floor = float(cs_floor) if cs_floor else 0.0
        self.mom = np.zeros((_NMOM, FINE_BINS))
        self.n_outside = 0

    def update(self, xyz, mass, cs) -> None:
        d = xyz - self.centre
        r2 = (d * d).sum(axis=1)
        cs = np.asarray(cs, dtype=float)
        ok = np.isfinite(r2) & (r2 > 0) & np.isfinite(cs)
        if not ok.any():
            return
        d, r2, cs = d[ok], r2[ok], cs[ok]
        m = np.broadcast_to(np.asarray(mass, dtype=float), ok.shape)[ok]
        r = np.sqrt(r2)
        lo, hi = LOG_R_RANGE
        k = np.floor((np.log10(r) - lo) / (hi - lo) * FINE_BINS).astype(np.int64)
        inside = (k >= 0) & (k < FINE_BINS)
        self.n_outside += int(np.count_nonzero(~inside))
        k, d, m, r, cs = k[inside], d[inside], m[inside], r[inside], cs[inside]
        x, y, z = d[:, 0], d[:, 1], d[:, 2]
        floor = m * (cs <= self.cs_floor * (1.0 + 1e-12)) if self.cs_floor > 0 else np.zeros_like(m)
        weights = (None, m, m * x, m * y, m * z, m * x * x, m * x * y, m * x * z, m * y * y, m * y * z, m * z * z,
                   m * r, m * cs * cs * r * r * r, floor)
        for j, w in enumerate(weights):
            self.mom[j] += np.bincount(k, weights=w, minlength=FINE_BINS)

    def edge_radius(self, fraction: float = 0.01) -> float:
        """The radius enclosing ``fraction`` of the gas mass (fine-shell resolution)."""
        cm = np.cumsum(self.mom[1])
        if cm[-1] <= 0:
            return math.nan
        k = int(np.searchsorted(cm, fraction * cm[-1]))
        lo, hi = LOG_R_RANGE
        return 10.0 ** (lo + (hi - lo) * k / FINE_BINS)

    def bins(self, gm: float) -> list[dict]:
        """Merged radial bins: r, n, mass, H_measured, H_expected (cs/Omega), ratio, normal, thick."""
        n_total = self.mom[0].sum()
        need = max(MIN_PER_BIN, n_total / MAX_BINS)
        out, acc = [], np.zeros(_NMOM)
        nz = np.nonzero(self.mom[0])[0]
        for k in nz:
            acc += self.mom[:, k]
            if acc[0] >= need or k == nz[-1]:
                if acc[0] >= MIN_PER_BIN:
                    out.append(_bin(acc, gm))
                elif out:  # a small remainder joins the last bin
                    out[-1] = _bin(out[-1]["_mom"] + acc, gm)
                acc = np.zeros(_NMOM)
        return out


def _bin(mom, gm) -> dict:
    n, m = mom[0], mom[1]
    mean = mom[2:5] / m
    s = mom[5:11] / m
    cov = np.array([[s[0], s[1], s[2]], [s[1], s[3], s[4]], [s[2], s[4], s[5]]]) - np.outer(mean, mean)
    w, v = np.linalg.eigh(cov)
    h_meas = math.sqrt(max(w[0], 0.0))
    r = mom[11] / m
    h_exp = math.sqrt(max(mom[12] / m / gm, 0.0)) if gm > 0 else math.nan
    ratio = h_meas / h_exp if h_exp > 0 else math.nan
    return {"r": r, "n": int(n), "mass": m, "H_measured": h_meas, "H_expected": h_exp, "ratio": ratio,
            "aspect": h_meas / r if r > 0 else math.nan, "normal": v[:, 0].tolist(),
            "floor_fraction": mom[13] / m,
            "thick": bool(h_meas > THICK * r), "_mom": mom.copy()}


def central_mass(pl, centre, sinks, r_in, infile) -> tuple[float, str, list]:
    """(M, words, assumptions): the sinks inside ``r_in`` of ``centre``, else the external point mass."""
    notes = []
    s = np.asarray(sinks, dtype=float)
    s = s if s.ndim == 2 else s.reshape(-1, 4)
    if s.shape[0]:
        dist = np.sqrt(((s[:, :3] - np.asarray(centre)) ** 2).sum(axis=1))
        inside = dist <= r_in
        if inside.any():
            idx = [int(i) + 1 for i in np.nonzero(inside)[0]]
            return float(s[inside, 3].sum()), f"sink{'s' if len(idx) > 1 else ''} {', '.join(map(str, idx))}", notes
    try:
        iext = int(float(str(infile.get("iexternalforce", 0)).replace("d", "e")))
    except ValueError:
        iext = 0
    if iext in POINT_MASS_FORCES:
        if "mass1" in infile:
            m1 = float(str(infile["mass1"]).replace("d", "e").replace("D", "e"))
            return m1, f"the .in's external point mass (iexternalforce = {iext}, mass1 = {m1:g})", notes
        notes.append({"kind": "default", "name": "mass1", "value": 1.0,
                      "text": f"mass1 = 1 (Phantom's default; the .in has iexternalforce = {iext} and no mass1)"})
        return 1.0, f"the external point mass (iexternalforce = {iext}, mass1 = 1, Phantom's default)", notes
    return math.nan, "", notes


def _fit_slope(bins) -> float:
    x = np.log([b["r"] for b in bins])
    y = np.log([b["ratio"] for b in bins])
    w = np.array([b["mass"] for b in bins])
    if len(bins) < 3 or not np.ptp(x) > 0:
        return math.nan
    xm, ym = np.average(x, weights=w), np.average(y, weights=w)
    return float(np.sum(w * (x - xm) * (y - ym)) / np.sum(w * (x - xm) ** 2))


def disc_check(acc, pl, sinks, infile, gcode, length, suspects: str) -> Check:
    """The check (module docstring); ``suspects``: the parameters to look at, in words."""
    name = "disc_hydrostatic"
    D = acc.disc
    if D is None:
        return Check(name, NA, "not a disc EOS and no sink or external point mass to orbit", {})
    r_in = D.edge_radius(0.01)
    mc, what, notes = central_mass(pl, D.centre, sinks, r_in, infile)
    acc.assumptions += notes
    if not (mc > 0):
        return Check(name, NA, f"no central mass: no sink within the disc's inner edge ({r_in:.3g} code units "
                     f"from {D.label}) and no external point-mass potential in the .in", {})
    gm = gcode * mc
    bins = D.bins(gm)
    if not bins:
        return Check(name, NA, "too few particles for a radial bin", {})
    aspect = float(np.median([b["aspect"] for b in bins]))
    m_disc = float(D.mom[1].sum())
    numbers = {"central_mass": mc, "central_mass_from": what, "G_code": gcode, "disc_mass": m_disc,
               "disc_to_central_mass": m_disc / mc, "median_aspect_H_over_r": aspect, "r_inner_edge": r_in,
               "thresholds": {"warn_ratio": WARN_RATIO, "fail_ratio": FAIL_RATIO, "slope_warn": SLOPE_WARN,
                              "slope_fail": SLOPE_FAIL, "thick": THICK, "flat": FLAT},
               "bins": [{k: v for k, v in b.items() if k != "_mom"} for b in bins]}
    if not (aspect < FLAT):
        return Check(name, NA, f"the gas is not a thin disc about {D.label} (median H/r {aspect:.2g} "
                     f">= {FLAT:g})", numbers)
    thin = [b for b in bins if not b["thick"] and math.isfinite(b["ratio"]) and b["ratio"] > 0]
    good = [b for b in thin if b["floor_fraction"] <= FLOOR_BIN]
    numbers["n_thick_bins"] = len(bins) - len(thin)
    numbers["n_floor_bins"] = len(thin) - len(good)
    if not thin:
        return Check(name, NA, f"every radial bin is thick (H > {THICK:g} r): not a thin disc", numbers)
    if not good:
        return Check(name, NA, "every thin radial bin is mostly at the cs floor: cs there is the floor, not "
                     "what the disc was set up with", numbers)
    w = np.array([b["mass"] for b in good])
    ratio = float(np.exp(np.average(np.log([b["ratio"] for b in good]), weights=w)))
    slope = _fit_slope(good)
    lo_b = min(good, key=lambda b: b["ratio"])
    hi_b = max(good, key=lambda b: b["ratio"])
    numbers.update({"ratio_mass_weighted": ratio, "slope_dlnratio_dlnr": slope,
                    "ratio_min": lo_b["ratio"], "ratio_max": hi_b["ratio"], "n_bins": len(good)})
    f = length.factor
    text = (f"H_measured/(cs/Omega) = {ratio:.3g} over the mass ({len(good)} radial bins, "
            f"{lo_b['ratio']:.3g} at r = {lo_b['r'] * f:.3g} .. {hi_b['ratio']:.3g} at r = {hi_b['r'] * f:.3g} "
            f"{length.name}), d ln ratio/d ln r = {slope:.3g}; Omega from {what} about {D.label}"
            + (f"; {numbers['n_floor_bins']} bin(s) mostly at the cs floor left out" if numbers["n_floor_bins"]
               else ""))
    bad_fail, bad_warn = [], []
    if ratio > FAIL_RATIO or ratio < 1 / FAIL_RATIO:
        bad_fail.append(_ratio_words(ratio))
    elif ratio > WARN_RATIO or ratio < 1 / WARN_RATIO:
        bad_warn.append(_ratio_words(ratio))
    if math.isfinite(slope) and abs(slope) > SLOPE_FAIL:
        bad_fail.append(_slope_words(slope))
    elif math.isfinite(slope) and abs(slope) > SLOPE_WARN:
        bad_warn.append(_slope_words(slope))
    sg = m_disc / mc > SELF_GRAVITY
    if sg and bad_fail:
        bad_warn, bad_fail = bad_fail + bad_warn, []
        text += (f"; the disc holds {m_disc / mc:.2g} of the central mass: self-gravity thins it, so this only "
                 f"warns")
    if bad_fail:
        return Check(name, FAIL, "; ".join(bad_fail + bad_warn) + f": check {suspects} ({text})", numbers)
    if bad_warn:
        return Check(name, WARN, "; ".join(bad_warn) + f": check {suspects} ({text})", numbers)
    return Check(name, PASS, text, numbers)


def _ratio_words(ratio: float) -> str:
    if ratio < 1:
        return (f"the disc is {1 / ratio:.3g}x thinner than cs/Omega: the EOS's cs is {1 / ratio:.3g}x (T "
                f"{1 / ratio ** 2:.3g}x) what holds this disc up")
    return (f"the disc is {ratio:.3g}x thicker than cs/Omega: the EOS's cs is {1 / ratio:.3g}x (T "
            f"{1 / ratio ** 2:.3g}x) what holds this disc up")


def _slope_words(slope: float) -> str:
    return (f"H_measured/(cs/Omega) changes with radius as r^{slope:.2g}: the EOS's cs(R) falls "
            f"{'faster' if slope > 0 else 'slower'} than the disc's structure (a wrong qfacdisc by about "
            f"{abs(slope):.2g})")
