"""compute()'s blocks: the ``out=`` buffers (:func:`output_buffers` and their checks), a state's and its
parameters' particle ranges, and the results of consecutive ranges joined into one."""
from __future__ import annotations

from collections.abc import Iterable, Mapping

import numpy as np

from .eos.registry import EOSModel, EOSState
from .errors import ParameterError
from .evaluation import EOSResult
from .params import Params
from .quantities import canonical_name
from .units import Units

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


def _cut_per_particle(v, n: int, a: int, b: int):
    """``v[a:b]`` when ``v`` is one value per particle (an (n,) array), else ``v`` itself (shared)."""
    return v[a:b] if isinstance(v, np.ndarray) and v.ndim == 1 and v.shape[0] == n else v


def state_slice(state: EOSState, a: int, b: int, out: dict | None = None) -> EOSState:
    """The particles [a, b) of a state (sinks, units and the rest shared); ``out``: the block's output
    destinations (EOSState.out)."""
    def cut(x):
        return None if x is None else x[a:b]
    extra = state.extra
    if extra.get("composition"):  # compute(composition=...): per-particle X, Z cut like the particles
        n = state.n
        extra = dict(extra, composition={k: _cut_per_particle(np.asarray(v) if np.ndim(v) else v, n, a, b)
                                         for k, v in extra["composition"].items()})
    return EOSState(rho=cut(state.rho), units=state.units, quantities=state.quantities, u=cut(state.u),
                    xyz=cut(state.xyz), sinks=state.sinks, temperature=cut(state.temperature), extra=extra,
                    h=cut(state.h), itype=cut(state.itype), massoftype=state.massoftype, hfact=state.hfact,
                    x=cut(state.x), y=cut(state.y), z=cut(state.z), out=out)


def params_slice(p: Params, n: int, a: int, b: int) -> Params:
    """Per-particle parameter arrays (mu, gamma, X, Z of length n) cut to [a, b); scalars shared."""
    vals = {k: _cut_per_particle(v, n, a, b) for k, v in p.values.items()}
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
