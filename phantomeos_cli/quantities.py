"""Every quantity the program reads, computes or writes, in one table: its name, physical
dimension, the aliases users type, and the label plots and reports show.

The EOS outputs are the quantities :func:`phantomeos_cli.compute` can return; ``density`` is the
gas density the EOS used (an input, written beside them).  Dimensions name the unit conversions of
:mod:`phantomeos_cli.units`.
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Quantity:
    name: str
    dimension: str
    aliases: tuple
    label: str  # words, for axis labels and reports
    symbol: str  # mathtext symbol, for plots


QUANTITIES: dict[str, Quantity] = {q.name: q for q in (
    Quantity("density", "density", ("rho",), "gas density", r"\rho"),
    Quantity("pressure", "pressure", ("P", "pres"), "pressure", "P"),
    Quantity("sound_speed", "velocity", ("cs", "spsound", "c_s"), "sound speed", "c_s"),
    Quantity("temperature", "temperature", ("T", "temp"), "temperature", "T"),
    Quantity("gamma", "dimensionless", (), "adiabatic index", r"\gamma"),
    Quantity("mu", "dimensionless", (), "mean molecular weight", r"\mu"),
    # derived quantities (phantomeos_cli/eos/derived: which EOS give them, what they need)
    Quantity("entropy", "specific_entropy", ("s",), "specific entropy", "s"),
    Quantity("x_H2", "dimensionless", ("xH2",), "fraction of H in molecules", r"x_{\rm H_2}"),
    Quantity("x_HII", "dimensionless", ("xHII",), "fraction of H ionised", r"x_{\rm HII}"),
    Quantity("x_HeII", "dimensionless", ("xHeII",), "fraction of He singly ionised", r"x_{\rm HeII}"),
    Quantity("x_HeIII", "dimensionless", ("xHeIII",), "fraction of He doubly ionised", r"x_{\rm HeIII}"),
    Quantity("e_rec", "specific_energy", ("erec",), "recombination energy per unit mass", r"e_{\rm rec}"),
    Quantity("kappa_bar", "opacity", ("kappaBar",), "mean opacity (Lombardi table's kappa_bar)", r"\bar\kappa"),
    Quantity("kappa_part", "opacity", ("kappaPart",), "mean opacity (Lombardi table's kappa_part)",
             r"\kappa_{\rm part}"),
    Quantity("beta_rad", "dimensionless", ("beta",), "radiation pressure / total pressure", r"\beta_{\rm rad}"),
    Quantity("mach", "dimensionless", ("Mach",), "Mach number |v - v_ref|/c_s", r"\mathcal{M}"),
    Quantity("h_over_r", "dimensionless", ("H/R", "hr"), "disc aspect ratio c_s/(Omega R)", "H/R"),
    Quantity("toomre_q", "dimensionless", ("Q",), "Toomre Q = c_s kappa/(pi G Sigma)", "Q"),
)}

#: what an EOS model may yield (compute()'s outputs), in output order
EOS_OUTPUTS = ("pressure", "sound_speed", "temperature", "gamma", "mu")

#: quantities derived from an EOS's outputs (phantomeos_cli.eos.derived.spec says which EOS give them)
DERIVED_OUTPUTS = ("entropy", "x_H2", "x_HII", "x_HeII", "x_HeIII", "e_rec", "kappa_bar", "kappa_part", "beta_rad",
                   "mach", "h_over_r", "toomre_q")

#: output name -> physical dimension (EOS outputs, then derived quantities)
QUANTITY_DIMENSIONS = {q: QUANTITIES[q].dimension for q in EOS_OUTPUTS + DERIVED_OUTPUTS}

_ALIASES = {a: q.name for q in QUANTITIES.values() for a in (q.name, *q.aliases)}


def canonical_name(name: str) -> str | None:
    """The quantity's name for a name or alias (``T`` -> ``temperature``); None if unknown."""
    return _ALIASES.get(str(name).strip())


def all_names() -> list[str]:
    """Every accepted name and alias, for error messages."""
    return sorted(_ALIASES)
