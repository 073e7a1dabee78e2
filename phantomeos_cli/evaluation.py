"""One model on one validated state: :class:`EOSResult` and :func:`evaluate` (P from P/rho, the outputs asked
for, derived quantities, and the flags every EOS shares).  :func:`phantomeos_cli.api.compute` validates the
arrays and calls it, once or per block."""
from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from .eos.registry import EOSModel, EOSState
from .errors import UnsupportedEOSError
from .params import Params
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

        need = derived_spec.base_needs(derived, model)
        helpers = tuple(q for q in eos_outputs() if q in need and q in model.yields and q not in qs)
        state = replace(state, quantities=frozenset(q for q in qs if q not in derived) | frozenset(helpers))
    inputs = state.read_only()  # one compiled specialisation whoever made the arrays (EOSState.read_only)
    with np.errstate(all="ignore"):
        raw = model.func(inputs, p)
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
        values, dflags, dwarns = derived_spec.evaluate(derived, model, inputs, p, out, raw, rho)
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
