"""``virial``: a self-gravitating body's balance, 2 E_kin + W + 3 sum(m P / rho) = 0 in equilibrium.

A star in hydrostatic equilibrium satisfies the virial theorem; its pressure comes from the EOS, its
W from the particles.  So alpha = (2 E_kin + 3 Pi) / |W| is 1 for a relaxed body and moves with a
wrong gamma or EOS (P = (gamma - 1) rho u: gamma 5/3 -> 1.4 gives alpha 0.6).  A binary of stars
is a system in (time-averaged) virial equilibrium too, its orbit in E_kin: the check is global.

* W = sum of Phantom's ``poten`` column (poten_i = m_i phi_i / 2: Phantom's own self-gravity, with
  its softening), so the check applies only to dumps of self-gravitating runs, which store it;
* E_kin relative to the gas's centre-of-mass velocity; Pi = sum m P / rho (gas density).
* Equilibrium is expected only for an isolated gas body whose energy equation is evolved (the
  dump holds u) and whose EOS yields a temperature: not in a box (the ambient medium's pressure
  adds a surface term), not with sinks or an external potential (the gas is not alone), not for
  isothermal or barotropic collapse setups, nor for solids (Tillotson).  Elsewhere alpha is
  reported and only a strongly unbound state (alpha > :data:`UNBOUND`) warns.

Held: eight running sums.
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


class VirialAccumulator:
    def __init__(self):
        self.s = np.zeros(8)  # sum poten, m vx, m vy, m vz, m v^2, m, m P/rho, n

    def update(self, cols, mass, density, pressure) -> None:
        v = np.column_stack([np.asarray(cols[k], dtype=float) for k in COLUMNS[:3]])
        pot = np.asarray(cols["poten"], dtype=float)
        m = np.broadcast_to(np.asarray(mass, dtype=float), pot.shape)
        p = np.asarray(pressure, dtype=float)
        rho = np.asarray(density, dtype=float)
        ok = np.isfinite(pot) & np.isfinite(v).all(axis=1) & np.isfinite(p) & (rho > 0)
        mv = m[ok, None] * v[ok]
        self.s += [pot[ok].sum(), *mv.sum(axis=0), (mv * v[ok]).sum(), m[ok].sum(),
                   (m[ok] * p[ok] / rho[ok]).sum(), int(np.count_nonzero(ok))]

    def terms(self) -> dict:
        w, px, py, pz, mv2, m, pi, n = self.s
        ekin = 0.5 * (mv2 - (px * px + py * py + pz * pz) / m) if m > 0 else np.nan
        alpha = (2 * ekin + 3 * pi) / abs(w) if w != 0 else np.nan
        return {"W": w, "E_kin": ekin, "Pi": pi, "alpha": alpha, "two_ekin_over_W": 2 * ekin / abs(w) if w else None,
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
        return Check(name, NA, "the dump stores no 'poten' column (no self-gravity, or not written)", {})
    t = V.terms()
    if not (t["W"] < 0):
        return Check(name, NA, "no gravitational binding in 'poten' (W >= 0)", t)
    why = not_expected(pl, sinks, infile)
    a = t["alpha"]
    t.update({"pass_tol": PASS_TOL, "fail_tol": FAIL_TOL, "unbound": UNBOUND, "equilibrium_expected": why is None,
              "why_not_expected": why})
    text = (f"(2 E_kin + 3 sum m P/rho)/|W| = {a:.4g} (2 E_kin/|W| = {t['two_ekin_over_W']:.3g}, "
            f"3 sum m P/rho/|W| = {t['three_pi_over_W']:.4g})")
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
