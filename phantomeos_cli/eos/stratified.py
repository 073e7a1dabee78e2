"""Vertically stratified locally isothermal disc: ieos 7 (Phantom's ``eos_stratified``).

The sound speed depends on cylindrical R = sqrt(x^2 + y^2) and on z.  Two temperature profiles,

    cs2mid = polyk  R^(-2 qfacdisc)     (mid-plane)
    cs2atm = polyk2 R^(-2 qfacdisc2)    (atmosphere)

are joined across a height zq = z0 R^beta_z:

* istrat = 1 (Dartois et al. 2003):  cs^2 = cs2atm + (cs2mid - cs2atm) cos^2(pi z / (2 zq)) for z < zq,
  else cs2atm;
* any other istrat (Phantom's ``case default``, the MAPS form of Law et al. 2021, eq. 6 modified):
  cs^2 = (cs2mid^4 + (1 + tanh((|z| - alpha_z zq)/zq))/2 cs2atm^4)^(1/4).

Then P/rho = max(cs^2, cs_min^2) with gfortran's ``max`` and cs = sqrt(P/rho), T = temperature_coef mu P/rho.

Phantom quirks kept on purpose:

* istrat = 1 tests ``z < zq`` with the *signed* z, so every particle below the mid-plane takes the cos^2
  form and cs^2 oscillates with z for z < 0 (the profile is not mirror-symmetric);
* on the z axis (R = 0) cs2mid = inf and zq = 0: Phantom gives inf, or NaN where 0/0 or cos(inf) appears
  (istrat = 0 at z = 0; istrat = 1 at z < 0).  These particles are flagged;
* the cs_min floor lets NaN through here: in the reference build (gfortran 12, -O3) case(7)'s
  ``max(ponrhoi, cs_min*cs_min)`` returns NaN for a NaN first argument even with cs_min > 0 (eos07 rows
  R = 0), unlike case(13) where ``max(nan, c)`` gave c.  The two are code-generation choices of the same
  intrinsic; we follow the numbers (``_max_nan_propagating``);
* Phantom's read_headeropts_eos refuses qfacdisc <= 0 or qfacdisc2 = 0 in a dump header; the EOS itself
  evaluates any value, and so do we.
"""
from __future__ import annotations

import math

import numpy as np

from .common import CS_MIN, MU, POLYK, POLYK2, QFACDISC, QFACDISC2, temperature_from_ponrho
from .registry import EOSState, ParamSpec, register

FLAG_ON_AXIS = "particle on the z axis (R = 0): Phantom gives inf or NaN (R^(-q) infinite, zq = 0)"

#: Phantom's module defaults (eos.f90); written to the header for ieos 7 only (write_headeropts_eos)
ISTRAT = ParamSpec("istrat", 0, "vertical prescription: 1 = Dartois et al. (2003) cos^2, else MAPS tanh (header)",
                   header_key="istrat", kind=int)
ALPHA_Z = ParamSpec("alpha_z", 3.01, "height of the MAPS transition in units of zq (header 'alpha_z')",
                    header_key="alpha_z")
BETA_Z = ParamSpec("beta_z", 0.42, "flaring index of zq = z0 R^beta_z (header 'beta_z')", header_key="beta_z")
Z0 = ParamSpec("z0", 1.0, "zq at R = 1 code unit (header 'z0')", header_key="z0",
               missing_header_note="Phantom's read_dump stops on such a dump for ieos 7 (read_headeropts_eos "
                                   "keeps the status of its last extract, z0)")

#: pi as Phantom's eos_stratified defines it, 4 atan(1)
_PI = 4.0 * math.atan(1.0)


def stratified_cs2(x, y, z, *, istrat, polyk, polyk2, qfacdisc, qfacdisc2, alpha_z, beta_z, z0):
    """cs^2 before the cs_min floor (get_eos_stratified), evaluated in Phantom's operation order."""
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        r2 = x * x + y * y
        cs2mid = polyk * np.power(r2, -qfacdisc)
        cs2atm = polyk2 * np.power(r2, -qfacdisc2)
        zq = z0 * np.power(r2, 0.5 * beta_z)
        if int(istrat) == 1:
            c = np.cos((_PI / 2.0) * (z / zq))
            cs2 = np.where(z < zq, cs2atm + (cs2mid - cs2atm) * (c * c), cs2atm)
        else:
            m2 = cs2mid * cs2mid  # x**4 is (x*x)*(x*x) in gfortran
            a2 = cs2atm * cs2atm
            switch = 0.5 * (1.0 + np.tanh((np.abs(z) - alpha_z * zq) / zq))
            cs2 = np.power(m2 * m2 + switch * (a2 * a2), 0.25)
    return cs2, r2


def _max_nan_propagating(a, b):
    """max(a, b) as case(7) of the reference build evaluates it: b if b > a, else a (so NaN in a stays)."""
    a = np.asarray(a, dtype=float)
    return np.where(b > a, b, a)


@register(7, "vertically stratified locally isothermal disc", needs=("xyz",),
          yields=("pressure", "sound_speed", "temperature"),
          parameters=(POLYK, POLYK2, QFACDISC, QFACDISC2, ISTRAT, ALPHA_Z, BETA_Z, Z0, CS_MIN, MU),
          centre="origin", geometry="disc", floor="cs_min", phantom_routine="eos_stratified.f90: get_eos_stratified",
          temperature_range=(2.7, 1e10))
def stratified(state: EOSState, p) -> dict:
    """eos.f90 case(7): get_eos_stratified, then the cs_min floor."""
    xyz = state.xyz
    cs2, r2 = stratified_cs2(xyz[:, 0], xyz[:, 1], xyz[:, 2], istrat=p.istrat, polyk=p.polyk, polyk2=p.polyk2,
                             qfacdisc=p.qfacdisc, qfacdisc2=p.qfacdisc2, alpha_z=p.alpha_z, beta_z=p.beta_z,
                             z0=p.z0)
    ponrho = _max_nan_propagating(cs2, p.cs_min * p.cs_min)
    out = {"ponrho": ponrho, "sound_speed": np.sqrt(ponrho),
           "flags": {FLAG_ON_AXIS: r2 == 0.0}}
    if "temperature" in state.quantities:
        out["temperature"] = temperature_from_ponrho(ponrho, p.mu, state.units)
    return out


def prescribed_cs2(xyz, sinks, p) -> np.ndarray:
    """The prescribed law as a function of position (cs^2 before the cs_min floor), for checks and plots."""
    xyz = np.asarray(xyz, dtype=float)
    return stratified_cs2(xyz[:, 0], xyz[:, 1], xyz[:, 2], istrat=p.istrat, polyk=p.polyk, polyk2=p.polyk2,
                          qfacdisc=p.qfacdisc, qfacdisc2=p.qfacdisc2, alpha_z=p.alpha_z, beta_z=p.beta_z,
                          z0=p.z0)[0]


stratified.prescribed_cs2 = prescribed_cs2
stratified.law_text = r"stratified $c_s^2(R, z)$, mid-plane $K\,R^{-2q}$"
