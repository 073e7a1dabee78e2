"""Code units <-> cgs, derived exactly as Phantom's ``units.f90: set_units`` derives them.

Powers are written as products because gfortran evaluates ``x**3`` with integer exponent as
repeated multiplication; ``pow`` can differ in the last bit.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from . import constants
from .errors import ParameterError

#: the header keys that define code units
UNIT_KEYS = ("udist", "umass", "utime")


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
    def from_header(cls, header: dict) -> Units:
        return cls(float(header.get("udist", 1.0)), float(header.get("umass", 1.0)),
                   float(header.get("utime", 1.0)))

    @classmethod
    def from_mapping(cls, m: Mapping[str, Any] | Units | None) -> Units:
        """From a mapping {udist, umass, utime} (cm, g, s) or a Units; None gives code = cgs.
        A one-line :class:`~phantomeos_cli.errors.ParameterError` for anything else: missing or
        extra keys, values that are not positive finite numbers."""
        if m is None:
            return cls()
        if isinstance(m, Units):
            return m
        example = "units={'udist': 1.496e13, 'umass': 1.9891e33, 'utime': 5.0227e6}"
        if not isinstance(m, Mapping):
            raise ParameterError(f"units must be a mapping of udist, umass, utime (cgs) or a Units, not "
                                 f"{type(m).__name__}; e.g. {example}")
        missing = [k for k in UNIT_KEYS if k not in m]
        extra = [k for k in m if k not in UNIT_KEYS]
        if missing or extra:
            what = "; ".join(x for x in ((f"missing {', '.join(missing)}" if missing else ""),
                                         (f"unknown {', '.join(map(str, extra))}" if extra else "")) if x)
            raise ParameterError(f"units: {what}; give udist [cm], umass [g], utime [s], e.g. {example}")
        vals = []
        for k in UNIT_KEYS:
            try:
                x = float(m[k])
            except (TypeError, ValueError):
                x = float("nan")
            if not (math.isfinite(x) and x > 0):
                raise ParameterError(f"units: {k} = {m[k]!r} is not a positive finite number; e.g. {example}")
            vals.append(x)
        return cls(*vals)

    @classmethod
    def from_dist_mass_G1(cls, udist: float, umass: float) -> Units:
        """Phantom's ``set_units(dist, mass, G=1)``: utime = sqrt(udist^3/(G umass))."""
        utime = math.sqrt((udist * udist * udist) / (constants.gg * umass))
        return cls(udist, umass, utime)

    # factors to cgs for the quantities we write; 'K' and dimensionless are 1
    def cgs_factor(self, dimension: str) -> float:
        return {
            "density": self.unit_density,
            "pressure": self.unit_pressure,
            "velocity": self.unit_velocity,
            "specific_energy": self.unit_ergg,
            "specific_entropy": self.unit_ergg,  # (udist/utime)^2/K -> erg/(g K)
            "opacity": 1.0,  # opacities are held in cm^2/g, as Phantom's tables give them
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
    "specific_entropy": "erg/(g K)",
    "opacity": "cm^2/g",
    "length": "cm",
    "mass": "g",
    "time": "s",
    "temperature": "K",
    "dimensionless": "",
}

#: units text of each dimension in code units (temperature is always K)
CODE_UNIT_TEXT = {
    "density": "code units (umass/udist^3)",
    "pressure": "code units (umass/(udist utime^2))",
    "velocity": "code units (udist/utime)",
    "specific_energy": "code units ((udist/utime)^2)",
    "specific_entropy": "code units ((udist/utime)^2/K)",
    "opacity": "cm^2/g",
    "length": "code units (udist)",
    "mass": "code units (umass)",
    "time": "code units (utime)",
    "temperature": "K",
    "dimensionless": "dimensionless",
}


def code_unit_text(dimension: str) -> str:
    """Units text of a quantity of ``dimension`` held in code units."""
    return CODE_UNIT_TEXT[dimension]


def dataset_units(dimension: str, units: Units, system: str) -> tuple[str, float]:
    """(units text, factor to cgs) for a dataset written in ``system`` ('code' or 'cgs')."""
    if dimension == "opacity":
        return "cm^2/g", 1.0
    if system == "cgs" or dimension in ("temperature", "dimensionless"):
        return (CGS_UNIT_NAMES[dimension] or "dimensionless"), 1.0
    return CODE_UNIT_TEXT[dimension], units.cgs_factor(dimension)
