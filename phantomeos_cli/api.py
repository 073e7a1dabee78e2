"""The library's front door: :func:`compute` evaluates one EOS on arrays of particles."""
from __future__ import annotations

import os
import threading
from collections.abc import Iterable, Mapping

import numpy as np
from numpy.typing import ArrayLike

from . import parallel
from .eos.registry import EOSModel, EOSState, get_model
from .errors import MissingInputError, ParameterError, StrictModeError, UnsupportedEOSError
from .params import Params, resolve
from .quantities import canonical_name, derived_outputs, dimensions, eos_outputs
from .units import Units


class EOSResult(dict):
    """dict of output arrays (code units, T in K) with the run's bookkeeping as attributes.

    ``ieos``: the equation of state evaluated; ``units``: the :class:`~phantomeos_cli.units.Units`
    the arrays are in (code units of that system; temperature in K), see :meth:`unit_of`;
    ``params``: the resolved :class:`~phantomeos_cli.params.Params` (``params.ignored``: names given
    that this ieos does not use); ``flag_masks``: {reason: bool mask}; ``flags``: {reason: count} of
    particles that got NaN where Phantom stops or has no value; ``iterations``/``converged``:
    per-particle solver diagnostics for iterative EOS (None otherwise); ``extra``: additional
    model outputs (e.g. opacities) not among the standard quantities.
    """

    ieos: int
    units: Units
    density: np.ndarray
    params: Params
    flags: dict
    flag_masks: dict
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

        return code_unit_text(dimensions()[canonical_name(quantity) or quantity])

    def with_units(self, system: str = "cgs") -> dict:
        """{name: unyt array} of density and every output, in ``system`` 'cgs' (the factors of the
        HDF5 output's ``unit_cgs``) or 'code' (a registry with the dump's code_length/mass/time);
        needs unyt (``pip install 'phantom-eos[units]'``).  See :mod:`phantomeos_cli.unitful`."""
        from .unitful import with_units

        return with_units(self, system=system)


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


#: per-particle solver diagnostics compute()'s ``out=`` may also hold (integer and bool arrays)
DIAGNOSTICS = ("iterations", "converged")


def output_buffers(quantities: Iterable[str], n: int, diagnostics: bool = False) -> dict:
    """``{quantity: np.empty(n)}`` for compute()'s ``out=`` (canonical names), with ``iterations``
    (int64) and ``converged`` (bool) when ``diagnostics`` (iterative EOS): allocate once, reuse for
    every call of that size (a streamed recompute, a time loop)."""
    bufs = {canonical_name(q) or q: np.empty(n, dtype=np.float64) for q in quantities}
    if diagnostics:
        bufs["iterations"] = np.empty(n, dtype=np.int64)
        bufs["converged"] = np.empty(n, dtype=bool)
    return bufs


def _output_arrays(out: Mapping | None, qs: tuple, n: int) -> dict:
    """compute()'s ``out=`` checked: {canonical quantity: array}, each float64, (n,), C-contiguous and
    writeable, each a quantity asked for; a one-line error otherwise."""
    if out is None:
        return {}
    if not isinstance(out, Mapping):
        raise ParameterError(f"out must be a mapping of quantity names to arrays, not {type(out).__name__}")
    dest = {}
    for name, arr in out.items():
        if name in DIAGNOSTICS:
            kind = "b" if name == "converged" else "iu"
            if not (isinstance(arr, np.ndarray) and arr.dtype.kind in kind and arr.shape == (n,)
                    and arr.flags.c_contiguous and arr.flags.writeable):
                raise ParameterError(f"out[{name!r}] must be a writeable C-contiguous "
                                     f"{'bool' if kind == 'b' else 'integer'} array of shape ({n},)")
            dest[name] = arr
            continue
        q = canonical_name(name) or name
        if q not in qs:
            raise ParameterError(f"out[{name!r}]: not one of the quantities computed ({', '.join(qs)})")
        if not (isinstance(arr, np.ndarray) and arr.dtype == np.float64 and arr.shape == (n,)
                and arr.flags.c_contiguous and arr.flags.writeable):
            raise ParameterError(f"out[{name!r}] must be a writeable C-contiguous float64 array of shape ({n},); "
                                 f"got {getattr(arr, 'dtype', type(arr).__name__)} {getattr(arr, 'shape', '')}"
                                 f" (make it with phantomeos_cli.api.output_buffers)")
        dest[q] = arr
    return dest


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

    def one(r):
        a, b = r
        res = evaluate(model, state_slice(state, a, b), params_slice(p, n, a, b), qs)
        for q in qs:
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


def _cat(vals: list):
    return None if any(v is None for v in vals) else np.concatenate(vals)


def _merge_bookkeeping(out: EOSResult, parts: list, sizes: list, diagnostics: bool = True) -> None:
    """(iterations, converged,) extra outputs and flags of consecutive parts, joined into ``out``."""
    if diagnostics:
        out.iterations, out.converged = _cat([r.iterations for r in parts]), _cat([r.converged for r in parts])
    out.extra = {k: np.concatenate([r.extra[k] for r in parts]) if np.ndim(parts[0].extra[k]) else parts[0].extra[k]
                 for k in parts[0].extra}
    reasons = list(dict.fromkeys(k for r in parts for k in r.flag_masks))
    out.flag_masks = {k: np.concatenate([r.flag_masks.get(k, np.zeros(sz, dtype=bool)) for r, sz in zip(parts, sizes)])
                      for k in reasons}
    out.flags = {k: int(sum(r.flags.get(k, 0) for r in parts)) for k in reasons}


#: reasons compute() itself adds to the model's flags (the same for every EOS)
FLAG_NONFINITE_INPUT = "non-finite input (rho or u)"
FLAG_RHO_NEGATIVE = "rho < 0: no physical gas state; every output NaN"
FLAG_RHO_ZERO = "rho = 0: no gas (Phantom's value kept where it is finite, e.g. P = 0 for isothermal EOS)"


def flag_nonfinite_output(q: str) -> str:
    return (f"non-finite {q} from finite inputs without a model reason (over/underflow: the input lies "
            f"outside the range the EOS can represent)")


def evaluate(model: EOSModel, state: EOSState, p: Params, qs: tuple, *,
             extra_warnings: Iterable[str] = ()) -> EOSResult:
    """Run ``model`` on a validated state and package an :class:`EOSResult`: pressure from P/rho,
    the outputs asked for, and flags.  Besides the model's own flags, the same rules for every EOS:
    non-finite rho or u is flagged; rho < 0 gives NaN outputs and a flag; rho = 0 is flagged (Phantom's
    value kept where finite); any other non-finite output is flagged as such, so that every NaN or inf
    in a result is counted under some reason."""
    # numpy's overflow/invalid warnings are not printed (two lines of file:line noise per chunk on the
    # command line): every non-finite value they announce is flagged below, with a reason
    derived = tuple(q for q in qs if q in derived_outputs())
    helpers: tuple = ()  # EOS outputs computed only for the derived quantities
    if derived:
        from dataclasses import replace

        from .eos.derived import spec as derived_spec

        helpers = tuple(q for q in eos_outputs() if q in derived_spec.base_needs(derived) and q in model.yields
                        and q not in qs)
        state = replace(state, quantities=frozenset(q for q in qs if q not in derived) | frozenset(helpers))
    with np.errstate(all="ignore"):
        raw = model.func(state, p)
    rho = state.rho if state.rho is not None else np.asarray(raw["density"], dtype=np.float64)
    n = rho.shape[0]
    out = EOSResult()
    masks = {k: np.asarray(v, dtype=bool) for k, v in (raw.get("flags") or {}).items()}
    for q in tuple(q for q in qs if q not in derived) + helpers:
        if q == "pressure":
            if "pressure" in raw:
                arr = raw["pressure"]
            else:
                with np.errstate(over="ignore", invalid="ignore"):
                    arr = raw["ponrho"] * rho
        elif q in raw:
            arr = raw[q]
        else:
            raise UnsupportedEOSError(f"ieos={model.ieos} ({model.name}) did not produce {q}")
        arr = np.asarray(arr, dtype=np.float64)
        if arr.shape != (n,) or not arr.flags.writeable:
            arr = np.broadcast_to(arr, (n,)).copy()
        out[q] = arr
    if derived:
        values, dflags, dwarns = derived_spec.evaluate(derived, model, state, p, out, raw, rho)
        for q in helpers:
            del out[q]
        ordered = {q: (values[q] if q in values else out[q]) for q in qs}
        out.clear()
        out.update(ordered)
        for k, m in dflags.items():
            masks[k] = masks[k] | m if k in masks else m
        raw = dict(raw, warnings=list(raw.get("warnings") or ()) + [w for w in dwarns
                                                                     if w not in (raw.get("warnings") or ())])
    u_in = state.u if state.u is not None and "u" in (model.needs | model.optional) else None
    if not _nothing_to_flag(masks, rho, u_in, out, raw.get("nothing_to_flag") is True and not derived):
        # (else the rules below would add nothing and change nothing)
        covered = np.zeros(n, dtype=bool)  # particles some reason already accounts for
        for m in masks.values():
            covered |= np.broadcast_to(m, (n,))

        def add(reason, mask):
            mask = mask & ~covered
            if mask.any():
                masks[reason] = mask
                covered[mask] = True

        bad_in = ~np.isfinite(rho)
        if u_in is not None:
            bad_in |= ~np.isfinite(u_in)
        add(FLAG_NONFINITE_INPUT, bad_in)
        with np.errstate(invalid="ignore"):
            neg = rho < 0.0
        if neg.any():
            for arr in out.values():
                arr[neg] = np.nan
            add(FLAG_RHO_NEGATIVE, neg)
        add(FLAG_RHO_ZERO, rho == 0.0)
        for q, arr in out.items():
            bad = ~np.isfinite(arr)
            if bad.any():
                add(flag_nonfinite_output(q), bad)
    out.ieos = model.ieos
    out.units = state.units
    out.params = p
    out.model = model
    out.iterations = raw.get("iterations")
    out.converged = raw.get("converged")
    eos_names = eos_outputs()  # an extra output asked as a derived quantity (kappa_bar) is in ``out``
    out.extra = {k: v for k, v in raw.items()
                 if k not in eos_names and k not in out
                 and k not in ("ponrho", "pressure", "flags", "iterations", "converged", "warnings", "density",
                               "nothing_to_flag")}
    out.density = rho
    out.warnings = list(extra_warnings) + list(raw.get("warnings") or ())
    out.flag_masks = {k: m for k, m in masks.items() if m.any()}
    out.flags = {k: int(np.count_nonzero(m)) for k, m in out.flag_masks.items()}
    return out


def _nothing_to_flag(masks: dict, rho: np.ndarray, u, out: dict, model_says_so: bool = False) -> bool:
    """True when evaluate's generic rules would add no reason and change no value: no model mask is set,
    rho is finite and > 0, u (if it counts) is finite, every output is finite.  One compiled pass per
    array (no temporaries), instead of the rules' several numpy passes, for the common case of a clean
    chunk; no pass at all when the model's own kernel checked the same in its pass (it returns
    ``nothing_to_flag`` = True: every particle with finite rho > 0, finite u where it reads u, finite
    outputs, no flag)."""
    from .eos.common import count_nonfinite, count_not_positive_finite

    if any(np.any(m) for m in masks.values()):
        return False
    if model_says_so:
        return True
    if rho.dtype != np.float64 or (u is not None and np.asarray(u).dtype != np.float64):
        return False
    if count_not_positive_finite(rho, u if u is not None else rho[:0], u is not None):
        return False
    return all(arr.dtype == np.float64 and not count_nonfinite(arr) for arr in out.values())


def state_slice(state: EOSState, a: int, b: int) -> EOSState:
    """The particles [a, b) of a state (sinks, units and the rest shared)."""
    def cut(x):
        return None if x is None else x[a:b]
    return EOSState(rho=cut(state.rho), units=state.units, quantities=state.quantities, u=cut(state.u),
                    xyz=cut(state.xyz), sinks=state.sinks, temperature=cut(state.temperature), extra=state.extra,
                    h=cut(state.h), itype=cut(state.itype), massoftype=state.massoftype, hfact=state.hfact,
                    x=cut(state.x), y=cut(state.y), z=cut(state.z))


def params_slice(p: Params, n: int, a: int, b: int) -> Params:
    """Per-particle parameter arrays (mu, gamma, X, Z of length n) cut to [a, b); scalars shared."""
    vals = {k: (v[a:b] if isinstance(v, np.ndarray) and v.ndim == 1 and v.shape[0] == n else v)
            for k, v in p.values.items()}
    return Params(values=vals, sources=p.sources, warnings=p.warnings, ignored=p.ignored)


def merge_results(parts: list, model: EOSModel, units: Units, p: Params) -> EOSResult:
    """One EOSResult from the results of consecutive particle ranges (in order)."""
    out = EOSResult()
    for q in parts[0]:
        out[q] = np.concatenate([r[q] for r in parts])
    out.ieos, out.units, out.params, out.model = model.ieos, units, p, model
    out.density = _cat([r.density for r in parts])
    warnings: list = []
    for r in parts:
        warnings += [w for w in r.warnings if w not in warnings]
    out.warnings = warnings
    _merge_bookkeeping(out, parts, [len(r[next(iter(r))]) if len(r) else 0 for r in parts])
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
