"""Results of a whole dump held in memory: :class:`DumpResult` (every chunk joined, :func:`join_chunks`)
and :class:`LazyDumpResult` (each quantity computed on first access, from one plan)."""
from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .api import EOSResult, merge_results
from .eos.registry import EOSModel
from .errors import DumpReadError
from .io.dump import Dump
from .params import Params
from .planning import DEFAULT_CHUNK, ChunkResult, Plan, plan

if TYPE_CHECKING:
    import pandas as pd


@dataclass
class DumpResult:
    """EOS values for a dump's gas particles, with everything needed to write and explain them."""

    dump: Dump
    ieos: int
    model: EOSModel
    result: EOSResult
    density: np.ndarray  # gas density used by the EOS, code units
    index: np.ndarray  # 1-based position in the dump of each row
    infile_path: Path | None
    warnings: list = field(default_factory=list)
    #: stored-vs-recomputed report ({quantity: {max_rel_diff, n_over, ...}}; see analysis/stored.py)
    stored: dict = field(default_factory=dict)
    #: extra root attributes for the HDF5 output (io.write_h5 writes each one)
    attrs: dict = field(default_factory=dict)
    #: particle masses of the rows (code units), for mass-weighted statistics
    mass: np.ndarray | None = None

    @property
    def params(self) -> Params:
        return self.result.params

    def to_frame(self, *, names: str = "short", system: str = "code", density: bool = True,
                 diagnostics: bool = False) -> pd.DataFrame:
        """A pandas DataFrame, one row per evaluated particle, labelled ``index - 1`` as sarracen labels
        the dump's rows (``sdf.join(dr.to_frame())``); columns rho, P, cs, T, ... (``names='long'``: the
        HDF5 dataset names) in ``system`` 'code' or 'cgs' units; see :func:`phantomeos_cli.io.frames.result_columns`."""
        from .io.frames import result_frame

        return result_frame(self, names=names, system=system, density=density, diagnostics=diagnostics)

    def with_units(self, system: str = "cgs") -> dict:
        """{name: unyt array} of density and every output (optional dependency unyt); see
        :func:`phantomeos_cli.unitful.with_units`."""
        from .unitful import with_units

        return with_units(self.result, self.density, self.dump.units, system=system)


def join_chunks(pl: Plan, parts: list[ChunkResult]) -> DumpResult:
    """The chunks' results of ``pl`` joined into whole arrays (in file order), with the plan's warnings,
    the stored-vs-recomputed report and the root attributes of an output."""
    parts = [p for p in parts if p.n] or parts[:1]
    if (not parts or sum(p.n for p in parts) == 0) and pl.selection is None:
        raise DumpReadError(f"{pl.dump.path}: no gas particles (itype 1 or 3 with h > 0) to compute an EOS for")
    if not parts:
        parts = [pl._empty(0)]
    res = merge_results([p.result for p in parts], pl.model, pl.dump.units, pl.params) if len(parts) > 1 \
        else parts[0].result
    warns = list(pl.warnings)
    warns += [w for w in res.warnings if w not in warns]
    cat = (lambda name: np.concatenate([getattr(p, name) for p in parts])) if len(parts) > 1 \
        else (lambda name: getattr(parts[0], name))
    if pl.selection is not None and res.density.size == 0:
        warns.append(f"the selection {pl.selection.text!r} matches no gas particle of {pl.dump.path.name}")
    dr = DumpResult(dump=pl.dump, ieos=pl.ieos, model=pl.model, result=res, density=res.density,
                    index=cat("index"), infile_path=pl.infile_path, warnings=warns, mass=cat("mass"))
    if pl.selection is not None:
        dr.attrs["selection"] = pl.selection.text
    if pl.temperature_start is not None:
        dr.attrs["temperature_start"] = pl.temperature_start
    if pl.stored_columns:
        from .analysis import stored

        rep = stored.StoredComparison()
        for p in parts:
            rep.update(p.stored, p.result, p.index)
        dr.stored = rep.report()
        if dr.stored:
            dr.attrs["stored_comparison"] = stored.to_json(dr.stored)
    return dr


class LazyDumpResult(Mapping):
    """EOS outputs of a dump, each computed on first access (``recompute(dump, lazy=True)``).

    Asking for one quantity evaluates that quantity alone (the model is told which quantities are
    wanted); for an iterative EOS (registry ``iterative``), whose outputs all come from the same
    solve, the first access computes every output together and the rest are reused.  ``density``
    and ``index`` come with the first evaluation.  Keyword arguments are those of
    :func:`~phantomeos_cli.pipeline.recompute_dump`; the dump is planned once."""

    def __init__(self, dump, **kwargs):
        kwargs.pop("quantities", None)
        self._chunk = kwargs.pop("chunk", DEFAULT_CHUNK)
        self._threads = kwargs.pop("threads", None)
        self._plan = plan(dump, **kwargs)  # the one plan: each evaluation narrows its quantities
        self._values: dict = {}
        self.evaluations: list = []  # the quantity sets evaluated, in order (what laziness saved)
        self._last = None

    def _evaluate(self, qs: tuple) -> DumpResult:
        """The quantities ``qs`` (a part of the plan's, in its order), from the plan made at the start."""
        pl = replace(self._plan, quantities=qs, stored_columns=[c for c in self._plan.stored_columns if c in qs])
        dr = join_chunks(pl, list(pl.results(self._chunk, self._threads)))
        self.evaluations.append(qs)
        self._values.update(dr.result)
        self._last = dr
        return dr

    @property
    def model(self) -> EOSModel:
        return self._plan.model

    def __iter__(self):
        return iter(self._plan.quantities)

    def __len__(self) -> int:
        return len(self._plan.quantities)

    def __getitem__(self, q: str):
        from .quantities import canonical_name

        name = canonical_name(q) or q
        if name not in self._plan.quantities:
            raise KeyError(q)
        if name not in self._values:
            self._evaluate(tuple(self._plan.quantities) if self.model.iterative else (name,))
        return self._values[name]

    def _ensure(self):
        if self._last is None:
            self[next(iter(self._plan.quantities))]
        return self._last

    @property
    def density(self) -> np.ndarray:
        return self._ensure().density

    @property
    def index(self) -> np.ndarray:
        return self._ensure().index

    def evaluated(self) -> DumpResult:
        """Every quantity, those not asked for yet computed together in one more pass: a
        :class:`DumpResult` (whose ``result`` holds the quantities in the plan's order)."""
        missing = tuple(q for q in self._plan.quantities if q not in self._values)
        if missing:
            self._evaluate(missing)
        dr = self._ensure()
        res = dr.result
        full = EOSResult({q: self._values[q] for q in self._plan.quantities})
        full.__dict__.update(res.__dict__)  # ieos, units, params, flags, ... of the last pass
        return replace(dr, result=full)

    def to_frame(self, **kwargs: Any) -> pd.DataFrame:
        """:meth:`DumpResult.to_frame` of :meth:`evaluated` (computes what is not computed yet)."""
        return self.evaluated().to_frame(**kwargs)

    def with_units(self, system: str = "cgs") -> dict:
        """:meth:`DumpResult.with_units` of :meth:`evaluated` (computes what is not computed yet)."""
        return self.evaluated().with_units(system=system)
