"""Code units <-> cgs, derived exactly as Phantom's ``units.f90: set_units`` derives them.

Powers are written as products because gfortran evaluates ``x**3`` with integer exponent as
repeated multiplication; ``pow`` can differ in the last bit.
"""
from __future__ import annotations

from dataclasses import dataclass

from . import constants


@dataclass(frozen=True)
class Units:
    """udist [cm], umass [g], utime [s] from the dump header, and the derived factors."""

    udist: float = 1.0
    umass: float = 1.0
    utime: float = 1.0

    @property
    def unit_velocity(self) -> float:
        """udist/utime [cm/s]."""
        return self.udist / self.utime

    @property
    def unit_density(self) -> float:
        """umass/udist^3 [g/cm^3]."""
        return self.umass / (self.udist * self.udist * self.udist)

    @property
    def unit_pressure(self) -> float:
        """umass/(udist utime^2) [dyn/cm^2]."""
        return self.umass / (self.udist * (self.utime * self.utime))

    @property
    def unit_ergg(self) -> float:
        """unit_velocity^2 [erg/g]."""
        v = self.unit_velocity
        return v * v

    @property
    def temperature_coef(self) -> float:
        """unit_velocity^2/Rg: T = temperature_coef * mu * P/rho (eos.f90: init_eos)."""
        v = self.unit_velocity
        return v * v / constants.Rg

    @classmethod
    def from_header(cls, header: dict) -> "Units":
        return cls(float(header.get("udist", 1.0)), float(header.get("umass", 1.0)),
                   float(header.get("utime", 1.0)))

    @classmethod
    def from_mapping(cls, m) -> "Units":
        """From a dict {udist, umass, utime} (cgs) or a Units; None gives code = cgs."""
        if m is None:
            return cls()
        if isinstance(m, Units):
            return m
        return cls(float(m["udist"]), float(m["umass"]), float(m["utime"]))

    @classmethod
    def from_dist_mass_G1(cls, udist: float, umass: float) -> "Units":
        """Phantom's ``set_units(dist, mass, G=1)``: utime = sqrt(udist^3/(G umass))."""
        import math
        utime = math.sqrt((udist * udist * udist) / (constants.gg * umass))
        return cls(udist, umass, utime)

    # factors to cgs for the quantities we write; 'K' and dimensionless are 1
    def cgs_factor(self, dimension: str) -> float:
        return {
            "density": self.unit_density,
            "pressure": self.unit_pressure,
            "velocity": self.unit_velocity,
            "specific_energy": self.unit_ergg,
            "length": self.udist,
            "mass": self.umass,
            "time": self.utime,
            "temperature": 1.0,
            "dimensionless": 1.0,
        }[dimension]


CGS_UNIT_NAMES = {
    "density": "g/cm^3",
    "pressure": "dyn/cm^2",
    "velocity": "cm/s",
    "specific_energy": "erg/g",
    "length": "cm",
    "mass": "g",
    "time": "s",
    "temperature": "K",
    "dimensionless": "",
}
