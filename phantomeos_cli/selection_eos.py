"""Selections on what the EOS computes: ``--select 'T > 1e4'``, ``'x_HII > 0.5'``, ``'entropy < 1e8'``.

A name of a ``--select`` expression that is not a dump column nor one of the selection's derived
positions (R, r, m, rho, index, r_sinkN, R_sinkN) may be a quantity of the quantity table
(:mod:`phantomeos_cli.quantities`): an EOS output (``pressure``, ``temperature``, ``sound_speed``,
``gamma``, ``mu`` and their aliases ``P``, ``T``, ``cs``) or a derived quantity (``entropy``,
``x_HII``, ``beta_rad``, ``mach``, ...).  Its values are the recomputed ones, in code units (T in K,
fractions dimensionless, opacities cm^2/g), as written to the output.  A name the dump holds as a
column is that column (``temperature`` of a dump that stores T is the stored value; ``T``, its
alias, is the recomputed one).

Such a selection is split where it is a conjunction (``A and B and ...``, also ``&``): the terms
that need only dump columns are decided before the EOS, as every selection is (their columns read
first; the EOS inputs read and evaluated only where they keep rows), the rest after the EOS on the
rows the first part kept.  The quantities the second part names are computed for the selection
even when not asked for as outputs, and dropped after it (so ``-q pressure --select 'x_HII > 0.5'``
writes P alone).  An EOS that cannot give a named quantity is a one-line error naming why.  Flags
are counted on the selected particles only; a particle whose value is NaN fails the comparison (it
is not selected), as numpy compares NaN.

The mach number, h_over_r and toomre_q are measured from annuli of the gas the first part keeps
(the part after the EOS cannot decide which gas makes the disc: it needs those annuli).  A map's
automatic window is likewise the extent of the gas the first part keeps.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from .errors import ParameterError, PhantomEOSError, UnsupportedEOSError
from .selection import DERIVED as _POSITION_NAMES
from .selection import Selection

if TYPE_CHECKING:
    from .api import EOSResult
    from .eos.registry import EOSModel
    from .io.dump import Dump

#: node kinds whose value is true/false whatever their operands (a conjunction's term of another kind,
#: e.g. a bare number, is only true/false inside the conjunction: such a selection is not split)
_CONDITIONS = ("cmp", "range", "and", "or")


def quantity_names(selection: Selection, columns: set) -> dict:
    """{name as written: canonical quantity} of the names of ``selection`` that are quantities and
    not dump ``columns`` nor positions of the selection grammar."""
    from .quantities import QUANTITIES, canonical_name

    out = {}
    for n in selection.names:
        if n in columns or _POSITION_NAMES.match(n):
            continue
        q = canonical_name(n)
        if q is not None and QUANTITIES[q].source != "input":
            out[n] = q
    return out


def _terms(node: tuple) -> list:
    """The terms of a conjunction, nested ones flattened (``(A and B) and C`` -> A, B, C)."""
    if node[0] == "and":
        return [t for item in node[1] for t in _terms(item)]
    return [node]


def _names(node) -> set:
    if isinstance(node, tuple):
        if node and node[0] == "name":
            return {node[1]}
        return set().union(*(_names(x) for x in node[1:])) if len(node) > 1 else set()
    if isinstance(node, list):
        return set().union(*(_names(x) for x in node)) if node else set()
    return set()


def _is_condition(node: tuple) -> bool:
    return node[0] in _CONDITIONS or (node[0] == "prefix" and node[1][0] == "~")


def _part(selection: Selection, terms: list) -> Selection:
    """The conjunction of ``terms`` of ``selection`` (its text kept, for messages)."""
    tree = terms[0] if len(terms) == 1 else ("and", terms)
    return Selection(text=selection.text, tree=tree, names=_names(tree), uses_units=selection.uses_units)


@dataclass
class AfterEOS:
    """The part of a selection decided from EOS values (see the module docstring)."""

    #: the part decided before the EOS (dump columns only), or None: every gas particle goes to the EOS
    before: Selection | None
    #: the part decided after it
    after: Selection
    #: {name as written: canonical quantity} of the EOS values ``after`` uses
    names: dict

    @property
    def quantities(self) -> tuple:
        """The quantities the part after the EOS needs, in table order."""
        from .quantities import QUANTITIES

        need = set(self.names.values())
        return tuple(q for q in QUANTITIES if q in need)

    def evaluated(self, asked: tuple) -> tuple:
        """The quantities the EOS evaluates: those ``asked`` for, then the ones this part needs."""
        return tuple(asked) + tuple(q for q in self.quantities if q not in asked)

    @property
    def columns(self) -> set:
        """Dump columns the part after the EOS reads (beside the EOS values)."""
        return Selection(text=self.after.text, tree=self.after.tree,
                         names=self.after.names - set(self.names)).columns

    def mask(self, columns: dict, rows: np.ndarray, index: np.ndarray, result: EOSResult, sinks: np.ndarray | None,
             massoftype: np.ndarray, udist: float, hfact: float) -> np.ndarray:
        """Bool mask over ``rows`` (positions in the chunk whose file positions are ``index``) of the
        particles the part after the EOS keeps, from the chunk's ``columns`` and the EOS ``result``."""
        env = {k: np.asarray(columns[k])[rows] for k in self.columns if k in columns}
        env.update({n: result[q] for n, q in self.names.items()})
        return self.after.mask(env, index, sinks, massoftype, udist, hfact)

    def apply(self, plan: Any, c: dict, rows: np.ndarray, index: np.ndarray, res: EOSResult,
              itype: np.ndarray | None) -> tuple:
        """(result, rows, itype) of the rows a chunk's EOS ``res`` kept (``rows`` of the chunk's columns
        ``c``, file positions ``index``) that this part keeps; the quantities evaluated only for the
        selection dropped.  One-line errors name ``plan``'s dump."""
        d = plan.dump
        try:
            keep = self.mask(c, rows, index[rows], res, plan.sinks_all, d.massoftype(), d.units.udist,
                             float(d.header.get("hfact", float("nan"))))
        except PhantomEOSError as exc:
            raise (exc if str(d.path) in str(exc) else type(exc)(f"{d.path}: {exc}")) from None
        res = take(res, keep)
        for q in [q for q in res if q not in plan.quantities]:
            del res[q]
        return res, rows[keep], None if itype is None else itype[keep]


def split(selection: Selection, columns: set, model: EOSModel) -> tuple[Selection | None, AfterEOS | None]:
    """(the selection decided before the EOS or None, the part after it or None) for a dump with
    ``columns`` evaluated with ``model``; a one-line error for a quantity ``model`` cannot give."""
    names = quantity_names(selection, columns)
    if not names:
        return selection, None
    from .api import normalise_quantities

    for n in sorted(names):
        try:
            normalise_quantities(model, [names[n]])
        except UnsupportedEOSError as exc:
            raise ParameterError(f"--select uses {n!r}: {exc}") from None
    terms = _terms(selection.tree)
    before = [t for t in terms if not (_names(t) & set(names))]
    after = [t for t in terms if _names(t) & set(names)]
    if len(terms) == 1 or not all(_is_condition(t) for t in terms):
        return None, AfterEOS(None, selection, names)
    pre = _part(selection, before) if before else None
    post = _part(selection, after)
    return pre, AfterEOS(pre, post, names)


def prepare(select: str | Selection, dump: Dump, model: EOSModel) -> tuple:
    """(selection, before, after) of ``select`` (text or a Selection) for ``dump`` evaluated with
    ``model``: parsed, its names checked (:func:`check_names`), split at the EOS (:func:`split`)."""
    from .selection import parse

    selection = select if isinstance(select, Selection) else parse(select)
    cols = set(dump.source.dtypes)
    check_names(selection, cols, dump.nsink, str(dump.path), dump.units.udist)
    return (selection, *split(selection, cols, model))


def check_names(selection: Selection, columns: set, nsink: int, where: str, udist: float) -> None:
    """:meth:`Selection.check` for every name but the quantities (those are checked by :func:`split`)."""
    q = quantity_names(selection, columns)
    try:
        Selection(text=selection.text, tree=selection.tree, names=selection.names - set(q),
                  uses_units=selection.uses_units).check(columns, nsink, where, udist)
    except ParameterError as exc:
        msg = str(exc)
        if "unknown column" in msg:
            msg += "; EOS outputs and derived quantities (recomputed): P, T, cs, gamma, mu, entropy, x_HII, ... " \
                   "(phantom-eos list-eos)"
        raise ParameterError(msg) from None


def take(res: EOSResult, keep: np.ndarray) -> EOSResult:
    """The EOS result ``res`` of n particles cut to those ``keep`` marks (arrays, density, flags,
    solver diagnostics, per-particle extra outputs)."""
    from .api import EOSResult

    n = keep.shape[0]
    out = EOSResult({q: np.ascontiguousarray(v[keep]) for q, v in res.items()})
    out.__dict__.update(res.__dict__)
    out.density = res.density[keep] if res.density is not None else None
    out.flag_masks = {k: m[keep] for k, m in res.flag_masks.items() if m[keep].any()}
    out.flags = {k: int(np.count_nonzero(m)) for k, m in out.flag_masks.items()}
    for name in ("iterations", "converged"):
        v = getattr(res, name)
        if isinstance(v, np.ndarray) and v.shape == (n,):
            setattr(out, name, v[keep])
    out.extra = {k: (v[keep] if isinstance(v, np.ndarray) and v.shape[:1] == (n,) else v)
                 for k, v in res.extra.items()}
    return out
