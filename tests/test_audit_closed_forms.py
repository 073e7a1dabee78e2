"""Audit of the finished closed-form EOS modules and of the dump-level parameter logic against
Phantom's source (commit f68ddd7).  Expected values are derived here from Phantom's formulas and
its reading rules, never from the code under test."""
from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from phantomeos_cli.eos.registry import get_model
from phantomeos_cli.params import resolve
from phantomeos_cli.pipeline import density_from_h
from phantomeos_cli.reader import Dump
from phantomeos_cli.units import Units


def _dump(columns: dict, header: dict, sinks: dict | None = None) -> Dump:
    n = len(next(iter(columns.values())))
    return Dump(path=Path("synthetic_00000"), format="phantom", header=header, units=Units(),
                columns=columns, index=np.arange(1, n + 1), sinks=sinks or {})


# -- .in option names: Phantom's match_inopt_in_db compares tags exactly (case-sensitive) ----------

def test_infile_option_names_are_case_sensitive_as_in_phantom():
    # Phantom: trim(db(n)%tag) == trim(adjustl(tag)); 'MU' is not 'mu', so gmw keeps 2.381
    p = resolve(get_model(1), header={"RK2": 1.5e-3}, infile={"MU": "0.6"})
    assert p.mu == 2.381 and p.sources["mu"] == "default"
    p = resolve(get_model(1), header={"RK2": 1.5e-3}, infile={"mu": "0.6"})
    assert p.mu == 0.6 and p.sources["mu"] == ".in"
    # barotropic: 'Gamma1' is not read by read_options_eos_barotropic ('gamma1')
    p = resolve(get_model(8), header={"RK2": 1.5e-3}, infile={"Gamma1": "1.2"})
    assert p.gamma1 == 1.4


# -- one-fluid dust: cons2prim's gasfrac = 1 - sum(dustfrac(1:ndustsmall)) --------------------------

def test_one_fluid_gas_density_uses_only_the_small_grains():
    n = 4
    h = np.full(n, 0.1, dtype=np.float32)
    eps = [np.full(n, 0.01), np.full(n, 0.02), np.full(n, 0.3)]  # two small grains, one large
    cols = {"h": h, "dustfrac": eps[0], "dustfrac_2": eps[1], "dustfrac_3": eps[2]}
    hdr = {"hfact": 1.2, "massoftype": np.array([1e-3] + [0.0] * 7), "ndustsmall": 2, "ndustlarge": 1,
           "file_identifier": "FT:Phantom:2026.0.1: (hydro+1dust)"}
    d = _dump(cols, hdr)
    x = 1.2 / float(np.float32(0.1))
    rho = 1e-3 * (x * x * x)
    expected = rho * (1.0 - ((0.0 + 0.01) + 0.02))
    got = density_from_h(d, np.ones(n, bool))
    assert np.array_equal(got, np.full(n, expected))


def test_one_fluid_dustfrac_summed_in_file_order_with_ten_or_more_species():
    n = 3
    # round-off depends on the order: (0.1 + 0.3) + 0.7 != (0.1 + 0.7) + 0.3 in double
    fr = [np.full(n, 0.0) for _ in range(11)]
    fr[0][:], fr[1][:], fr[9][:] = 0.1, 0.3, 0.7
    cols = {"h": np.full(n, 0.1, dtype=np.float32), "dustfrac": fr[0]}
    for i in range(1, 11):
        cols[f"dustfrac_{i + 1}"] = fr[i]
    hdr = {"hfact": 1.2, "massoftype": np.array([1e-3] + [0.0] * 7), "ndustsmall": 11, "ndustlarge": 0,
           "file_identifier": "FT:Phantom:2026.0.1: (hydro+1dust)"}
    total = np.zeros(n)
    for f in fr:  # gfortran's sum(dustfrac(1:ndustsmall)): species 1, 2, ..., 11 in turn
        total = total + f
    x = 1.2 / float(np.float32(0.1))
    expected = 1e-3 * (x * x * x) * (1.0 - total)
    assert np.array_equal(density_from_h(_dump(cols, hdr), np.ones(n, bool)), expected)
