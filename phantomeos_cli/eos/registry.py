"""The EOS registry: one entry per Phantom ``ieos``.

A family module registers a model with the :func:`register` decorator, declaring what the model
needs (``rho`` always; ``u``, ``xyz``, ``sinks``, ``temperature``, ``tables``...), what it yields
(``pressure``, ``sound_speed``, ``temperature``, ``gamma``, ``mu``, ...), and the parameters it
reads, with Phantom's defaults.  Adding an EOS means adding one module under ``phantomeos_cli/eos``:
modules are discovered automatically (see :func:`load_all`).

A model function has the signature ``func(state: EOSState, p: Params) -> dict`` and returns a
dict with, in code units (T in K):

* ``ponrho`` -- P/rho, as Phantom's ``equationofstate`` returns it (pressure is ponrho*rho);
* ``sound_speed``;
* ``temperature`` (K), where the model yields it;
* optionally ``gamma``, ``mu``, extra outputs, and solver diagnostics ``iterations`` (int array)
  and ``converged`` (bool array);
* optionally ``warnings``: a list of notes that change no value (e.g. a decided convention);
* optionally ``flags``: ``{reason: bool mask}`` for particles where Phantom would stop (fatal)
  or has no answer; those particles must already be NaN in the outputs.  The caller counts them.

A model may skip outputs that are not in ``state.quantities``.
"""
from __future__ import annotations

import importlib
import math
import pkgutil
import re
from collections.abc import Callable, Collection, Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from ..errors import UnsupportedEOSError
from ..params import ParamSpec, note_parameters, set_model_loader
from ..quantities import QUANTITIES, eos_outputs
from ..units import CODE_UNIT_TEXT, Units
from ..validation import fortran_real

#: every input name a model may declare
INPUT_NAMES = ("rho", "u", "xyz", "sinks", "temperature", "tables", "composition")
#: centres an EOS's spatial law can have: the origin, sink ``isink`` (1-based; 0 means 1), every sink
#: weighted by mass (Farris et al. 2014 generalised), the first two sinks (the Farris binary)
CENTRES = ("origin", "sink isink", "all sinks (mass-weighted)", "sinks 1 and 2 (mass-weighted)")
GEOMETRIES = ("disc",)
#: dimensions an extra output may have (units.py's, and opacity: cm^2/g, stored in cgs)
EXTRA_DIMENSIONS = (*CODE_UNIT_TEXT, "opacity")


def read_only(a: np.ndarray) -> np.ndarray:
    """``a`` itself when read-only, else a read-only view of it (no copy): see :meth:`EOSState.read_only`."""
    if not a.flags.writeable:
        return a
    v = a.view()
    v.flags.writeable = False
    return v


#: the array fields of :class:`EOSState` that :meth:`EOSState.read_only` makes read-only
_ARRAY_FIELDS = ("rho", "u", "xyz", "sinks", "temperature", "h", "itype", "massoftype", "x", "y", "z")


@dataclass
class EOSState:
    """Inputs handed to a model function.  Arrays are float64, shape (N,) or (N, 3) for xyz.

    Density comes one of two ways.  Either ``rho`` is given (compute()), or ``rho`` is None and the
    dump's own ``h`` (float32 as stored), ``itype`` (None: all type 1), ``massoftype`` and ``hfact``
    are given, for models registered with ``from_h=True``: they form rho = massoftype(itype)
    (hfact/|h|)^3 themselves in the same compiled pass as the EOS (bit for bit as
    :func:`phantomeos_cli.density.rho_from_h`) and return it as ``density``.  Positions come as
    ``xyz`` (N, 3) or as separate ``x``, ``y``, ``z`` columns (:meth:`positions` gives either).
    """

    rho: np.ndarray | None
    units: Units
    quantities: frozenset
    u: np.ndarray | None = None
    xyz: np.ndarray | None = None
    sinks: np.ndarray | None = None  # (nsink, 4): x, y, z, m in code units
    temperature: np.ndarray | None = None  # initial guess / state temperature [K]; None: own guess
    extra: dict = field(default_factory=dict)  # e.g. tables directory, per-particle composition
    h: np.ndarray | None = None
    itype: np.ndarray | None = None
    massoftype: np.ndarray | None = None
    hfact: float | None = None
    x: np.ndarray | None = None
    y: np.ndarray | None = None
    z: np.ndarray | None = None
    #: where the family may write its outputs: {quantity: writable float64 (N,) array}, views of
    #: compute()'s destination for this block (common.outputs hands them to the kernels), so that a
    #: block's results need no copy into it; None or a missing name: the family allocates
    out: dict | None = None

    @property
    def n(self) -> int:
        return int((self.rho if self.rho is not None else self.h).shape[0])

    def read_only(self) -> EOSState:
        """This state with every array input as a read-only view (no copy): what a model function is
        handed.  numba compiles one specialisation per argument type, and a read-only array is another
        type than a writable one: arrays read from a dump (memory maps, buffers) are read-only, arrays a
        caller made are not, so without this the same kernel was compiled twice (and a test run compiled
        both).  Models only read their inputs; a kernel that tried to write one would fail to compile."""
        return replace(self, **{f: read_only(getattr(self, f)) for f in _ARRAY_FIELDS
                                if isinstance(getattr(self, f), np.ndarray)})

    def positions(self) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """(x, y, z) 1-D arrays (views of ``xyz`` when that is what was given), or None."""
        if self.x is not None:
            return self.x, self.y, self.z
        if self.xyz is None:
            return None
        return self.xyz[:, 0], self.xyz[:, 1], self.xyz[:, 2]


@dataclass(frozen=True)
class EOSModel:
    ieos: int
    name: str
    func: Callable[[EOSState, Any], dict]
    needs: frozenset
    optional: frozenset
    yields: frozenset
    parameters: tuple  # of ParamSpec
    description: str = ""
    iterative: bool = False
    #: relative accuracy promised against Phantom's own numbers (round-off for closed forms,
    #: the solver tolerance for iterative ones); the validation tests hold the model to it
    tolerance: float = 1e-13
    #: where the EOS's spatial law is centred (plots and checks measure radii from it):
    #: one of :data:`CENTRES`, or None when the EOS does not depend on position
    centre: str | None = None
    #: 'disc' (profiles against cylindrical R by default) or None (decided from the data)
    geometry: str | None = None
    #: name of the parameter whose square floors P/rho (Phantom's ``max(ponrho, cs_min**2)``), or None
    floor: str | None = None
    #: the table files the EOS reads, in words (empty: no tables)
    tables: str = ""
    #: plausible temperatures [K] for a run of this EOS (checks), or None where T means nothing
    temperature_range: tuple | None = None
    #: the Phantom routine the model follows
    phantom_routine: str = ""
    #: the model forms rho from h itself, fused with the EOS (see :class:`EOSState`)
    from_h: bool = False
    #: what a temperature input is to the model, where it takes one: 'guess' (the solver's starting
    #: point: a dump's stored T is used, results agree within the tolerance either way), 'state' (part
    #: of the particle's state, e.g. ionised or not), 'unused' (accepted, never read: the solution
    #: does not start from a guess), or '' (no temperature input)
    temperature_input: str = ""
    #: whether one compute() call is worth splitting over threads: False for the kernels that cost a
    #: few ns per particle (memory-bound), where the split, the hand-off and the concatenation of every
    #: output cost more than the kernel (benchmarks/bench_vs_phantom.py, column 'ours 2 thr')
    thread_split: bool = True
    #: the prescribed sound-speed law of a locally isothermal family, ``cs2_law(xyz, sinks, params) ->
    #: cs^2`` (code units, before the floor), which plots draw and ``check`` compares with; None: no law
    cs2_law: Callable[..., np.ndarray] | None = None
    #: the law in words (mathtext), for plot legends and reports
    law_text: str = ""
    #: extra named outputs the model returns besides the quantities, as ((name, dimension), ...):
    #: the writers and with_units() give them their units (anything unnamed is written dimensionless)
    extra_outputs: tuple = ()

    @property
    def extra_dimensions(self) -> dict:
        """{extra output name: dimension} (:attr:`extra_outputs`)."""
        return dict(self.extra_outputs)

    def param_names(self) -> list[str]:
        return [p.name for p in self.parameters]

    @property
    def needs_tables(self) -> bool:
        """The model reads table files (declared as the input ``tables``, or described in ``tables``)."""
        return bool(self.tables) or "tables" in (self.needs | self.optional)


#: modules of ``phantomeos_cli.eos`` that hold no model (every other module or subpackage is a family)
NOT_FAMILIES = frozenset({"registry", "common", "shared_params", "tables", "backend", "nrt_cache", "derived"})

_REGISTRY: dict[int, EOSModel] = {}
_LOADED = False

#: a model function, ``func(state: EOSState, p: Params) -> dict``; :func:`register` returns it as it is
_ModelFunc = TypeVar("_ModelFunc", bound=Callable[..., dict])


def register(ieos: int, name: str, *, needs: Collection[str] = ("rho",), optional: Collection[str] = (),
             yields: Collection[str] = ("pressure", "sound_speed"), parameters: Collection[ParamSpec] = (),
             description: str = "", iterative: bool = False, tolerance: float = 1e-13,
             centre: str | None = None, geometry: str | None = None, floor: str | None = None,
             tables: str = "", temperature_range: tuple | None = None, phantom_routine: str = "",
             from_h: bool = False, temperature_input: str = "",
             thread_split: bool = True, cs2_law: Callable[..., np.ndarray] | None = None, law_text: str = "",
             extra_outputs: Mapping[str, str] | None = None) -> Callable[[_ModelFunc], _ModelFunc]:
    """Decorator adding a model function to the registry under ``ieos``; every keyword is a field
    of :class:`EOSModel` (what the CLI, checks, plots and docs know about the EOS)."""
    if centre is not None and centre not in CENTRES:
        raise ValueError(f"ieos {ieos}: centre {centre!r} is not one of {CENTRES}")
    if geometry is not None and geometry not in GEOMETRIES:
        raise ValueError(f"ieos {ieos}: geometry {geometry!r} is not one of {GEOMETRIES}")
    if floor is not None and floor not in {p.name for p in parameters}:
        raise ValueError(f"ieos {ieos}: floor {floor!r} is not one of its parameters")
    takes_t = "temperature" in tuple(needs) + tuple(optional)
    if (temperature_input not in ("", "guess", "state", "unused")) or (bool(temperature_input) != takes_t):
        raise ValueError(f"ieos {ieos}: temperature_input {temperature_input!r}: one of guess, state, unused "
                         f"where the model takes a temperature, '' where it does not")
    for n in tuple(needs) + tuple(optional):
        if n not in INPUT_NAMES:
            raise ValueError(f"unknown input name {n!r} for ieos {ieos}")
    if cs2_law is not None and (floor is None or not callable(cs2_law) or not law_text):
        raise ValueError(f"ieos {ieos}: cs2_law needs a callable, its law_text and the floor parameter")
    extras = tuple((extra_outputs or {}).items())
    for n, dim in extras:
        # (a derived quantity of the table the model computes anyway, e.g. ieos 24's kappa_bar, may also be an
        # extra output: written when not asked for as a quantity)
        as_derived = n in QUANTITIES and QUANTITIES[n].source == "derived" and QUANTITIES[n].dimension == dim
        if dim not in EXTRA_DIMENSIONS or (n in QUANTITIES and not as_derived):
            raise ValueError(f"ieos {ieos}: extra output {n!r}: dimension {dim!r} is not one of "
                             f"{', '.join(EXTRA_DIMENSIONS)} (or the name is a quantity of the table)")
    for n in yields:
        if n not in eos_outputs():
            raise ValueError(f"unknown output name {n!r} for ieos {ieos} (the EOS outputs of quantities.QUANTITIES: "
                             f"{', '.join(eos_outputs())})")

    def deco(func):
        if ieos in _REGISTRY and _REGISTRY[ieos].func is not func:
            raise ValueError(f"ieos {ieos} registered twice ({_REGISTRY[ieos].func.__module__}, {func.__module__})")
        _REGISTRY[ieos] = EOSModel(ieos, name, func, frozenset(needs) | {"rho"}, frozenset(optional),
                                   frozenset(yields), tuple(parameters), description or (func.__doc__ or "").strip(),
                                   iterative, tolerance, centre, geometry, floor, tables, temperature_range,
                                   phantom_routine or f"eos.f90: equationofstate case({ieos})", from_h,
                                   temperature_input, thread_split, cs2_law, law_text, extras)
        note_parameters(ieos, parameters)
        return func

    return deco


def load_all() -> None:
    """Import every module of ``phantomeos_cli.eos`` so that each registers its models."""
    global _LOADED
    if _LOADED:
        return
    from .. import eos as pkg

    for info in pkgutil.iter_modules(pkg.__path__):
        if info.name.startswith("_") or info.name in NOT_FAMILIES:
            continue
        importlib.import_module(f"{pkg.__name__}.{info.name}")
    _LOADED = True


set_model_loader(load_all)

#: ``register(N, ...)`` in a family's source: where :func:`get_model` finds ieos N without importing the others
_REGISTER_CALL = re.compile(r"\bregister\(\s*(\d+)\s*,")


def _load_family_of(ieos: int) -> None:
    """Import only the family module whose source registers ``ieos`` (a fresh ``recompute`` of one dump pays
    for its own EOS's module and kernels, not every family's); nothing if no source says so (the caller
    then falls back to :func:`load_all`)."""
    from .. import eos as pkg

    root = Path(pkg.__path__[0])
    for info in pkgutil.iter_modules(pkg.__path__):
        if info.name.startswith("_") or info.name in NOT_FAMILIES:
            continue
        files = sorted((root / info.name).glob("*.py")) if info.ispkg else [root / f"{info.name}.py"]
        for f in files:
            try:
                text = f.read_text(encoding="utf-8")
            except OSError:
                continue
            if any(int(m) == ieos for m in _REGISTER_CALL.findall(text)):
                importlib.import_module(f"{pkg.__name__}.{info.name}")
                return


def supported() -> list[int]:
    load_all()
    return sorted(_REGISTRY)


def as_ieos(value: Any, where: str = "ieos") -> int:
    """An ieos number as an int: integers, integral floats (3.0) and their text ('3', '3.0', '3d0');
    3.7, NaN, inf, True and other text (1_0, Unicode digits) are refused (Phantom reads ieos as an integer)."""
    if isinstance(value, (bool, np.bool_)):
        ok, x = False, float("nan")
    elif isinstance(value, (int, np.integer)):
        return int(value)
    else:
        try:
            x = fortran_real(value) if isinstance(value, str) else float(value)  # not '3_0', not Unicode digits
            ok = math.isfinite(x) and x == int(x) and abs(x) < 2 ** 31
        except (TypeError, ValueError, OverflowError):
            ok = False
    if not ok:
        raise UnsupportedEOSError(f"{where} = {value!r} is not an integer equation-of-state number; give e.g. "
                                  f"ieos=2 (supported: {', '.join(map(str, supported()))})")
    return int(x)


def get_model(ieos: Any) -> EOSModel:
    """The model for ``ieos`` (see :func:`as_ieos`); a clear error listing the supported ones otherwise."""
    i = as_ieos(ieos)
    if i not in _REGISTRY and not _LOADED:
        _load_family_of(i)
    if i not in _REGISTRY:
        load_all()
    try:
        return _REGISTRY[i]
    except KeyError:
        names = ", ".join(f"{k} ({m.name})" for k, m in sorted(_REGISTRY.items()))
        raise UnsupportedEOSError(
            f"ieos={ieos} is not a supported equation of state; supported: {names}") from None


def models_yielding(quantity: str) -> list[int]:
    """The ieos that give ``quantity`` (a name of :data:`~phantomeos_cli.quantities.QUANTITIES`): for an
    EOS output, the models whose entry ``yields`` it; for a derived quantity, those yielding every
    quantity it ``needs``; 'density' (an input) every model; limited to the quantity's own ``ieos``."""
    q = QUANTITIES[quantity]
    load_all()
    if q.source == "eos":
        ok = [i for i, m in _REGISTRY.items() if q.name in m.yields]
    elif q.source == "derived":
        wanted = {n for n in q.needs if n in QUANTITIES and QUANTITIES[n].source == "eos"}
        ok = [i for i, m in _REGISTRY.items() if wanted <= m.yields]
    else:
        ok = list(_REGISTRY)
    return sorted(i for i in ok if q.ieos is None or i in q.ieos)


def unsupported_ieos() -> int:
    """The smallest positive integer no model is registered under (an 'unsupported ieos' for tests and
    examples, which stays unsupported whatever is added)."""
    load_all()
    return next(i for i in range(1, len(_REGISTRY) + 2) if i not in _REGISTRY)


def shared_parameter_names() -> frozenset:
    """``ieos`` and every name (aliases and .in keys included) of the parameters the families share
    (:mod:`.shared_params`, which notes them in :mod:`..params` when imported): known to be some EOS's
    without importing any family."""
    from ..params import shared_names
    from . import shared_params  # noqa: F401 - imported for the names it notes

    return shared_names()


def all_models() -> Mapping[int, EOSModel]:
    load_all()
    return dict(sorted(_REGISTRY.items()))
