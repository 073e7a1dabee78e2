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
  intrinsic; we follow the numbers (the kernel's ``floor if floor > cs2 else cs2``);
* Phantom's read_headeropts_eos refuses qfacdisc <= 0 or qfacdisc2 = 0 in a dump header; the EOS itself
  evaluates any value, and so do we.

One compiled pass (:func:`_stratified`) does everything per particle: rho from h when the state carries h
(``from_h``; rho only scales P here), cs^2 in Phantom's operation order, the floor, P, cs, T and a status
code; mu may be per particle.  pow, cos and tanh are the C library's, as gfortran's code calls them
(numpy's vectorised power and tanh, which the numpy code before this kernel used, differ from libm in the
last bit for a few percent of arguments on AVX-512 machines; tanh for about half of them).  The numpy
statement of the same formulas is the test oracle ``tests/oracles/closed_forms.py``; the tests hold the
two bit for bit equal.
"""
from __future__ import annotations

import math

import numpy as np

from ..params import Params
from .backend import kernel
from .common import (
    BLOCK,
    CS_MIN,
    MU,
    POLYK,
    POLYK2,
    QFACDISC,
    QFACDISC2,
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


ST_ON_AXIS = 1


@kernel(inline=True)
def _loop(from_h, istrat, ms, d, x, y, z, prm, floor, mu, tcoef, o):
    """Blocks of particles in phases, so that the transcendental calls run in tight loops of their own and
    the rest vectorises; get_eos_stratified's operations in Phantom's order (x**4 as (x*x)*(x*x), as
    gfortran evaluates it; mq = -qfacdisc, mq2 = -qfacdisc2, hb = beta_z/2):
    (1) R^2 = x^2 + y^2; (2) cs2mid = polyk R2**mq, cs2atm = polyk2 R2**mq2, zq = z0 R2**hb;
    istrat = 1: (3) c = cos(pi/2 z/zq) where z < zq (elsewhere cs^2 = cs2atm and c is not used), (4) cs^2;
    other istrat: (3) tanh((|z| - alpha_z zq)/zq), (4) the base of the 1/4 power, (5) its power;
    then the floor (case(7)'s max: cs_min^2 if it is > cs^2, so NaN stays NaN), P, cs, T, status.
    ``o`` ends with the block's scratch arrays (BLOCK elements each), made by the caller: an allocation
    inside a kernel makes loading it from numba's cache import numba's array module."""
    dens, pres, cs, temp, status, r2b, midb, atmb, zqb, wb = o
    polyk, polyk2, mq, mq2, hb, alpha_z, z0 = prm
    nflag = 0
    nbad_type = 0
    nunclean = 0
    mu0 = first(mu)  # see common.first
    n = pres.shape[0]
    for blk in range((n + BLOCK - 1) // BLOCK):
        b0 = blk * BLOCK
        m = min(BLOCK, n - b0)
        nbad_type += density_block(from_h, d, dens, b0, m)
        for j in range(m):
            xi = x[b0 + j]
            yi = y[b0 + j]
            r2b[j] = xi * xi + yi * yi
        for j in range(m):
            midb[j] = polyk * r2b[j] ** mq
        for j in range(m):
            atmb[j] = polyk2 * r2b[j] ** mq2
        for j in range(m):
            zqb[j] = z0 * r2b[j] ** hb
        if istrat == 1:
            for j in range(m):
                zi = z[b0 + j]
                zq = zqb[j]
                wb[j] = np.cos((_PI / 2.0) * (zi / zq)) if zi < zq else 0.0
            for j in range(m):
                c = wb[j]
                atm = atmb[j]
                wb[j] = atm + (midb[j] - atm) * (c * c) if z[b0 + j] < zqb[j] else atm
        else:
            for j in range(m):
                zq = zqb[j]
                wb[j] = np.tanh((abs(z[b0 + j]) - alpha_z * zq) / zq)
            for j in range(m):
                m2 = midb[j] * midb[j]
                a2 = atmb[j] * atmb[j]
                switch = 0.5 * (1.0 + wb[j])
                wb[j] = m2 * m2 + switch * (a2 * a2)
            for j in range(m):
                wb[j] = wb[j] ** 0.25
        for j in range(m):
            i = b0 + j
            r = density_of(i, from_h, d, dens)
            cs2 = wb[j]
            ponrho = floor if floor > cs2 else cs2  # case(7)'s max: NaN in cs2 stays NaN
            P = ponrho * r
            c = np.sqrt(ponrho)
            T = (tcoef * (mu0 if ms == 0 else mu[i * ms])) * ponrho
            pres[i] = P
            cs[i] = c
            temp[i] = T
            st = 1 if r2b[j] == 0.0 else 0
            if st != 0:  # status is zeroed (calloc: untouched pages cost nothing)
                status[i] = st
            nflag += st
            nunclean += unclean(r, st, P, c, T)
    return nflag, nbad_type, nunclean


@kernel
def _stratified(from_h, d, x, y, z, istrat, polyk, polyk2, qfacdisc, qfacdisc2, alpha_z, beta_z, z0, floor, mu, ms,
                tcoef, o):
    """Every particle in one pass (``d``: common.density_args' tuple; ``o``: density, P, cs, T, status);
    returns (particles on the z axis, particles of unknown type)."""
    prm = (polyk, polyk2, -qfacdisc, -qfacdisc2, 0.5 * beta_z, alpha_z, z0)
    if istrat == 1:
        if from_h:
            return _loop(True, 1, ms, d, x, y, z, prm, floor, mu, tcoef, o)
        return _loop(False, 1, ms, d, x, y, z, prm, floor, mu, tcoef, o)
    if from_h:
        return _loop(True, 0, ms, d, x, y, z, prm, floor, mu, tcoef, o)
    return _loop(False, 0, ms, d, x, y, z, prm, floor, mu, tcoef, o)


def stratified_cs2(x: np.ndarray, y: np.ndarray, z: np.ndarray, *, istrat: int, polyk: float, polyk2: float,
                   qfacdisc: float, qfacdisc2: float, alpha_z: float, beta_z: float,
                   z0: float) -> tuple[np.ndarray, np.ndarray]:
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


def prescribed_cs2(xyz: np.ndarray, sinks: np.ndarray | None, p: Params) -> np.ndarray:
    """The prescribed law as a function of position (cs^2 before the cs_min floor), for checks and plots."""
    xyz = np.asarray(xyz, dtype=float)
    return stratified_cs2(xyz[:, 0], xyz[:, 1], xyz[:, 2], istrat=p.istrat, polyk=p.polyk, polyk2=p.polyk2,
                          qfacdisc=p.qfacdisc, qfacdisc2=p.qfacdisc2, alpha_z=p.alpha_z, beta_z=p.beta_z,
                          z0=p.z0)[0]


@register(7, "vertically stratified locally isothermal disc", needs=("xyz",),
          yields=("pressure", "sound_speed", "temperature"),
          parameters=(POLYK, POLYK2, QFACDISC, QFACDISC2, ISTRAT, ALPHA_Z, BETA_Z, Z0, CS_MIN, MU),
          centre="origin", geometry="disc", floor="cs_min", phantom_routine="eos_stratified.f90: get_eos_stratified",
          from_h=True, temperature_range=(2.7, 1e10),
          cs2_law=prescribed_cs2, law_text=r"stratified $c_s^2(R, z)$, mid-plane $K\,R^{-2q}$")
def stratified(state: EOSState, p: Params) -> dict:
    """eos.f90 case(7): get_eos_stratified, then the cs_min floor."""
    n, from_h, d, dens = density_args(state)
    x, y, z = state.positions()
    mu, ms = per_particle(p.mu, n)
    f = {k: scalar(p, k, 7) for k in ("polyk", "polyk2", "qfacdisc", "qfacdisc2", "alpha_z", "beta_z", "z0", "cs_min")}
    pres, cs, temp = outputs(n, 3, state)
    status = np.zeros(n, dtype=np.uint8)
    nflag, nbad_type, nunclean = _stratified(from_h, d, x, y, z, 1 if int(p.istrat) == 1 else 0, f["polyk"],
                                             f["polyk2"], f["qfacdisc"], f["qfacdisc2"], f["alpha_z"], f["beta_z"],
                                             f["z0"], f["cs_min"] * f["cs_min"], mu, ms, state.units.temperature_coef,
                                             (dens, pres, cs, temp, status, *(np.empty(BLOCK) for _ in range(5))))
    check_types(nbad_type, state)
    out = {"pressure": pres, "sound_speed": cs, "temperature": temp,
           "flags": flags_from_status(status, nflag, {ST_ON_AXIS: FLAG_ON_AXIS}), "nothing_to_flag": nunclean == 0}
    if from_h:
        out["density"] = dens
    return out


# -- the prescribed law as a pure function of position (checks and plots compare the recomputed values
# with it and draw it): an independent numpy restatement of get_eos_stratified before the cs_min floor.
