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
)}

#: what an EOS model may yield (compute()'s outputs), in output order
EOS_OUTPUTS = ("pressure", "sound_speed", "temperature", "gamma", "mu")

#: output name -> physical dimension
QUANTITY_DIMENSIONS = {q: QUANTITIES[q].dimension for q in EOS_OUTPUTS}

_ALIASES = {a: q.name for q in QUANTITIES.values() for a in (q.name, *q.aliases)}


def canonical_name(name: str) -> str | None:
    """The quantity's name for a name or alias (``T`` -> ``temperature``); None if unknown."""
    return _ALIASES.get(str(name).strip())


def all_names() -> list[str]:
    """Every accepted name and alias, for error messages."""
    return sorted(_ALIASES)
