"""Phantom's own derived quantities (../shared/reference/derived, see its README) against ours.

Two comparisons per file, on the rows with ``expectation = match``:

* ``kernel``: our kernels at Phantom's own temperature and pressure (the row's ``temperature`` and
  ``pressure_cgs``): this tests the derived routine alone, to round-off;
* ``compute``: :func:`phantomeos_cli.compute` from the row's rho, u (code units) with the row's
  parameters: our EOS's T (or P) feeds our routine, so the solver tolerance of the EOS enters.

Errors are relative, with an absolute floor where Phantom's values are rounding residue: fractions
``FRACTION_FLOOR`` (meta.json: "fractions near 0 need an absolute floor (~1e-12)"), e_rec
``1e-12 * e_rec_scale`` (the row's full-recombination energy).  Used by tests/test_derived.py and by
docs/make_validation.py (the validation page's table).
"""
from __future__ import annotations

import csv
from functools import cache

import numpy as np
from phantom_reference import SHARED

DERIVED = SHARED / "reference" / "derived"
FRACTION_FLOOR = 1e-12
#: what each file's comparison covers: {file: quantities}
FILES = {"entropy.csv": ("entropy",), "saha.csv": ("x_HII", "x_HeII", "x_HeIII"),
         "ieos20_ionisation.csv": ("x_H2", "x_HII", "x_HeII", "x_HeIII", "e_rec")}


def have() -> bool:
    return all((DERIVED / f).is_file() for f in FILES)


@cache
def load(name: str) -> dict:
    """{column: array (numeric) or list (text)} of the rows with expectation = match."""
    with open(DERIVED / name, newline="") as fh:
        rows = [r for r in csv.DictReader(fh) if r["expectation"] == "match"]
    out = {}
    for k in rows[0]:
        vals = [r[k] for r in rows]
        try:
            out[k] = np.array([float(v) if v != "" else np.nan for v in vals])
        except ValueError:
            out[k] = vals
    return out


def _groups(d: dict, keys: tuple):
    combos = sorted({tuple(d[k][i] for k in keys) for i in range(len(d["config"]))}, key=str)
    for c in combos:
        m = np.ones(len(d["config"]), dtype=bool)
        for k, v in zip(keys, c):
            m &= np.asarray(d[k]) == v
        yield c, m


def _err(ours, ref, floor) -> float:
    ours, ref = np.asarray(ours, dtype=float), np.asarray(ref, dtype=float)
    den = np.maximum(np.abs(ref), floor)
    return float(np.max(np.abs(ours - ref) / den)) if ref.size else 0.0


def _units(d, m):
    from phantomeos_cli.units import Units

    i = int(np.flatnonzero(m)[0])
    return Units(float(d["udist"][i]), float(d["umass"][i]), float(d["utime"][i]))


def compare(name: str, mode: str) -> dict:
    """{quantity: (worst error, rows)} for one file; mode 'kernel' or 'compute' (see the module doc)."""
    from phantomeos_cli import compute
    from phantomeos_cli.eos.derived import entropy, saha, xion

    d = load(name)
    worst: dict = {}

    def note(q, e, n):
        w, k = worst.get(q, (0.0, 0))
        worst[q] = (max(w, e), k + n)

    if name == "entropy.csv":
        for (ieos,), m in _groups(d, ("ieos",)):
            ient = 1 if ieos == 2 else 2
            if mode == "kernel":
                s = entropy.entropy(d["rho_cgs"][m], d["pressure_cgs"][m], d["mu"][m], ient)
                note("entropy", _err(s, d["entropy_cgs"][m], 0.0), int(m.sum()))
            else:
                for (_, g, mu), mm in _groups(d, ("config", "gamma", "mu")):
                    mm = mm & m
                    if not mm.any():
                        continue
                    params = {"mu": mu} if ieos == 12 else {"mu": mu, "gamma": g}
                    r = compute(int(ieos), d["rho"][mm], u=d["u"][mm], units=_units(d, mm), params=params,
                                quantities=["entropy"])
                    note("entropy", _err(r["entropy"], d["entropy"][mm], 0.0), int(mm.sum()))
    elif name == "saha.csv":
        Y = (1.0 - d["X"]) - d["Z"]
        if mode == "kernel":
            o = saha.ionisation_fraction(d["rho_cgs"], d["temperature"], d["X"], Y)
            for q in FILES[name]:
                note(q, _err(o[q], d[q], FRACTION_FLOOR), len(Y))
        else:
            for (_cfg,), m in _groups(d, ("config",)):
                i = int(np.flatnonzero(m)[0])
                ieos = int(d["ieos"][i])
                params = {"mu": d["mu"][i]} if ieos == 12 else {"mu": d["mu"][i], "gamma": d["gamma"][i]}
                r = compute(ieos, d["rho"][m], u=d["u"][m], units=_units(d, m), params=params,
                            composition={"X": d["X"][i], "Z": d["Z"][i]}, quantities=list(FILES[name]))
                for q in FILES[name]:
                    note(q, _err(r[q], d[q][m], FRACTION_FLOOR), int(m.sum()))
    else:
        for (_cfg,), m in _groups(d, ("config",)):
            i = int(np.flatnonzero(m)[0])
            X, Z, irec = d["X"][i], d["Z"][i], int(d["irecomb"][i])
            scale = d["e_rec_scale"][m]
            if mode == "kernel":
                o = xion.xion(d["rho_cgs"][m], d["temperature"][m], X, (1.0 - X) - Z, irec)
                o["e_rec"] = o["e_rec"] / _units(d, m).unit_ergg  # erg/g -> code units, as the file's e_rec
            else:
                o = compute(20, d["rho"][m], u=d["u"][m], units=_units(d, m),
                            params={"X": X, "Z": Z, "irecomb": irec, "mu": d["mu"][i]}, quantities=list(FILES[name]))
            for q in FILES[name]:
                floor = 1e-12 * scale if q == "e_rec" else FRACTION_FLOOR
                note(q, _err(o[q], d[q][m], floor), int(m.sum()))
    return worst
