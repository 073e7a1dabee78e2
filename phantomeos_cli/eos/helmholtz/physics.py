"""Constants and composition of the Helmholtz EOS (ieos 15), shared by :mod:`.model` and :mod:`.kernels`.

The physics at given (rho, T) -- Phantom's ``eos_helmholtz_compute_pres_sound`` (Timmes & Swesty
2000): Planck radiation, an ideal gas of ions of mean mass abar (Sackur-Tetrode entropy),
electrons/positrons from the table entered at ``din = ye*rho``, and the uniform-background Coulomb
correction of Yakovlev & Shalybkov (1989), dropped when the total pressure, energy or entropy would
come out <= 0 -- is evaluated in the numba kernel (:mod:`.kernels`), cgs, in Phantom's order of
operations.  The constants below are its parameter statements.

Composition: Phantom's fixed list of 15 species (H ... Zn, A = 1, 4, 12, 16, ..., 60, Z = A/2
except H); only H, He, C, O, Ne and Mg can be set (.in options xh, xhe, xc, xo, xne, xmg).
"""
from __future__ import annotations

from collections.abc import Iterable, Sequence

from ... import constants as K

#: physcon's electron charge [esu] (not in constants.py; kept local to this family)
QE = 4.8032068e-10

AION = (1.0, 4.0, 12.0, 16.0, 20.0, 24.0, 28.0, 32.0, 36.0, 40.0, 44.0, 48.0, 52.0, 56.0, 60.0)
ZION = (1.0, 2.0, 6.0, 8.0, 10.0, 12.0, 14.0, 16.0, 18.0, 20.0, 22.0, 24.0, 26.0, 28.0, 30.0)
#: the settable species, in Phantom's order, as (.in option, species index)
SPECIES_OPTIONS = ("xh", "xhe", "xc", "xo", "xne", "xmg")

# parameter-statement constants, each operation rounded as gfortran folds them
SIONCON = (2.0 * K.pi * K.atomic_mass_unit * K.kboltz) / (K.planckh * K.planckh)
FORTH = 4.0 / 3.0
KERGAVO = K.kboltz * K.avogadro
ASOL = K.steboltz * 4.0 / K.c
ASOLI3 = ASOL / 3.0
LIGHT2 = K.c * K.c
THIRD = 1.0 / 3.0
ESQU = QE * QE
A1, B1, C1, D1, E1 = -0.898004, 0.96786, 0.220703, -0.86097, 2.5269
A2, B2, C2 = 0.29561, 1.9885, 0.288675


def mass_fraction_sum(xmass: Iterable[float]) -> float:
    s = 0.0
    for x in xmass:  # gfortran's sum(): sequential
        s = s + x
    return s


def abar_zbar(xmass: Sequence[float]) -> tuple[float, float]:
    """abar = 1/sum(X_i/A_i), zbar = abar*sum(X_i Z_i/A_i) over the 15 species (sequential sums)."""
    xm = list(xmass) + [0.0] * (len(AION) - len(xmass))
    s1 = 0.0
    s2 = 0.0
    for x, a, z in zip(xm, AION, ZION):
        s1 = s1 + x / a
        s2 = s2 + x * z / a
    abar = 1.0 / s1
    zbar = abar * s2
    return abar, zbar
