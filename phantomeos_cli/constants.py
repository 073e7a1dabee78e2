"""Physical constants exactly as Phantom's ``src/main/physcon.f90`` defines them (cgs).

These are *not* CODATA values: radconst is 7.5646e-15 (CODATA 7.5657e-15), kboltz is
1.38066e-16.  Matching Phantom to round-off needs Phantom's numbers.
"""
from __future__ import annotations

pi = 3.1415926536  # Phantom's truncated pi (physcon), used where Phantom uses it
c = 2.997924e10  # speed of light [cm/s]
gg = 6.672041e-8  # gravitational constant [dyn cm^2 g^-2]
Rg = 8.31446261815324e7  # gas constant [erg/K/g]
mass_electron_cgs = 9.10938291e-28  # [g]
mass_proton_cgs = 1.67262158e-24  # [g]
atomic_mass_unit = 1.660538921e-24  # [g]
radconst = 7.5646e-15  # radiation constant [erg cm^-3 K^-4]
kboltz = 1.38066e-16  # Boltzmann constant [erg/K]
kb_on_mh = kboltz / mass_proton_cgs  # [erg/K/g]
eV = 1.60219e-12  # [erg]
planckh = 6.6260755e-27  # [erg s]
planckhbar = 1.05457266e-27  # [erg s]
steboltz = 5.67051e-5  # Stefan-Boltzmann [erg cm^-2 K^-4 s^-1]
avogadro = 6.0221408577e23
solarm = 1.9891e33  # [g]
solarr = 6.9595e10  # [cm]
earthm = 5.979e27  # [g]
earthr = 6.371315e8  # [cm]
au = 1.496e13  # [cm]
pc = 3.086e18  # [cm]
eVtoK = 1.1604519e4  # [K/eV]
