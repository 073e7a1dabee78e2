"""Comparing the EOS columns a dump stores (``pressure``, ``temperature``) with recomputed ones.

Phantom writes ``pressure`` (ieos 8, 12, 20, 23, ...) and ``temperature`` (12, 20, ...) into full
dumps for several non-ideal EOS.  They are not the same numbers as a recomputation from the dump:

* Phantom computed them from the float64 h it held in memory; the dump keeps h as float32, so rho
  from the stored h differs by ~1e-7 relative and P, T by ~1e-7 to 1e-6 (seen at t = 0);
* in dumps after the first step they come from the predictor (mid-step) evaluation of the last
  timestep, not from the final u written to the dump: up to ~3e-3 relative in the reference dumps.

So the comparison is a sanity check, not a validation.  :data:`STORED_RTOL` = 1e-2 sits above both
effects with margin (a few times the 3e-3 mid-step offset), so particles counted over it point to a
real disagreement: another ieos or different parameters (mu, gamma, X, Z) than the run used.  The
largest relative difference is always reported, so smaller mismatches stay visible.
"""
from __future__ import annotations

import json

import numpy as np

#: quantities Phantom may store in a dump and that we recompute
STORED_QUANTITIES = ("pressure", "temperature")

#: default tolerance on |recomputed - stored| / |stored| (see the module docstring for why 1e-2)
STORED_RTOL = 1e-2

EXPECTED_WHY = "Phantom stored them from float64 h (~1e-6) and, after step 1, mid-step (up to ~3e-3)"


class StoredComparison:
    """The stored-vs-recomputed report accumulated chunk by chunk (see :func:`compare_stored`)."""

    def __init__(self, rtol: float = STORED_RTOL):
        self.rtol = float(rtol)
        self._q: dict = {}

    def update(self, stored: dict, result, index, scale: dict | None = None, allow: dict | None = None) -> None:
        """``stored``: {quantity: stored values}; ``result``: {quantity: recomputed values}, same rows;
        ``index``: their 1-based dump positions; ``scale``: {quantity: (name, values)}, a floor under
        |stored| in the denominator (``check`` gives P the pressure scale rho cs^2, where P crosses
        zero); without it the difference is relative to |stored|.  ``allow``: {quantity: (name, values)},
        a per-particle allowance added to ``rtol`` (``check``: the pressure change one step may make)."""
        index = np.asarray(index)
        scale = scale or {}
        allow = allow or {}
        for q, sv in stored.items():
            if q not in result:
                continue
            sv = np.asarray(sv, dtype=np.float64)
            ours = np.asarray(result[q], dtype=np.float64)
            ok = np.isfinite(sv) & np.isfinite(ours)
            diff = np.abs(ours[ok] - sv[ok])
            den = np.abs(sv[ok])
            if q in scale:
                den = np.maximum(den, np.abs(np.asarray(scale[q][1], dtype=np.float64)[ok]))
            with np.errstate(divide="ignore", invalid="ignore"):
                rel = np.where(den > 0, diff / np.where(den > 0, den, 1.0), np.where(diff > 0, np.inf, 0.0))
            acc = self._q.setdefault(q, {"max_rel_diff": float("nan"), "n_over": 0, "n_compared": 0,
                                         "n_skipped": 0, "rtol": self.rtol, "worst_index": -1})
            if q in scale:
                acc["scale"] = f"max(|stored|, {scale[q][0]})"
            if rel.size:
                k = int(np.argmax(rel))
                if not (acc["max_rel_diff"] >= rel[k]):  # NaN start or a larger one
                    acc["max_rel_diff"], acc["worst_index"] = float(rel[k]), int(index[ok][k])
            tol = self.rtol
            if q in allow:
                extra = np.asarray(allow[q][1], dtype=np.float64)[ok]
                tol = self.rtol + extra
                acc["allowance"] = allow[q][0]
                if extra.size:
                    acc["max_allowance"] = max(acc.get("max_allowance", 0.0), float(extra.max()))
            acc["n_over"] += int(np.count_nonzero(rel > tol))
            acc["n_compared"] += int(rel.size)
            acc["n_skipped"] += int(np.count_nonzero(~ok))

    def report(self) -> dict:
        return {q: dict(r) for q, r in self._q.items()}


def compare_stored(dump, index, result, *, rtol: float = STORED_RTOL) -> dict:
    """{quantity: report} for each stored quantity that was also recomputed.

    ``index``: 1-based dump positions of the recomputed rows (a subset of ``dump.index``);
    ``result``: {quantity: array} recomputed, same rows.  A report has ``max_rel_diff`` (over
    particles where both values are finite; NaN if none), ``n_over`` (particles over ``rtol``),
    ``n_compared``, ``n_skipped`` (non-finite on either side), ``rtol`` and ``worst_index`` (1-based
    dump position of the largest difference, or -1).  Stored zeros: relative difference is 0 when
    the recomputed value is also 0, infinite otherwise.
    """
    present = [q for q in STORED_QUANTITIES if dump.has(q) and q in result]
    if not present:
        return {}
    rows = np.searchsorted(dump.index, index)
    if rows.size and (rows.max() >= dump.n or not np.array_equal(dump.index[rows], index)):
        raise ValueError("index is not a subset of the dump's particles")
    acc = StoredComparison(rtol)
    acc.update({q: np.asarray(dump.column(q), dtype=np.float64)[rows] for q in present}, result, index)
    return acc.report()


def to_json(report: dict) -> str:
    """JSON text for an HDF5 attribute (inf/nan as strings)."""

    def clean(v):
        if isinstance(v, float) and not np.isfinite(v):
            return str(v)
        return v

    return json.dumps({q: {k: clean(v) for k, v in r.items()} for q, r in report.items()}, sort_keys=True)


def summary_line(report: dict, ieos: int | None = None) -> str | None:
    """One line for a human: the numbers, and why small differences are expected (or a hint when
    particles exceed the tolerance, naming ``ieos``'s own parameters when it is given).  None when
    nothing was compared."""
    if not report:
        return None
    qs = list(report)
    rtol = max(r["rtol"] for r in report.values())
    diffs = ", ".join(f"{q} {report[q]['max_rel_diff']:.2g}" for q in qs)
    over = {q: report[q]["n_over"] for q in qs if report[q]["n_over"]}
    head = f"stored vs recomputed, max rel diff: {diffs}"
    if over:
        detail = ", ".join(f"{n} {q}" for q, n in over.items())
        names = "mu, gamma, X, Z"
        if ieos is not None:
            from ..eos.registry import get_model

            try:
                names = ", ".join(p.name for p in get_model(int(ieos)).parameters) or "none"
            except Exception:  # noqa: BLE001 - an unknown ieos: keep the generic advice
                pass
        return (f"{head}; {detail} particle value(s) differ by more than {rtol:g}: more than expected, "
                f"check ieos and its parameters ({names}) against the run")
    return f"{head} (all within {rtol:g}; expected: {EXPECTED_WHY})"
