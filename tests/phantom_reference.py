"""Access to Phantom's own reference numbers: ``../shared`` when it is beside the project root (the
full data), else the compact in-repo copy ``tests/data/reference`` (a subset made from ../shared by
tests/data/make_reference_subset.py, see its README.md), so a fresh clone still compares with Phantom.

``reference/eosNN.csv`` holds rows of inputs and Phantom's outputs per configuration; ``eosNN.json``
the configuration's parameters.  :func:`run_reference` evaluates our model on every row of one ieos,
grouped by (config, mode), and :func:`compare` reports the worst relative error per output column.
Each ieos is looked up in ../shared/reference first, then in tests/data/reference (which also holds
the Phantom values on synthetic tables for the tabulated ieos 10, 15, 16, 24 that ../shared lacks).

Mapping of Phantom's modes (see the reference README):
* mode 1: per-row gamma_in, mu_in, X_local, Z_local are passed as per-particle parameters;
* mode 0 and 3: the module values (the config's namelist, else Phantom's defaults);
* mode 2: no u is passed.
temp_in (K; -1 = "no guess") is passed as the temperature input.
"""
from __future__ import annotations

import csv
import json
import math
import os
from functools import cache
from pathlib import Path

import numpy as np

from phantomeos_cli import compute
from phantomeos_cli.eos import get_model
from phantomeos_cli.units import Units

PROJECT_ROOT = Path(__file__).resolve().parents[1]
SHARED = Path(os.environ.get("PHANTOM_EOS_SHARED", PROJECT_ROOT.parent / "shared"))
#: the full data (absent on a fresh clone)
SHARED_REFERENCE = SHARED / "reference"
#: whole real dumps with Phantom's per-particle values (absent on a fresh clone)
DUMPS = SHARED / "dumps"
#: the in-repo copy: a subset of SHARED_REFERENCE and of the dumps' per-particle values
IN_REPO = PROJECT_ROOT / "tests" / "data" / "reference"
#: Phantom's values for the tabulated ieos 10, 15, 16, 24 on synthetic tables (tests/data/make_tabulated_reference.py)
TABULATED = PROJECT_ROOT / "tests" / "data" / "tabulated"
#: where the per-particle reference values come from: all of them in ../shared/dumps, else the subset
DUMP_REFERENCE = DUMPS if DUMPS.is_dir() else IN_REPO / "dumps"
#: kept for callers that name the folder: the full data when present, else the in-repo subset
REFERENCE = SHARED_REFERENCE if SHARED_REFERENCE.is_dir() else IN_REPO

#: what ../shared is and where it comes from, for skip reasons
SHARED_ORIGIN = ("../shared is the project's validation folder beside the checkout (reference/ grids made with "
                 "Phantom's Fortran EOS at commit f68ddd74, dumps/ real Phantom dumps with Phantom's per-particle "
                 "values; /work/shared on the project machine, or point PHANTOM_EOS_SHARED at a copy); "
                 "see tests/data/reference/README.md")


def shared_dump(rel: str) -> Path | None:
    """A real dump ``case/name`` from ../shared/dumps, else its in-repo copy (only a few are copied
    whole, see tests/data/make_reference_subset.py WHOLE_DUMPS), else None."""
    for base in (DUMPS, IN_REPO / "dumps"):
        if (base / rel).is_file():
            return base / rel
    return None


def needs_shared(what: str) -> str:
    """A skip reason naming what is missing and where it comes from."""
    return f"needs {what}, not in the repo: {SHARED_ORIGIN}"

#: Phantom module-variable names in the namelist -> our parameter names
ALIASES = {"gmw": "mu", "X_in": "X", "Z_in": "Z", "lomfile": "eos_file"}
#: driver-only keys, never parameters
DRIVER_KEYS = {"ieos", "udist_in", "umass_in", "nsinks", "sinks"}
NUMERIC = ("mode", "rho", "x", "y", "z", "u", "temp_in", "gamma_in", "mu_in", "X_local", "Z_local",
           "ponrho", "spsound", "temperature", "pressure", "gamma_out", "mu_out")
#: reference column -> our output name
OUTPUT_COLUMNS = {"pressure": "pressure", "spsound": "sound_speed", "temperature": "temperature",
                  "gamma_out": "gamma", "mu_out": "mu"}


def reference_dir(ieos: int) -> Path | None:
    """The folder holding eosNN.csv: REFERENCE (a caller may point it elsewhere, as
    docs/make_validation.py does), then ../shared/reference (full), then the in-repo subset."""
    for d in dict.fromkeys((REFERENCE, SHARED_REFERENCE, IN_REPO, TABULATED)):
        if (d / f"eos{ieos:02d}.csv").is_file():
            return d
    return None


def reference_source(ieos: int) -> str:
    d = reference_dir(ieos)
    if d is None:
        return "none"
    return {SHARED_REFERENCE: "../shared (full)", TABULATED: "tests/data/tabulated (in-repo)"}.get(
        d, "tests/data/reference (in-repo subset)")


def have_reference(ieos: int | None = None) -> bool:
    if ieos is None:
        return SHARED_REFERENCE.is_dir() or IN_REPO.is_dir()
    return reference_dir(ieos) is not None


def missing_reference(ieos: int) -> str:
    return (f"no eos{ieos:02d}.csv in ../shared/reference nor tests/data/reference "
            "(run tests/data/make_reference_subset.py with ../shared present)")


def _num(s: str) -> float:
    if s == "" or s is None:
        return math.nan
    return float(s)


@cache
def load(ieos: int):
    """(rows: dict column -> array or list, meta: dict) for eosNN."""
    d = reference_dir(ieos)
    if d is None:
        raise FileNotFoundError(missing_reference(ieos))
    with open(d / f"eos{ieos:02d}.csv", newline="") as fh:
        recs = list(csv.DictReader(fh))
    meta = json.loads((d / f"eos{ieos:02d}.json").read_text())
    cols = {}
    for k in recs[0].keys():
        if k in NUMERIC:
            cols[k] = np.array([_num(r[k]) for r in recs])
            cols[k + "__blank"] = np.array([r[k] == "" for r in recs])
        else:
            cols[k] = [r[k] for r in recs]
    cols["mode"] = cols["mode"].astype(int)
    return cols, meta


def config_params(meta: dict, config: str, ieos: int) -> dict:
    """The config's namelist as our parameter names, restricted to what the model reads."""
    model = get_model(ieos)
    names = set(model.param_names())
    nl = meta["configs"][config]["namelist_parameters_set_before_init_eos"]
    defaults = meta.get("phantom_module_defaults_not_overridden_unless_in_namelist", {}).get("driver_defaults", {})
    out = {}
    for k, v in list(defaults.items()) + list(nl.items()):
        if k in DRIVER_KEYS:
            continue
        name = ALIASES.get(k, k)
        if name in names:
            out[name] = v
    return out


def config_units(meta: dict, config: str) -> Units:
    h = meta["configs"][config]["driver_header_after_init_eos"]
    return Units(h["udist"], h["umass"], h["utime"])


def config_sinks(meta: dict, config: str):
    nl = meta["configs"][config]["namelist_parameters_set_before_init_eos"]
    if "sinks" not in nl:
        return np.zeros((0, 4))
    return np.array([s[:4] for s in nl["sinks"]], dtype=float).reshape(-1, 4)


def run_reference(ieos: int, *, modes=(0, 1, 2, 3), extra_params=None, **compute_kwargs):
    """Evaluate ieos on every reference row; returns (rows, ours: dict name -> array, flagged mask).

    ``extra_params(meta, config) -> dict`` can add parameters the namelist does not hold."""
    rows, meta = load(ieos)
    model = get_model(ieos)
    n = len(rows["config"])
    ours = {name: np.full(n, np.nan) for name in OUTPUT_COLUMNS.values()}
    config_arr = np.array(rows["config"])
    for config in dict.fromkeys(rows["config"]):
        params0 = config_params(meta, config, ieos)
        if extra_params is not None:
            params0.update(extra_params(meta, config))
        units = config_units(meta, config)
        sinks = config_sinks(meta, config)
        for mode in modes:
            sel = np.flatnonzero((config_arr == config) & (rows["mode"] == mode))
            if sel.size == 0:
                continue
            params = dict(params0)
            if mode == 1:
                for col, name in (("gamma_in", "gamma"), ("mu_in", "mu"), ("X_local", "X"), ("Z_local", "Z")):
                    if name in model.param_names():
                        params[name] = rows[col][sel]
            xyz = np.column_stack([rows["x"][sel], rows["y"][sel], rows["z"][sel]])
            u = None if mode == 2 else rows["u"][sel]
            kw = dict(compute_kwargs)
            res = compute(ieos, rows["rho"][sel], u=u, xyz=xyz, sinks=sinks, params=params, units=units,
                          temperature=rows["temp_in"][sel], **kw)
            for name, arr in res.items():
                ours[name][sel] = arr
    return rows, ours


def relative_error(ours: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """|a-b|/max(|a|,|b|); 0 where equal (incl. both inf of one sign); inf where nan/inf disagree."""
    a = np.asarray(ours, dtype=float)
    b = np.asarray(ref, dtype=float)
    err = np.zeros_like(a)
    both_nan = np.isnan(a) & np.isnan(b)
    equal = (a == b) | both_nan
    finite = np.isfinite(a) & np.isfinite(b) & ~equal
    with np.errstate(invalid="ignore", divide="ignore"):
        err[finite] = np.abs(a[finite] - b[finite]) / np.maximum(np.abs(a[finite]), np.abs(b[finite]))
    mismatch = ~equal & ~finite
    err[mismatch] = np.inf
    return err


def compare(rows, ours, *, select=None, columns=None) -> dict:
    """Worst relative error per output column over rows Phantom answered (status ok*), skipping
    blank reference cells and quantities we did not compute.

    Returns {name: (worst_error, row_index_of_worst, rows_compared)}."""
    status = np.array(rows["status"]).astype(str)
    ok = np.char.startswith(status, "ok")
    if select is not None:
        ok = ok & select
    report = {}
    for col, name in OUTPUT_COLUMNS.items():
        if columns is not None and name not in columns:
            continue
        if name not in ours or np.all(np.isnan(ours[name])):
            continue
        have = ok & ~rows[col + "__blank"]
        err = relative_error(ours[name][have], rows[col][have])
        if err.size:
            i = int(np.argmax(err))
            report[name] = (float(err[i]), int(np.flatnonzero(have)[i]), int(err.size))
    return report


def describe(rows, i: int) -> str:
    """One row's identification and inputs, for assertion messages."""
    keys = ("config", "case_id", "regime", "mode", "rho", "x", "y", "z", "u", "temp_in", "status")
    return ", ".join(f"{k}={rows[k][i]}" for k in keys)


def fatal_rows(rows) -> np.ndarray:
    status = np.array(rows["status"])
    return np.char.startswith(status.astype(str), "fatal")
