"""The library's front door: :func:`compute` evaluates one EOS on arrays of particles."""
from __future__ import annotations

import os
import threading
from collections.abc import Iterable, Mapping

import numpy as np
from numpy.typing import ArrayLike

try:  # numpy >= 1.25
    from numpy.exceptions import TooHardError as _TooHardError
except ImportError:  # pragma: no cover - numpy 1.23, 1.24
    from numpy import TooHardError as _TooHardError

from . import parallel
from .blocks import (  # noqa: F401 - the out= buffers and block helpers, importable from here
    DIAGNOSTICS,
    _cat,
    _merge_bookkeeping,
    _output_arrays,
    merge_results,
    output_buffers,
    params_slice,
    state_slice,
)
from .eos.registry import EOSModel, EOSState, get_model
from .errors import MissingInputError, ParameterError, StrictModeError, UnsupportedEOSError
from .evaluation import (  # noqa: F401 - the result, evaluate() and the shared flags, importable from here
    FLAG_NONFINITE_INPUT,
    FLAG_RHO_NEGATIVE,
    FLAG_RHO_ZERO,
    EOSResult,
    _nothing_to_flag,
    evaluate,
    flag_nonfinite_output,
)
from .params import Params, resolve
from .quantities import canonical_name, derived_outputs, dimensions, eos_outputs
from .units import Units


def default_quantities(model: EOSModel) -> tuple:
    """The EOS outputs the model yields (derived quantities only when asked for)."""
    return tuple(q for q in eos_outputs() if q in model.yields)


def normalise_quantities(model: EOSModel, quantities: Iterable[str] | str | None) -> tuple:
    """The outputs asked for, canonical names in order; a single string is one quantity."""
    if quantities is None:
        return default_quantities(model)
    if isinstance(quantities, str):
        quantities = [quantities]
    qs = []
    for q in quantities:
        q = canonical_name(q) or q
        if q not in dimensions():
            raise UnsupportedEOSError(f"unknown quantity {q!r}; choose from {', '.join(dimensions())}")
        if q in derived_outputs():
            from .eos.derived.spec import unavailable

            why = unavailable(q, model)
            if why:
                raise UnsupportedEOSError(why)
        elif q not in model.yields:
            raise UnsupportedEOSError(
                f"ieos={model.ieos} ({model.name}) does not yield {q}; it yields {', '.join(sorted(model.yields))}")
        if q not in qs:
            qs.append(q)
    return tuple(qs)


def compute(ieos: int, rho: ArrayLike, *, u: ArrayLike | None = None, xyz: ArrayLike | None = None,
            sinks: ArrayLike | None = None, params: Mapping | None = None,
            units: Mapping | Units | None = None, quantities: Iterable[str] | None = None,
            temperature: ArrayLike | None = None,
            header: Mapping | None = None, infile: Mapping | None = None, tables: str | os.PathLike | None = None,
            composition: Mapping | None = None, strict: bool = False,
            resolved: Params | None = None, threads: int | None = None,
            out: Mapping[str, np.ndarray] | None = None) -> EOSResult:
    """Evaluate Phantom's ``ieos`` on N particles.

    Parameters
    ----------
    ieos : int
        Phantom's equation-of-state number (``phantom-eos list-eos``); 3.0 and '3' are accepted.
    rho : array_like, shape (N,)
        The *gas* density, code units.
    u : array_like, shape (N,), optional
        Specific internal energy, code units (for the EOS that need it).
    xyz : array_like, shape (N, 3), optional
        Positions, code units (for the EOS with a spatial law).
    sinks : array_like, shape (nsink, 4), optional
        Sink particles' x, y, z, m, code units.
    params : mapping, optional
        Phantom parameter names (or aliases, e.g. ``gmw``) -> values: scalars, or (N,) arrays for
        per-particle mu, gamma, X, Z.  Resolved over ``infile``, ``header`` and Phantom's defaults.
    units : mapping or Units, optional
        ``{udist, umass, utime}`` in cgs (default: code units are cgs).
    quantities : iterable of str, optional
        The outputs wanted, by name or alias (default: every one the model yields).
    temperature : array_like, shape (N,), optional
        K: the initial guess of an iterative EOS, or the state temperature (ieos 16, 21).
    header, infile : mapping, optional
        A dump header and a parsed .in file to take parameters from (lower priority than ``params``).
    tables : str or path, optional
        Folder of the EOS's table files (tabulated ieos).
    composition : mapping, optional
        Per-particle abundances for the EOS that read them.
    strict : bool, default False
        Turn any flagged particle into an error, and refuse parameters of another ieos.
    resolved : Params, optional
        Parameters already resolved (skips the resolution).
    threads : int, optional
        Threads the particles are split over (default :func:`phantomeos_cli.parallel.compute_threads`:
        every core, except for the few-ns kernels the registry marks ``thread_split=False``); the
        results are identical for any count.
    out : mapping of str to ndarray, optional
        Arrays to write outputs into, ``{quantity: float64 (N,) C-contiguous writeable array}``
        (names or aliases of quantities asked for; any not given are allocated).  The result holds
        these very arrays.  Reusing them across calls avoids the kernel's page faults of fresh
        memory (first touch) on every call; see :func:`output_buffers`.

    Returns
    -------
    EOSResult
        ``{quantity: (N,) array}``: pressure and sound_speed in code units, temperature in K, gamma,
        mu; with the flags (``{reason: count}``), the resolved parameters, the density used and the
        units.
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
    extra_warnings = list(p.warnings) if own else []
    dest = _output_arrays(out, qs, n)
    nthreads = parallel.compute_threads(threads, model.thread_split)
    split = nthreads > 1 and n >= 2 * parallel.MIN_SPLIT
    nblocks = max(-(-n // BLOCK), nthreads if split else 1)
    if nblocks == 1 and not dest:
        res = evaluate(model, state, p, qs, extra_warnings=extra_warnings)
    else:
        res = evaluate_blocks(model, state, p, qs, parallel.split_range(n, nblocks), dest,
                              nthreads if split else 1, extra_warnings)
    if strict and res.flags:
        detail = "; ".join(f"{v} particle(s): {k}" for k, v in res.flags.items())
        raise StrictModeError(f"ieos={model.ieos}: {detail} (drop --strict to get NaN for these particles)")
    return res


#: particles per block of a compute() call: every array of a block is 1 MB (the L2 cache of a core; a
#: block's inputs, outputs and the kernel's temporaries, a few MB, stay in L3), and the same few block-sized
#: temporaries are reused by the allocator from block to block, where one call on the whole of N (at
#: N = 1e7, 80 MB per array) mapped and first-touched fresh pages for every array of every call.  Large
#: enough that the Python work per block (~30 us) is a few percent of the few-ns kernels' block.
BLOCK = 1 << 17


def evaluate_blocks(model: EOSModel, state: EOSState, p: Params, qs: tuple, bounds: list, dest: dict,
                    threads: int = 1, extra_warnings: Iterable[str] = ()) -> EOSResult:
    """:func:`evaluate` on consecutive particle ranges ``bounds`` (on ``threads`` threads), each range's
    outputs written into ``dest`` (allocated where a quantity is missing) as soon as it is done: only one
    block's temporaries live per thread.  Identical values to one evaluate() on everything (every
    particle's value depends on that particle alone)."""
    n = state.n
    dest = dict(dest)
    for q in qs:
        if q not in dest:
            dest[q] = np.empty(n, dtype=np.float64)

    lock = threading.Lock()
    # the kernels fill the destination in place, unless something after the kernel could still fail (a
    # derived quantity), which would leave a failed call's values in the caller's out= arrays
    direct = not any(q in derived_outputs() for q in qs) and _writable_in_place(dest, state, p)

    def one(r):
        a, b = r
        views = {q: dest[q][a:b] for q in qs} if direct else None
        res = evaluate(model, state_slice(state, a, b, views), params_slice(p, n, a, b), qs)
        for q in qs:
            if views is None or res[q] is not views[q]:  # (a kernel that wrote into the view: no copy)
                dest[q][a:b] = res[q]
            del res[q]  # (the block's arrays go back to the allocator now, for the next block)
        for name in DIAGNOSTICS:  # the solver's per-particle diagnostics, likewise
            v = getattr(res, name)
            if v is not None:
                with lock:
                    if name not in dest:
                        dest[name] = np.empty(n, dtype=v.dtype)
                dest[name][a:b] = v
                setattr(res, name, True)
        return res

    if threads > 1 and len(bounds) > 1:
        parts = parallel.map_ordered(one, bounds, threads)
    else:
        parts = [one(r) for r in bounds]
    res = EOSResult()
    for q in qs:
        res[q] = dest[q]
    res.ieos, res.units, res.params, res.model = model.ieos, state.units, p, model
    _merge_bookkeeping(res, parts, [b - a for a, b in bounds], diagnostics=False)
    for name in DIAGNOSTICS:
        setattr(res, name, dest.get(name) if all(getattr(r, name) is True for r in parts) else None)
    res.density = state.rho if state.rho is not None else _cat([r.density for r in parts])
    warnings = list(extra_warnings)
    for r in parts:
        warnings += [w for w in r.warnings if w not in warnings]
    res.warnings = warnings
    return res


def _writable_in_place(dest: dict, state: EOSState, p: Params) -> bool:
    """Whether the kernels may write into ``dest`` directly (EOSState.out): no destination overlaps an
    input (rho, u, positions, sinks, temperature, h, a per-particle parameter or composition) or another
    destination.  A destination that *is* an input (``out={"pressure": rho}``: the same elements) or
    another destination is filled as before, block by block from the kernel's own arrays, so that no
    input is overwritten before it is read.  One that overlaps an input or another destination only
    in part (a shifted view of the same buffer) is refused: a block's outputs would overwrite inputs of
    another block, on two threads in either order."""
    named = [(k, a) for k, a in (("rho", state.rho), ("u", state.u), ("xyz", state.xyz),
                                  ("temperature", state.temperature), ("h", state.h), ("x", state.x),
                                  ("y", state.y), ("z", state.z), ("sinks", state.sinks), ("itype", state.itype),
                                  ("massoftype", state.massoftype)) if isinstance(a, np.ndarray)]
    named += [(k, v) for k, v in p.values.items() if isinstance(v, np.ndarray)]
    named += [(f"composition[{k!r}]", v) for k, v in (state.extra.get("composition") or {}).items()
              if isinstance(v, np.ndarray)]
    outs = list(dest.items())
    direct = True
    for i, (q, a) in enumerate(outs):
        for k, b in named + [(f"out[{r!r}]", c) for r, c in outs[i + 1:]]:
            if not np.may_share_memory(a, b):
                continue
            if _same_elements(a, b):
                direct = False
                continue
            try:
                overlap = np.shares_memory(a, b, max_work=100_000)
            except _TooHardError:  # (undecided: filled from the kernel's arrays, as before)
                direct = False
                continue
            if overlap:
                raise ParameterError(f"out[{q!r}] overlaps {k} in part (a view of the same memory at another "
                                     f"offset or stride): give it an array of its own, or exactly that array")
    return direct


def _same_elements(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether ``a`` and ``b`` are views of exactly the same elements (start, shape, strides)."""
    return (a.__array_interface__["data"][0] == b.__array_interface__["data"][0] and a.shape == b.shape
            and a.strides == b.strides)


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
