"""Every quantity the program reads, computes or writes, in one table (:data:`QUANTITIES`): its name,
physical dimension, the aliases users type, the labels plots and reports show, the short column name
of DataFrames, the array tag of a native copy, and where its values come from.

Every list of quantities the program uses is built from this table: the outputs ``compute()`` and
the registry accept, ``recompute -q`` and ``plot -q`` (aliases included: ``-q pres`` works for
both), the HDF5 and native writers' columns and tags, ``add_columns``' short names, the run history.
A new quantity is one entry here (and, for an EOS output, the registry entries that ``yields`` it).

``source`` says where the values come from: ``'eos'`` (a model returns it when its registry entry
``yields`` it), ``'input'`` (density: the gas density the EOS used, written beside the outputs) or
``'derived'`` (computed from EOS outputs and dump columns after the EOS; ``needs`` names what it
takes).  :func:`phantomeos_cli.eos.registry.models_yielding` answers which ieos give a quantity.
Dimensions name the unit conversions of :mod:`phantomeos_cli.units`.
"""
from __future__ import annotations

from dataclasses import dataclass

#: what a quantity may need besides the EOS's own inputs (``Quantity.needs``): other quantities of
#: the table, or these dump inputs
NEED_INPUTS = ("velocities", "positions", "sinks", "tables", "u")
SOURCES = ("eos", "input", "derived")


@dataclass(frozen=True)
class Quantity:
    name: str
    dimension: str
    aliases: tuple
    label: str  # words, for axis labels and reports
    symbol: str  # mathtext symbol, for plots
    #: 'eos' (a model yields it), 'input' (density), 'derived' (computed after the EOS from ``needs``)
    source: str = "eos"
    #: what a 'derived' quantity is computed from: quantities of this table and/or :data:`NEED_INPUTS`
    needs: tuple = ()
    #: the ieos that can give it when only some can, whatever they yield (None: any EOS that yields it,
    #: or, for a derived quantity, any whose outputs and the dump give its ``needs``)
    ieos: tuple | None = None
    #: column name in DataFrames with ``names='short'`` (sarracen's style); '' = the name itself
    short: str = ""
    #: array tag in a ``--format phantom`` copy; '' = the name itself
    phantom_tag: str = ""
    #: symbol of its statistics in the run history (``T_min``, ...); '' = not in the history
    history: str = ""
    #: a plot can show it (``plot -q``)
    plottable: bool = True

    @property
    def column(self) -> str:
        """The short DataFrame column name."""
        return self.short or self.name

    @property
    def tag(self) -> str:
        """The array tag of a native copy."""
        return self.phantom_tag or self.name


#: the gas EOS with a temperature that give Saha's ionisation fractions (ieos 20: its own fit)
_SAHA_EOS = (1, 2, 3, 4, 5, 6, 7, 8, 10, 12, 13, 14, 15, 20, 21, 22, 24)

QUANTITIES: dict[str, Quantity] = {q.name: q for q in (
    Quantity("density", "density", ("rho",), "gas density", r"\rho", source="input", short="rho"),
    Quantity("pressure", "pressure", ("P", "pres"), "pressure", "P", short="P", history="P"),
    Quantity("sound_speed", "velocity", ("cs", "spsound", "c_s", "csound"), "sound speed", "c_s", short="cs",
             phantom_tag="csound", history="cs"),  # csound: Phantom's tag (splash v4 labels it, with units)
    Quantity("temperature", "temperature", ("T", "temp"), "temperature", "T", short="T", history="T"),
    Quantity("gamma", "dimensionless", (), "adiabatic index", r"\gamma"),
    Quantity("mu", "dimensionless", (), "mean molecular weight", r"\mu"),
    # derived quantities (phantomeos_cli/eos/derived; its spec.py says why an EOS cannot give one, and
    # tests/test_derived.py holds ``ieos`` here equal to what spec.py decides)
    Quantity("entropy", "specific_entropy", ("s",), "specific entropy", "s", source="derived",
             needs=("pressure",), ieos=(1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 12, 13, 14, 20, 21, 22, 24)),
    Quantity("x_H2", "dimensionless", ("xH2",), "fraction of H in molecules", r"x_{\rm H_2}", source="derived",
             needs=("temperature",), ieos=(20,)),
    Quantity("x_HII", "dimensionless", ("xHII",), "fraction of H ionised", r"x_{\rm HII}", source="derived",
             needs=("temperature",), ieos=_SAHA_EOS),
    Quantity("x_HeII", "dimensionless", ("xHeII",), "fraction of He singly ionised", r"x_{\rm HeII}",
             source="derived", needs=("temperature",), ieos=_SAHA_EOS),
    Quantity("x_HeIII", "dimensionless", ("xHeIII",), "fraction of He doubly ionised", r"x_{\rm HeIII}",
             source="derived", needs=("temperature",), ieos=_SAHA_EOS),
    Quantity("e_rec", "specific_energy", ("erec",), "recombination energy per unit mass", r"e_{\rm rec}",
             source="derived", needs=("temperature",), ieos=(20,)),
    Quantity("kappa_bar", "opacity", ("kappaBar",), "mean opacity (Lombardi table's kappa_bar)", r"\bar\kappa",
             source="derived", needs=("temperature", "tables"), ieos=(24,)),
    Quantity("kappa_part", "opacity", ("kappaPart",), "mean opacity (Lombardi table's kappa_part)",
             r"\kappa_{\rm part}", source="derived", needs=("temperature", "tables"), ieos=(24,)),
    Quantity("beta_rad", "dimensionless", ("beta",), "radiation pressure / total pressure", r"\beta_{\rm rad}",
             source="derived", needs=("temperature", "pressure"), ieos=(10, 12, 15, 20)),
    Quantity("sound_speed_exact", "velocity", ("cs_exact",), "sound speed (exact derivatives of the fit)",
             r"c_{s,\rm exact}", source="derived", needs=("temperature",), ieos=(20,)),
    Quantity("gamma_exact", "dimensionless", (), "adiabatic index (exact derivatives of the fit)",
             r"\gamma_{\rm exact}", source="derived", needs=("temperature",), ieos=(20,)),
    Quantity("mach", "dimensionless", ("Mach",), "Mach number |v - v_ref|/c_s", r"\mathcal{M}", source="derived",
             needs=("sound_speed", "velocities", "positions")),
    Quantity("h_over_r", "dimensionless", ("H/R", "hr"), "disc aspect ratio c_s/(Omega R)", "H/R",
             source="derived", needs=("sound_speed", "velocities", "positions")),
    Quantity("toomre_q", "dimensionless", ("Q",), "Toomre Q = c_s kappa/(pi G Sigma)", "Q", source="derived",
             needs=("sound_speed", "velocities", "positions")),
)}


def eos_outputs() -> tuple:
    """What an EOS model may yield (``compute()``'s outputs), in output order."""
    return tuple(n for n, q in QUANTITIES.items() if q.source == "eos")


def derived_outputs() -> tuple:
    """The derived quantities (computed after the EOS, only when asked for), in table order."""
    return tuple(n for n, q in QUANTITIES.items() if q.source == "derived")


def outputs() -> tuple:
    """Every quantity that can be asked for as an output (``-q``): the EOS's and the derived ones."""
    return tuple(n for n, q in QUANTITIES.items() if q.source != "input")


def dimensions() -> dict:
    """{output name: physical dimension} of :func:`outputs`."""
    return {n: QUANTITIES[n].dimension for n in outputs()}


def aliases() -> dict:
    """{name or alias: name} of every quantity."""
    return {a: q.name for q in QUANTITIES.values() for a in (q.name, *q.aliases)}


def canonical_name(name: str) -> str | None:
    """The quantity's name for a name or alias (``T`` -> ``temperature``); None if unknown."""
    return aliases().get(str(name).strip())


def all_names() -> list[str]:
    """Every accepted name and alias, for error messages."""
    return sorted(aliases())


def plottable() -> tuple:
    """The quantities a plot can show (``plot -q``), in table order."""
    return tuple(n for n, q in QUANTITIES.items() if q.plottable)


def history_quantities() -> dict:
    """{quantity: its history symbol} of the quantities the run history keeps statistics of."""
    return {n: q.history for n, q in QUANTITIES.items() if q.history}


def short_names() -> dict:
    """{name: short DataFrame column name} where they differ."""
    return {n: q.short for n, q in QUANTITIES.items() if q.short}


def phantom_tags() -> dict:
    """{output name: array tag of a native copy}."""
    return {n: QUANTITIES[n].tag for n in outputs()}


def __getattr__(name: str):
    # the tables of before, computed from QUANTITIES on each access (so a quantity added to the table,
    # even at run time, is in every one of them)
    if name == "EOS_OUTPUTS":
        return eos_outputs()
    if name == "QUANTITY_DIMENSIONS":
        return dimensions()
    if name == "DERIVED_OUTPUTS":
        return derived_outputs()
    raise AttributeError(name)
