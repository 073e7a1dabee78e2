"""The library's front door: :func:`compute` evaluates one EOS on arrays of particles."""
from __future__ import annotations

from typing import Iterable, Mapping

from numpy.typing import ArrayLike

import numpy as np

from .errors import MissingInputError, ParameterError, StrictModeError, UnsupportedEOSError
from .eos.registry import EOSModel, EOSState, get_model
from .params import Params, resolve
from .quantities import QUANTITY_DIMENSIONS, canonical_name
from .units import Units

class EOSResult(dict):
    """dict of output arrays (code units, T in K) with the run's bookkeeping as attributes.

    ``ieos``: the equation of state evaluated; ``units``: the :class:`~phantomeos_cli.units.Units`
    the arrays are in (code units of that system; temperature in K), see :meth:`unit_of`;
    ``params``: the resolved :class:`~phantomeos_cli.params.Params` (``params.ignored``: names given
    that this ieos does not use); ``flags``: {reason: count} of
    particles that got NaN where Phantom stops or has no value; ``iterations``/``converged``:
    per-particle solver diagnostics for iterative EOS (None otherwise); ``extra``: additional
    model outputs (e.g. opacities) not among the standard quantities.
    """

    ieos: int
    units: Units
    params: Params
    flags: dict
    iterations: np.ndarray | None
    converged: np.ndarray | None
    extra: dict
    warnings: list
    model: EOSModel

    @property
    def n_flagged(self) -> int:
        return int(sum(self.flags.values()))

    def unit_of(self, quantity: str) -> str:
        """Units of an output array, in words (e.g. 'code units (umass/(udist utime^2))', 'K')."""
        from .units import code_unit_text

        return code_unit_text(QUANTITY_DIMENSIONS[canonical_name(quantity) or quantity])


def default_quantities(model: EOSModel) -> tuple:
    return tuple(q for q in QUANTITY_DIMENSIONS if q in model.yields)


def normalise_quantities(model: EOSModel, quantities: Iterable[str] | str | None) -> tuple:
    """The outputs asked for, canonical names in order; a single string is one quantity."""
    if quantities is None:
        return default_quantities(model)
    if isinstance(quantities, str):
        quantities = [quantities]
    qs = []
    for q in quantities:
        q = canonical_name(q) or q
        if q not in QUANTITY_DIMENSIONS:
            raise UnsupportedEOSError(f"unknown quantity {q!r}; choose from {', '.join(QUANTITY_DIMENSIONS)}")
        if q not in model.yields:
            raise UnsupportedEOSError(
                f"ieos={model.ieos} ({model.name}) does not yield {q}; it yields {', '.join(sorted(model.yields))}")
        if q not in qs:
            qs.append(q)
    return tuple(qs)


def compute(ieos: int, rho: ArrayLike, *, u=None, xyz=None, sinks=None, params: Mapping | None = None,
            units=None, quantities: Iterable[str] | None = None, temperature=None,
            header: Mapping | None = None, infile: Mapping | None = None, tables=None,
            composition: Mapping | None = None, strict: bool = False,
            resolved: Params | None = None) -> EOSResult:
    """Evaluate Phantom's ``ieos`` on N particles.

    rho, u: (N,) code units (rho is the *gas* density); xyz: (N, 3) code units; sinks: (nsink, 4)
    x, y, z, m code units; params: Phantom parameter names -> values (scalars, or (N,) arrays for
    per-particle mu/gamma/X/Z); units: {udist, umass, utime} cgs (default: code units = cgs);
    temperature: (N,) initial guess for iterative EOS or state temperature (ieos 16, 21), K.
    Returns an :class:`EOSResult` with the requested ``quantities`` (default: all the model yields):
    pressure, sound_speed in code units, temperature in K, gamma, mu.
    """
    model = get_model(ieos)  # refuses 3.7, NaN, text
    units = Units.from_mapping(units)
    qs = normalise_quantities(model, quantities)
    rho = _numeric(rho, "rho")
    if rho.ndim == 0:
        rho = rho.reshape(1)
    if rho.ndim != 1:  # a (N, 1) rho broadcast to (N, N) pressures for some models
        raise MissingInputError(f"rho must have shape (N,), got {rho.shape}; pass a 1-D array (e.g. rho.ravel())")
    n = rho.shape[0]
    for name, value in (("params", params), ("header", header), ("infile", infile)):
        if value is not None and not isinstance(value, Mapping):
            raise ParameterError(f"{name} must be a mapping of Phantom parameter names to values, "
                                 f"not {type(value).__name__}")
    own = resolved is None
    p = resolved if resolved is not None else resolve(model, header=header, infile=infile, overrides=params,
                                                      override_source="argument", strict=strict)
    for name, value in p.values.items():
        if isinstance(value, np.ndarray) and value.ndim > 0 and value.shape != (n,):
            raise ParameterError(f"parameter {name} has shape {value.shape}; per-particle values need ({n},)")
    state = EOSState(rho=rho, units=units, quantities=frozenset(qs))
    state.u = _optional_array(u, n, "u")
    if xyz is not None:
        xyz = _numeric(xyz, "xyz")
        if xyz.shape != (n, 3):
            raise MissingInputError(f"xyz must have shape (N, 3) = ({n}, 3), got {xyz.shape}")
    state.xyz = xyz
    if sinks is not None:
        sinks = np.atleast_2d(_numeric(sinks, "sinks"))
        if sinks.size == 0:
            sinks = np.zeros((0, 4))
        if sinks.ndim != 2 or sinks.shape[1] < 4:
            raise MissingInputError(f"sinks must have shape (nsink, 4): x, y, z, m; got {sinks.shape}")
    state.sinks = sinks
    state.temperature = _optional_array(temperature, n, "temperature")
    if tables is not None:
        state.extra["tables"] = tables
    if composition:
        state.extra["composition"] = dict(composition)
    _check_needs(model, state)

    raw = model.func(state, p)

    out = EOSResult()
    ponrho = raw.get("ponrho")
    if "pressure" in qs:
        with np.errstate(over="ignore", invalid="ignore"):
            out["pressure"] = raw["pressure"] if "pressure" in raw else ponrho * rho
    for q in qs:
        if q == "pressure":
            continue
        if q not in raw:
            raise UnsupportedEOSError(f"ieos={model.ieos} ({model.name}) did not produce {q}")
        out[q] = np.broadcast_to(np.asarray(raw[q], dtype=np.float64), (n,)).copy()
    out.ieos = model.ieos
    out.units = units
    out.params = p
    out.model = model
    out.iterations = raw.get("iterations")
    out.converged = raw.get("converged")
    out.extra = {k: v for k, v in raw.items()
                 if k not in QUANTITY_DIMENSIONS and k not in ("ponrho", "flags", "iterations", "converged", "warnings")}
    out.warnings = (list(p.warnings) if own else []) + list(raw.get("warnings") or ())
    flags = {k: int(np.count_nonzero(v)) for k, v in (raw.get("flags") or {}).items()}
    bad_in = ~np.isfinite(rho)
    if state.u is not None and "u" in (model.needs | model.optional):
        bad_in |= ~np.isfinite(state.u)
    if np.any(bad_in):
        flags["non-finite input (rho or u)"] = int(np.count_nonzero(bad_in))
    out.flags = {k: v for k, v in flags.items() if v}
    if strict and out.flags:
        detail = "; ".join(f"{v} particle(s): {k}" for k, v in out.flags.items())
        raise StrictModeError(f"ieos={model.ieos}: {detail} (drop --strict to get NaN for these particles)")
    return out


def _numeric(x, name: str) -> np.ndarray:
    """float64 C-contiguous array of ``x``; a one-line error for None, text or ragged input."""
    if x is None:
        raise MissingInputError(f"{name} is required (an array of numbers), got None")
    try:
        arr = np.asarray(x, dtype=np.float64)
        return np.ascontiguousarray(arr) if arr.ndim else arr
    except (TypeError, ValueError):
        raise MissingInputError(f"{name} must be an array of numbers, got {type(x).__name__} "
                                f"{str(x)[:40]!r}") from None


def _optional_array(x, n: int, name: str):
    if x is None:
        return None
    arr = _numeric(x, name)
    if arr.ndim == 0:
        arr = np.full(n, float(arr))
    if arr.shape != (n,):
        raise MissingInputError(f"{name} must have shape ({n},), got {arr.shape}")
    return arr


def _check_needs(model: EOSModel, state: EOSState) -> None:
    missing = []
    if "u" in model.needs and state.u is None:
        missing.append("u (specific internal energy; the dump has none: an isothermal build?)")
    if "xyz" in model.needs and state.xyz is None:
        missing.append("xyz (particle positions)")
    if "sinks" in model.needs and state.sinks is None:
        missing.append("sinks (sink particle positions and masses)")
    if missing:
        raise MissingInputError(f"ieos={model.ieos} ({model.name}) needs {', '.join(missing)}")
