"""Dump-level derived quantities: ``mach``, ``h_over_r``, ``toomre_q``.

They need more than one particle's state: velocities, and (for the disc numbers) the disc's rotation and surface
density measured from the particles in annuli about a centre, as Phantom's analysis_disc_stresses and plonk's
profiles measure them.  So they are made from a dump (recompute, plot), never from compute()'s arrays alone.

* A pre-pass over the dump's kept gas particles (chunk by chunk: memory bounded by the chunk) accumulates, about
  the centre (the EOS's own, :func:`phantomeos_cli.analysis.geometry.eos_centre`) and relative to the gas's
  centre-of-mass velocity, per logarithmic annulus in cylindrical R (:func:`n_annuli` of them, between the
  smallest and largest R): mass, mass x R, mass x v_phi.  Annulus values: R_a the mass-weighted mean R,
  Omega_a = <v_phi>_a/R_a, Sigma_a = M_a/(pi (R_out^2 - R_in^2)), kappa_a^2 = (2 Omega/R) d(R^2 Omega)/dR
  (numpy.gradient over the annuli's R_a); annuli with fewer than ``MIN_PER_ANNULUS`` particles give NaN.
* Per particle (the kernel :func:`per_particle`), from its own cs and its annulus: ``h_over_r`` = cs/(Omega R) with
  the particle's R, ``toomre_q`` = cs kappa/(pi G Sigma), G in code units (1 for Phantom's units);
  ``mach`` = |v - v_ref|/cs with v_ref the local circular velocity Omega_a R phi-hat (plus the centre-of-mass
  velocity) for a disc, else the gas's centre-of-mass velocity.  A disc: the EOS's geometry is 'disc', or the gas
  is flat about the centre (rms |z| < 0.3 rms R).  Which v_ref was used is said in the result's warnings and the
  output's attributes.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ...constants import gg
from ..backend import kernel
from .kinematic_names import KINEMATIC, VELOCITY_COLUMNS

MAX_ANNULI = 64
MIN_PER_ANNULUS = 8


def n_annuli(n_gas: int) -> int:
    """Annuli for ``n_gas`` particles: sqrt(n)/2, between 8 and MAX_ANNULI (about 90 particles each for 2000)."""
    return int(min(MAX_ANNULI, max(8, int(math.sqrt(max(n_gas, 0)) / 2))))
FLAT_RATIO = 0.3


@dataclass
class Context:
    """What the pre-pass measured (code units)."""

    centre: tuple
    centre_label: str
    vcom: tuple
    disc: bool
    lnr0: float
    dlnr: float
    omega: np.ndarray  # per annulus
    kappa: np.ndarray
    sigma: np.ndarray
    G: float

    @property
    def v_ref_text(self) -> str:
        what = (f"the local circular velocity Omega(R) R about {self.centre_label} (annuli of the gas)" if self.disc
                else "the gas's centre-of-mass velocity")
        return f"mach = |v - v_ref|/cs, v_ref = {what}"


@kernel
def _moments(x, y, z, vx, vy, vz, m, cx, cy, cz, out):
    """out += [sum m, sum m v (3), sum m z^2, sum m R^2, min R, max R, count] about (cx, cy, cz)."""
    for i in range(x.shape[0]):
        dx = x[i] - cx
        dy = y[i] - cy
        dz = z[i] - cz
        mi = m[i]
        if not (math.isfinite(dx) and math.isfinite(dy) and math.isfinite(dz) and math.isfinite(vx[i])
                and math.isfinite(vy[i]) and math.isfinite(vz[i])):
            continue
        r2 = dx * dx + dy * dy
        out[0] += mi
        out[1] += mi * vx[i]
        out[2] += mi * vy[i]
        out[3] += mi * vz[i]
        out[4] += mi * dz * dz
        out[5] += mi * r2
        r = math.sqrt(r2)
        out[8] += 1.0
        if r > 0.0:
            out[6] = min(out[6], r)
            out[7] = max(out[7], r)


@kernel
def _annuli(x, y, vx, vy, m, cx, cy, cvx, cvy, lnr0, dlnr, nb, mass, mr, mvphi, count):
    for i in range(x.shape[0]):
        dx = x[i] - cx
        dy = y[i] - cy
        r = math.sqrt(dx * dx + dy * dy)
        if not (r > 0.0 and math.isfinite(r) and math.isfinite(vx[i]) and math.isfinite(vy[i])):
            continue
        b = int((math.log(r) - lnr0) / dlnr)
        b = min(max(b, 0), nb - 1)
        vphi = (dx * (vy[i] - cvy) - dy * (vx[i] - cvx)) / r
        mass[b] += m[i]
        mr[b] += m[i] * r
        mvphi[b] += m[i] * vphi
        count[b] += 1


@kernel
def per_particle(x, y, z, vx, vy, vz, cs, cx, cy, cvx, cvy, cvz, disc, lnr0, dlnr, omega, kappa, sigma, G,
                 want_mach, want_hr, want_q, mach, hr, q):
    nb = omega.shape[0]
    for i in range(x.shape[0]):
        dx = x[i] - cx
        dy = y[i] - cy
        r = math.sqrt(dx * dx + dy * dy)
        om = math.nan
        ka = math.nan
        sg = math.nan
        if r > 0.0 and math.isfinite(r):
            b = int((math.log(r) - lnr0) / dlnr)
            b = min(max(b, 0), nb - 1)
            om = omega[b]
            ka = kappa[b]
            sg = sigma[b]
        c = cs[i]
        if want_mach:
            ux = vx[i] - cvx
            uy = vy[i] - cvy
            uz = vz[i] - cvz
            if disc:
                if r > 0.0:
                    ux = ux + om * dy  # v_circ = Omega R phi-hat = Omega (-dy, dx)
                    uy = uy - om * dx
                else:
                    ux = math.nan
            mach[i] = math.sqrt(ux * ux + uy * uy + uz * uz) / c
        if want_hr:
            hr[i] = c / (om * r)
        if want_q:
            q[i] = c * ka / (math.pi * G * sg)


def prepare(plan: Any, chunk: int) -> Context:
    """The pre-pass over ``plan``'s kept gas rows (positions, velocities, masses)."""
    from ...analysis.geometry import eos_centre

    dump = plan.dump
    cen = eos_centre(plan.model, plan.params, dump.sink_array() if dump.nsink else None)
    cx, cy, cz = (float(v) for v in cen.position)
    mot = dump.massoftype()
    cols = list(dict.fromkeys(plan.selection_columns + ["x", "y", "z", *VELOCITY_COLUMNS]))

    def rows_of(c):
        keep = plan.kept_rows(c)
        rows = np.flatnonzero(keep)
        it = c.columns.get("itype")
        m = mot[np.asarray(it, dtype=np.int64)[rows] - 1] if it is not None else np.full(rows.size, mot[0])
        get = {k: np.ascontiguousarray(np.asarray(c.columns[k], dtype=np.float64)[rows])
               for k in ("x", "y", "z", *VELOCITY_COLUMNS)}
        return get, np.ascontiguousarray(m, dtype=np.float64)

    acc = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, math.inf, 0.0, 0.0])
    for c in dump.chunks(cols, chunk):
        g, m = rows_of(c)
        _moments(g["x"], g["y"], g["z"], g["vx"], g["vy"], g["vz"], m, cx, cy, cz, acc)
    mtot = acc[0]
    vcom = tuple(float(v) for v in (acc[1:4] / mtot)) if mtot > 0 else (0.0, 0.0, 0.0)
    flat = mtot > 0 and acc[5] > 0 and math.sqrt(acc[4] / mtot) < FLAT_RATIO * math.sqrt(acc[5] / mtot)
    disc = plan.model.geometry == "disc" or bool(flat)
    rmin, rmax = acc[6], acc[7]
    if not (rmax > rmin > 0):
        rmin, rmax = 1.0, math.e
    nb = n_annuli(int(acc[8]))
    lnr0 = math.log(rmin)
    dlnr = (math.log(rmax) - lnr0) / nb * (1.0 + 1e-12)
    mass, mr, mv = (np.zeros(nb) for _ in range(3))
    count = np.zeros(nb, dtype=np.int64)
    for c in dump.chunks(cols, chunk):
        g, m = rows_of(c)
        _annuli(g["x"], g["y"], g["vx"], g["vy"], m, cx, cy, vcom[0], vcom[1], lnr0, dlnr, nb, mass, mr, mv, count)
    ok = count >= MIN_PER_ANNULUS
    with np.errstate(all="ignore"):
        R = np.where(ok, mr / mass, np.nan)
        omega = np.where(ok, mv / mass / R, np.nan)
        edges = np.exp(lnr0 + dlnr * np.arange(nb + 1))
        sigma = np.where(ok, mass / (np.pi * (edges[1:] ** 2 - edges[:-1] ** 2)), np.nan)
        kappa = np.full(nb, np.nan)
        good = np.flatnonzero(ok & np.isfinite(omega))
        if good.size >= 3:
            L = R[good] ** 2 * omega[good]
            k2 = 2.0 * omega[good] / R[good] * np.gradient(L, R[good])
            kappa[good] = np.sqrt(np.where(k2 >= 0, k2, np.nan))
    u = dump.units
    G = gg * u.umass * (u.utime * u.utime) / (u.udist * u.udist * u.udist)
    return Context(centre=(cx, cy, cz), centre_label=cen.label, vcom=vcom, disc=disc, lnr0=lnr0, dlnr=dlnr,
                   omega=omega, kappa=kappa, sigma=sigma, G=G)


def evaluate(names: tuple, ctx: Context, xyz: np.ndarray, v: np.ndarray, cs: np.ndarray) -> dict:
    """{name: array} of the kinematic ``names`` for particles at ``xyz`` with velocities ``v`` (N, 3)."""
    n = cs.shape[0]
    out = {k: np.full(n, np.nan) for k in KINEMATIC}
    col = [np.ascontiguousarray(a[:, k], dtype=np.float64) for a in (xyz, v) for k in range(3)]
    per_particle(*col, np.ascontiguousarray(cs, dtype=np.float64), ctx.centre[0], ctx.centre[1], *ctx.vcom,
                 ctx.disc, ctx.lnr0, ctx.dlnr, ctx.omega, ctx.kappa, ctx.sigma, ctx.G, "mach" in names,
                 "h_over_r" in names, "toomre_q" in names, out["mach"], out["h_over_r"], out["toomre_q"])
    return {k: out[k] for k in names}
