"""Parameter resolution: every parameter a model reads is resolved once, with its source.

Priority: ``--set`` (or the ``params`` argument of :func:`phantomeos_cli.compute`) > the run's
``.in`` file > the dump header > Phantom's default.  ``ieos`` itself follows the same rule, so the
``.in`` file wins over the header: that is what Phantom's own analysis tools do
(``extract_eos_from_hdr`` is false by default); a disagreement is reported as a warning.
"""
from __future__ import annotations

import difflib
import json
import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np

from .errors import ParameterError
from .validation import check_composition, check_value, fortran_real, shown

SOURCE_SET = "--set"
SOURCE_INFILE = ".in"
SOURCE_HEADER = "header"
SOURCE_DEFAULT = "default"


@dataclass(frozen=True)
class ParamSpec:
    """A parameter of a model: Phantom's name, default, meaning, and where it can come from.

    ``infile_key`` is the name in the .in file (None: not an .in option); ``header_key`` the name
    in the dump header (None: not in the header).  ``default`` is Phantom's module default
    (None: no default; the parameter must then be given).
    """

    name: str
    default: Any
    doc: str
    infile_key: str | None = None
    header_key: str | None = None
    kind: type = float
    #: applied to the header value, e.g. polyk = 2/3 RK2
    header_transform: Callable[[float], Any] | None = None
    #: allowed range (inclusive) for values given by the user, or None
    minimum: float | None = None
    maximum: float | None = None
    #: the minimum itself is not allowed (mu > 0: mu = 0 gave T = 0)
    minimum_exclusive: bool = False
    #: other names users may give it: Phantom's Fortran variable name where it differs
    #: (``gmw`` for mu, ``X_in``/``Z_in`` for X/Z); the .in name is always accepted too
    aliases: tuple = ()
    #: an input whose presence makes the parameter unused (e.g. 'u' for polyk of ieos 2: no warning
    #: when the header lacks it but the dump stores u)
    unused_with: str | None = None
    #: what Phantom does when the header lacks this key (said in the warning), e.g. that it stops
    missing_header_note: str = ""

    def names(self) -> tuple:
        """Every name that refers to this parameter: its own, the .in option, the aliases."""
        return tuple(dict.fromkeys((self.name, *((self.infile_key,) if self.infile_key else ()), *self.aliases)))


class Model(Protocol):
    """What resolution reads of an EOS: the registry's :class:`~phantomeos_cli.eos.registry.EOSModel`
    (this module sits below the registry and does not import it)."""

    ieos: int
    name: str
    parameters: tuple

    def param_names(self) -> list[str]: ...


#: {ieos: every name and alias of its parameters, in order} of each registered model; filled by
#: :func:`note_parameters`, which the registry calls as each model registers
_DECLARED: dict[int, tuple] = {}


#: names of the parameters many families share (eos.shared_params notes them when imported): known to be
#: some EOS's without loading every family
_SHARED: set = set()


def note_shared_parameters(parameters: Iterable[ParamSpec]) -> None:
    """Record the names of the parameters the families share (``eos.shared_params`` calls this)."""
    _SHARED.update(n for spec in parameters for n in spec.names())


def shared_names() -> frozenset:
    """``ieos`` and the shared parameters' names noted so far (all of them once ``eos.shared_params`` is
    imported: ``eos.registry.shared_parameter_names`` makes sure it is)."""
    return frozenset(_SHARED | {"ieos"})


def note_parameters(ieos: int, parameters: Iterable[ParamSpec]) -> None:
    """Record the parameter names of a registered ``ieos`` (the registry's ``register()`` calls this)."""
    _DECLARED[ieos] = tuple(n for spec in parameters for n in spec.names())


@dataclass
class Params:
    """Resolved parameter values (attribute or item access) and where each came from."""

    values: dict = field(default_factory=dict)
    sources: dict = field(default_factory=dict)
    warnings: list = field(default_factory=list)
    #: names given (--set, compute()'s params) that are Phantom EOS parameters of another ieos:
    #: accepted and not used (so one parameter set can serve dumps of every ieos)
    ignored: list = field(default_factory=list)

    def __getattr__(self, name: str) -> Any:
        try:
            return self.__dict__["values"][name]
        except KeyError:
            raise AttributeError(name) from None

    def __getitem__(self, name: str) -> Any:
        return self.values[name]

    def __contains__(self, name: str) -> bool:
        return name in self.values

    def get(self, name: str, default: Any = None) -> Any:
        return self.values.get(name, default)

    def as_records(self) -> dict:
        """{name: {"value": ..., "source": ...}} with arrays summarised, JSON-ready."""
        out = {}
        for k, v in self.values.items():
            out[k] = {"value": _jsonable(v), "source": self.sources.get(k, SOURCE_DEFAULT)}
        return out

    def to_json(self) -> str:
        return json.dumps(self.as_records(), sort_keys=True)


def _jsonable(v):
    if isinstance(v, np.ndarray):
        if v.ndim == 0:
            return _jsonable(v.item())
        return {"per_particle": True, "min": float(np.nanmin(v)) if v.size else None,
                "max": float(np.nanmax(v)) if v.size else None}
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, (np.floating,)):
        v = float(v)
    if isinstance(v, float) and not math.isfinite(v):
        return str(v)
    return v


def convert_value(spec: ParamSpec, raw: Any, where: str) -> Any:
    """Convert a raw value (text from --set/.in, number, or array) to the spec's kind."""
    if isinstance(raw, np.ndarray) and raw.ndim > 0:
        return raw.astype(np.int64 if spec.kind is int else np.float64)
    try:
        if spec.kind is int:
            x = fortran_real(raw) if isinstance(raw, str) else raw
            if isinstance(x, (float, np.floating)) and not (math.isfinite(x) and x == int(x)):
                raise ValueError(x)  # 1.5, inf, nan: not an integer (int() truncated 1.5, raised on inf)
            val = int(x)
        elif spec.kind is bool:
            val = raw if isinstance(raw, bool) else str(raw).strip().upper() in ("T", "TRUE", ".TRUE.", "1", "YES")
        elif spec.kind is str:
            val = str(raw)
        else:
            val = fortran_real(raw) if isinstance(raw, str) else float(raw)
    except (TypeError, ValueError, OverflowError):
        raise ParameterError(f"{where}: parameter {spec.name}={shown(raw)} is not a valid {spec.kind.__name__}; "
                             f"give e.g. {spec.name}={spec.default if spec.default is not None else 1}") from None
    return val


def _check_range(spec: ParamSpec, val: Any, where: str) -> None:
    """Finite and range checks of a value from --set, the .in file or compute()'s params, scalar or
    per-particle (validation.check_value)."""
    check_value(spec, val, where)


#: how to register every model (the registry sets it: it may have loaded only the family a dump needs)
_LOAD_ALL: list[Callable[[], None]] = []


def set_model_loader(load_all: Callable[[], None]) -> None:
    """The registry's ``load_all``, called before :func:`known_parameters` answers."""
    _LOAD_ALL[:] = [load_all]


def known_parameters() -> dict:
    """{name or alias: sorted ieos using it} over every registered model (``ieos`` included)."""
    for load in _LOAD_ALL:
        load()
    out: dict = {"ieos": []}
    for ieos in sorted(_DECLARED):
        for n in _DECLARED[ieos]:
            out.setdefault(n, []).append(ieos)
    return out


def _suggestion(name: str, known) -> str:
    """' (did you mean X?)' for the closest known name, or ''."""
    lower = {k.lower(): k for k in known}
    best = lower.get(name.lower()) or next(iter(difflib.get_close_matches(name, list(known), n=1, cutoff=0.6)), None)
    return f" (did you mean {best}?)" if best else ""


def split_overrides(model: Model, overrides: Mapping, *, strict: bool = False,
                    source: str = SOURCE_SET) -> tuple[dict, list]:
    """({parameter name of ``model``: value}, [ignored names]) from user-given names.

    A name may be the parameter's own, its .in option name or an alias (``gmw`` for mu).  A
    Phantom EOS parameter that ``model`` does not use is ignored (listed), or refused when
    ``strict``; a name no EOS knows is refused, suggesting the nearest known one."""
    canon = {n: spec.name for spec in model.parameters for n in spec.names()}
    # every model's names only when some name is neither this model's nor a shared one (they mean loading
    # every family), or when --strict must say which ieos use an ignored name
    known = known_parameters() if any(k != "ieos" and k not in canon and (strict or k not in _SHARED)
                                      for k in overrides) else {}
    source = "compute() params" if source == "argument" else source
    used: dict = {}
    given_as: dict = {}
    ignored, unknown = [], []
    for key, value in overrides.items():
        if key == "ieos":
            continue
        if key in canon:
            name = canon[key]
            if name in used:
                raise ParameterError(f"{source}: {given_as[name]} and {key} are the same parameter ({name}); "
                                     f"give it once")
            used[name], given_as[name] = value, key
        elif key in known or key in _SHARED:
            ignored.append(key)
        else:
            unknown.append(key)
    if unknown:
        key = unknown[0]
        raise ParameterError(f"{source}: unknown parameter {key!r}{_suggestion(key, known)}; ieos={model.ieos} "
                             f"({model.name}) uses {', '.join(model.param_names()) or 'no parameters'}")
    if ignored and strict:
        users = "; ".join(f"{k} is used by ieos {', '.join(map(str, known[k]))}" for k in ignored)
        raise ParameterError(f"{source}: {', '.join(ignored)} not used by ieos={model.ieos} ({model.name}) ({users}); "
                             f"drop them, or drop --strict to have them ignored")
    return used, ignored


def resolve(model: Model, *, header: Mapping | None = None, infile: Mapping | None = None,
            overrides: Mapping | None = None, infile_name: str = ".in file",
            override_source: str = SOURCE_SET, strict: bool = False) -> Params:
    """Resolve each of ``model.parameters``: overrides > .in > header > default.

    ``infile`` is the parsed .in file ({key: text}); ``header`` the dump header dict.
    ``overrides`` may name parameters by alias; Phantom parameters of other ieos are ignored and
    listed in ``Params.ignored`` (refused with ``strict``); unknown names are refused.  Raises
    :class:`ParameterError` for those and for required parameters (default None) no source gives.
    """
    header = header or {}
    infile = infile or {}
    specs = {s.name: s for s in model.parameters}
    overrides, ignored = split_overrides(model, dict(overrides or {}), strict=strict, source=override_source)
    p = Params()
    for name, spec in specs.items():
        if name in overrides:
            val, src = convert_value(spec, overrides[name], override_source), override_source
            _check_range(spec, val, override_source)
        elif spec.infile_key and _infile_has(infile, spec.infile_key):
            val, src = convert_value(spec, _infile_get(infile, spec.infile_key), infile_name), SOURCE_INFILE
            _check_range(spec, val, infile_name)  # the same checks as --set (gmw = -0.6 gave T < 0)
        elif spec.header_key and spec.header_key in header:
            raw = header[spec.header_key]
            if spec.header_transform is not None:
                raw = spec.header_transform(raw)
            val, src = convert_value(spec, raw, "dump header"), SOURCE_HEADER
        elif spec.default is not None:
            val, src = spec.default, SOURCE_DEFAULT
        else:
            places = [s for s in ((f"header key {spec.header_key!r}" if spec.header_key else None),
                                  (f".in option {spec.infile_key!r}" if spec.infile_key else None)) if s]
            raise ParameterError(
                f"ieos={model.ieos} needs parameter {name} ({spec.doc}) but no "
                f"{' or '.join(places) or 'source'} gives it; pass --set {name}=VALUE")
        p.values[name] = val
        p.sources[name] = src
    where = {SOURCE_INFILE: infile_name}
    check_composition(p.values, lambda n: where.get(p.sources.get(n), p.sources.get(n, SOURCE_DEFAULT)))
    p.ignored = ignored
    if ignored:
        p.warnings.append(f"{', '.join(ignored)}: not used by ieos={model.ieos} ({model.name}); ignored "
                          f"(--strict refuses them)")
    return p


def _infile_has(infile: Mapping, key: str) -> bool:
    """Phantom's match_inopt_in_db compares option names exactly (case-sensitive): 'MU' is not 'mu'."""
    return key in infile


def _infile_get(infile: Mapping, key: str):
    return infile[key]


def parse_set_options(items: Iterable[str] | None) -> dict:
    """``["gamma=1.4", "mu=0.6"]`` -> {"gamma": "1.4", "mu": "0.6"} (text; converted at resolution)."""
    out = {}
    for item in items or ():
        if "=" not in item:
            raise ParameterError(f"--set {item!r}: expected NAME=VALUE, e.g. --set mu=0.6")
        k, v = item.split("=", 1)
        k, v = k.strip(), v.strip()
        if not k or not v:
            raise ParameterError(f"--set {item!r}: expected NAME=VALUE, e.g. --set mu=0.6")
        out[k] = v
    return out
