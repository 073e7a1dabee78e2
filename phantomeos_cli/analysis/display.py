"""Physical units for reports and plots: which unit a length, a time or a quantity is shown in, and
the factor from code units to it.

Conversions go through :mod:`unyt` from the cgs factors of :mod:`phantomeos_cli.units` (udist,
utime, unit_density, ... as Phantom's ``set_units`` derives them), so a length in au is
``x * udist / au_in_cm`` with unyt's au (1.4959787075e13 cm) and solar radius (6.955e10 cm).  Phantom's
own au (1.496e13 cm) and solar radius (6.9595e10 cm) differ from them by 1.4e-5 and 6.5e-4: a disc set up
with R_in = 1 (Phantom au) is shown at 1.0000142 au.

Choices (one per dump, the same for every dump of a run since they depend on the header only):

* ``system='physical'`` (the default): lengths in au for discs, else the largest of km, R_sun, au, pc
  not exceeding 2 udist (a star in solar units: R_sun); time in yr when utime >= 0.01 yr, d when
  utime >= 0.1 d, h when >= 0.1 h, else s; density g/cm^3, pressure dyn/cm^2, sound speed km/s,
  T in K.  A dump in units of 1 (udist = umass = 1: no physical units) is shown in code units.
* ``system='cgs'``: cm, s, g/cm^3, dyn/cm^2, cm/s.
* ``system='code'``: code units (udist, utime, ...), T in K; labelled with the unit's algebra
  (``code units, u_m/u_d^3``) where the dump has physical units, "code units" alone in units of 1.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

SYSTEMS = ("physical", "cgs", "code")

#: unit ladder for lengths that are not discs: (unyt name, label)
_LENGTHS = (("km", "km"), ("Rsun", r"R$_\odot$"), ("au", "au"), ("pc", "pc"))
#: cgs dimension -> (unyt unit of the cgs value, physical unyt unit, label)
_QUANTITY_UNITS = {
    "density": ("g/cm**3", "g/cm**3", r"g cm$^{-3}$"),
    "pressure": ("dyn/cm**2", "dyn/cm**2", r"dyn cm$^{-2}$"),
    "velocity": ("cm/s", "km/s", r"km s$^{-1}$"),
    "temperature": ("K", "K", "K"),
    "dimensionless": ("dimensionless", "dimensionless", ""),
    "specific_energy": ("erg/g", "erg/g", r"erg g$^{-1}$"),
    "specific_entropy": ("erg/(g*K)", "erg/(g*K)", r"erg g$^{-1}$ K$^{-1}$"),
    "opacity": ("cm**2/g", "cm**2/g", r"cm$^2$ g$^{-1}$"),
}
_CGS_LABELS = {"density": r"g cm$^{-3}$", "pressure": r"dyn cm$^{-2}$", "velocity": r"cm s$^{-1}$",
               "temperature": "K", "dimensionless": "", "length": "cm", "time": "s",
               "specific_energy": r"erg g$^{-1}$", "specific_entropy": r"erg g$^{-1}$ K$^{-1}$"}
_CODE_LABELS = {"density": r"code units, $u_m/u_d^3$", "pressure": r"code units, $u_m/(u_d\,u_t^2)$",
                "velocity": r"code units, $u_d/u_t$", "temperature": "K", "dimensionless": "",
                "length": "code units", "time": "code units", "specific_energy": r"code units, $u_d^2/u_t^2$",
                "specific_entropy": r"code units, $u_d^2/(u_t^2\,$K$)$"}


@dataclass(frozen=True)
class ShownUnit:
    """A unit a quantity is shown in: its label (mathtext) and the factor from code units."""

    label: str
    factor: float
    name: str  # plain text, for CSV headers and reports

    def bracket(self) -> str:
        return f" [{self.label}]" if self.label else ""


def _unyt_factor(value_cgs: float, cgs_unit: str, target: str) -> float:
    import unyt

    return float(unyt.unyt_quantity(value_cgs, cgs_unit).to(target).value)


def has_physical_units(units) -> bool:
    """False for a dump in units of 1 (udist = umass = 1): T and cgs values then mean nothing."""
    return not (units.udist == 1.0 and units.umass == 1.0)


def effective_system(units, system: str) -> str:
    if system not in SYSTEMS:
        from ..errors import ParameterError

        raise ParameterError(f"units {system!r}: choose one of {', '.join(SYSTEMS)}")
    if system == "physical" and not has_physical_units(units):
        return "code"
    return system


def length_unit(units, system: str = "physical", disc: bool = False) -> ShownUnit:
    """The unit lengths are shown in (see the module docstring)."""
    system = effective_system(units, system)
    if system == "code":
        return ShownUnit("code units", 1.0, "code units")
    if system == "cgs":
        return ShownUnit("cm", units.udist, "cm")
    if disc:
        name, label = "au", "au"
    else:
        name, label = "cm", "cm"
        for n, lab in _LENGTHS:
            if _unyt_factor(1.0, n, "cm") <= 2.0 * units.udist:
                name, label = n, lab
    return ShownUnit(label, _unyt_factor(units.udist, "cm", name) if name != "cm" else units.udist, name)


def time_unit(units, system: str = "physical") -> ShownUnit:
    """The unit times are shown in, chosen from utime (so every dump of a run shares it)."""
    system = effective_system(units, system)
    if system == "code":
        return ShownUnit("code units", 1.0, "code units")
    if system == "cgs":
        return ShownUnit("s", units.utime, "s")
    ut = units.utime
    for name, label, seconds, threshold_s in _TIMES:
        if ut >= threshold_s:
            return ShownUnit(label, ut / seconds, name)
    return ShownUnit("s", ut, "s")


#: (unyt name, label, seconds, smallest utime shown in it): plain numbers, not unyt, because every
#: batch dump's history row needs a time unit and importing unyt (with sympy) costs about a second
#: per process; the values are unyt's (a year of 365.25 days), which tests/test_plotting.py checks
_TIMES = (("yr", "yr", 365.25 * 86400.0, 0.01 * 365.25 * 86400.0), ("day", "d", 86400.0, 0.1 * 86400.0),
          ("hr", "h", 3600.0, 360.0))


def quantity_unit(dimension: str, units, system: str = "physical") -> ShownUnit:
    """The unit a quantity of ``dimension`` (units.py's names) is shown in."""
    system = effective_system(units, system)
    if dimension in ("temperature", "dimensionless", "opacity"):  # opacities are held in cm^2/g
        lab = _QUANTITY_UNITS[dimension][2]
        return ShownUnit(lab, 1.0, lab or "dimensionless")
    if system == "code":
        # a dump in units of 1 has no unit to name: the algebra u_m/(u_d u_t^2) would only say "1"
        label = _CODE_LABELS[dimension] if has_physical_units(units) else "code units"
        return ShownUnit(label, 1.0, "code units")
    cgs = units.cgs_factor(dimension)
    if system == "cgs":
        return ShownUnit(_CGS_LABELS[dimension], cgs, _QUANTITY_UNITS[dimension][0].replace("**", "^"))
    src, dst, lab = _QUANTITY_UNITS[dimension]
    return ShownUnit(lab, _unyt_factor(cgs, src, dst), dst.replace("**", "^"))


def time_text(time_code, units, system: str = "physical") -> str:
    """'t = 0.3183 yr (2 in code units)', or 't = 2 (code units)' without physical units."""
    if time_code is None or not math.isfinite(float(time_code)):
        return "t unknown"
    t = float(time_code)
    tu = time_unit(units, system)
    if tu.name == "code units":
        return f"t = {t:.4g} (code units)"
    return f"t = {t * tu.factor:.4g} {tu.label} ({t:.4g} in code units)"


def time_record(time_code, units) -> dict:
    """JSON-ready time of a dump: code units, seconds, and the physical unit chosen for the run."""
    if time_code is None:
        return {"code": None, "seconds": None, "value": None, "unit": None}
    t = float(time_code)
    tu = time_unit(units, "physical")
    if tu.name == "code units":
        return {"code": t, "seconds": None, "value": None, "unit": None}
    return {"code": t, "seconds": t * units.utime, "value": t * tu.factor, "unit": tu.name}
