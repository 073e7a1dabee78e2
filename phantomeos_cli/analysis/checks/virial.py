"""``virial``: a self-gravitating body's balance, 2 E_kin + W + 3 sum(m P / rho) = 0 in equilibrium.

A star in hydrostatic equilibrium satisfies the virial theorem; its pressure comes from the EOS, its
W from the particles.  So alpha = (2 E_kin + 3 Pi) / |W| is 1 for a relaxed body and moves with a
wrong gamma or EOS (P = (gamma - 1) rho u: gamma 5/3 -> 1.4 gives alpha 0.6).  A binary of stars
is a system in (time-averaged) virial equilibrium too, its orbit in E_kin: the check is global.

* W = the sum of Phantom's ``poten`` column (poten_i = m_i phi_i / 2: Phantom's own self-gravity, with
  its softening) where the dump stores it; otherwise (a self-gravitating body whose dump has no poten,
  e.g. the sample star) W of the spherical mass distribution about the origin, -G sum_k m_k (M(<r_k) +
  m_k/2) / r_k over :data:`FINE_BINS` shells, used only when the gas's centre of mass is within
  :data:`CENTRED` of its mass-weighted radius from the origin (measured against poten: 0.4 % to 0.8 % on
  the shared stars, 2 % on the unrelaxed Tillotson body);
* E_kin relative to the gas's centre-of-mass velocity (0 where the dump holds no velocities, said
  so); Pi = sum m P / rho (gas density).
* Equilibrium is expected only for an isolated gas body whose energy equation is evolved (the
  dump holds u) and whose EOS yields a temperature: not in a box (the ambient medium's pressure
  adds a surface term), not with sinks or an external potential (the gas is not alone), not for
  isothermal or barotropic collapse setups, nor for solids (Tillotson).  Elsewhere alpha is
  reported and only a strongly unbound state (alpha > :data:`UNBOUND`) warns.

Held: eight running sums, and for the shell estimate 2 x 800 shell sums.
"""
from __future__ import annotations

import numpy as np

from .report import FAIL, NA, PASS, WARN, Check

#: |alpha - 1| within PASS_TOL passes, beyond FAIL_TOL fails (equilibrium expected); between: a warning
PASS_TOL = 0.05
FAIL_TOL = 0.15
#: where equilibrium is not expected: a warning when the gas holds this many times its binding energy
UNBOUND = 3.0
COLUMNS = ("vx", "vy", "vz", "poten")
VELOCITIES = ("vx", "vy", "vz")
FINE_BINS = 800
LOG_R_RANGE = (-8.0, 8.0)
#: the shell estimate of W is used when |centre of mass| < CENTRED x the mass-weighted radius
CENTRED = 0.02


class VirialAccumulator:
    """``mode``: 'poten' (W from the column) or 'shells' (W from the spherical mass distribution)."""

    def __init__(self, mode: str, gcode: float = 1.0, velocities: bool = True):
        self.mode, self.gcode, self.velocities = mode, float(gcode), velocities
        self.s = np.zeros(8)  # sum poten, m vx, m vy, m vz, m v^2, m, m P/rho, n
        self.shell = np.zeros((2, FINE_BINS))  # sum m, sum m r per shell about the origin
        self.first = np.zeros(4)  # sum m x, m y, m z, m r

    def columns(self) -> tuple:
        return (VELOCITIES if self.velocities else ()) + (("poten",) if self.mode == "poten" else ())

    def update(self, cols, xyz, mass, density, pressure) -> None:
        p = np.asarray(pressure, dtype=float)
        rho = np.asarray(density, dtype=float)
        m = np.broadcast_to(np.asarray(mass, dtype=float), p.shape)
        v = (np.column_stack([np.asarray(cols[k], dtype=float) for k in VELOCITIES]) if self.velocities
             else np.zeros((p.shape[0], 3)))
        pot = np.asarray(cols["poten"], dtype=float) if self.mode == "poten" else np.zeros(p.shape)
        ok = np.isfinite(pot) & np.isfinite(v).all(axis=1) & np.isfinite(p) & (rho > 0)
        if self.mode == "shells":
            ok &= np.isfinite(xyz).all(axis=1)
            r = np.sqrt((xyz[ok] ** 2).sum(axis=1))
            lo, hi = LOG_R_RANGE
            with np.errstate(divide="ignore"):
                k = np.clip(np.floor((np.log10(r) - lo) / (hi - lo) * FINE_BINS), 0, FINE_BINS - 1).astype(np.int64)
            self.shell[0] += np.bincount(k, weights=m[ok], minlength=FINE_BINS)
            self.shell[1] += np.bincount(k, weights=m[ok] * r, minlength=FINE_BINS)
            self.first += [*(m[ok, None] * xyz[ok]).sum(axis=0), (m[ok] * r).sum()]
        mv = m[ok, None] * v[ok]
        self.s += [pot[ok].sum(), *mv.sum(axis=0), (mv * v[ok]).sum(), m[ok].sum(),
                   (m[ok] * p[ok] / rho[ok]).sum(), int(np.count_nonzero(ok))]

    def shell_w(self) -> tuple[float, float]:
        """(W of the spherical shells, |centre of mass| / mass-weighted radius)."""
        mk, mr = self.shell
        nz = mk > 0
        inner = np.cumsum(mk) - mk
        w = -self.gcode * float((mk[nz] * (inner[nz] + 0.5 * mk[nz]) / (mr[nz] / mk[nz])).sum())
        mt = self.s[5]
        off = float(np.linalg.norm(self.first[:3] / mt) / (self.first[3] / mt)) if mt > 0 else np.inf
        return w, off

    def terms(self) -> dict:
        w, px, py, pz, mv2, m, pi, n = self.s
        off = None
        if self.mode == "shells":
            w, off = self.shell_w()
        ekin = 0.5 * (mv2 - (px * px + py * py + pz * pz) / m) if m > 0 else np.nan
        alpha = (2 * ekin + 3 * pi) / abs(w) if w != 0 else np.nan
        return {"W": w, "W_from": "poten" if self.mode == "poten" else "spherical shells about the origin",
                "com_offset_over_radius": off, "velocities": self.velocities,
                "E_kin": ekin, "Pi": pi, "alpha": alpha, "two_ekin_over_W": 2 * ekin / abs(w) if w else None,
                "three_pi_over_W": 3 * pi / abs(w) if w else None, "n": int(n)}


def not_expected(pl, sinks, infile) -> str | None:
    """Why equilibrium is not expected (words), or None."""
    hdr = pl.dump.header
    if sinks.shape[0]:
        return f"{sinks.shape[0]} sink(s): the gas is not an isolated body"
    iext = str(infile.get("iexternalforce", "0")).strip()
    if iext not in ("0", ""):
        return f"an external potential (iexternalforce = {iext})"
    if any(k in hdr for k in ("xmin", "xmax")):
        return "the gas fills a box (an ambient medium or periodic boundaries add a surface-pressure term)"
    if "temperature" not in pl.model.yields:
        return f"ieos {pl.model.ieos} ({pl.model.name}) describes no gas (a solid body's setup is rarely relaxed)"
    if pl.u_mode != "column":
        return "the energy equation is not evolved (isothermal or barotropic: a collapse setup, not a star)"
    return None


def virial_check(acc, pl, sinks, infile, suspects: str) -> Check:
    name = "virial"
    V = acc.virial
    if V is None:
        why = not_expected(pl, sinks, infile)
        return Check(name, NA, "the dump stores no 'poten' column" + (f" and {why}" if why else "")
                     + ": no self-gravitating body to test", {})
    t = V.terms()
    if V.mode == "shells" and not (t["com_offset_over_radius"] < CENTRED):
        return Check(name, NA, f"no 'poten' column and the gas is not centred on the origin (centre of mass "
                     f"{t['com_offset_over_radius']:.2g} mean radii off): W cannot be estimated", t)
    if not (t["W"] < 0):
        return Check(name, NA, "no gravitational binding in 'poten' (W >= 0)", t)
    why = not_expected(pl, sinks, infile)
    a = t["alpha"]
    t.update({"pass_tol": PASS_TOL, "fail_tol": FAIL_TOL, "unbound": UNBOUND, "equilibrium_expected": why is None,
              "why_not_expected": why})
    text = (f"(2 E_kin + 3 sum m P/rho)/|W| = {a:.4g} (2 E_kin/|W| = {t['two_ekin_over_W']:.3g}, "
            f"3 sum m P/rho/|W| = {t['three_pi_over_W']:.4g}; W from {t['W_from']}"
            + ("" if V.velocities else "; no velocities in the dump: E_kin taken as 0") + ")")
    if why is not None:
        if a > UNBOUND:
            return Check(name, WARN, f"the gas holds {a:.3g}x its binding energy: it would disperse, not only "
                         f"{'collapse' if a < 1 else 'evolve'}; equilibrium is not expected ({why}), but pressure "
                         f"this high is suspect: check {suspects} ({text})", t)
        return Check(name, PASS, f"{text}; equilibrium not expected ({why}): not judged beyond alpha > {UNBOUND:g}",
                     t)
    dev = a - 1.0
    if abs(dev) > PASS_TOL:
        way = "too little" if dev < 0 else "too much"
        status = FAIL if abs(dev) > FAIL_TOL else WARN
        return Check(name, status, f"the EOS's pressure gives {way} support for a body in equilibrium "
                     f"({text}, expected 1 within {PASS_TOL:g}): check {suspects}", t)
    return Check(name, PASS, f"{text}: in virial equilibrium within {PASS_TOL:g}", t)
