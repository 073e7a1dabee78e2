"""The tabulated EOS (ieos 10 MESA, 15 Helmholtz, 16 Shen, 24 Stamatellos/Lombardi) against Phantom's
own numbers on small synthetic tables written in Phantom's formats.

tests/data/tabulated/eosNN.csv + .json hold the rows Phantom's equationofstate computed (commit
f68ddd74) after its own table readers read the synthetic tables; tests/data/make_tabulated_reference.py
made them and says how (tests/data/tabulated/README.md).  The tables are committed under
tests/data/tabulated/tables/ieosNN when small, else regenerated here by the same writer and held to
the sha256 of the table Phantom read (a different table would make the comparison meaningless).

Every row Phantom answered (status ok or ok_with_message) is compared at the model's stated
tolerance; where Phantom stopped (fatal) we return NaN.
"""
import hashlib
import importlib.util
import json

import numpy as np
import pytest
from phantom_reference import TABULATED, compare, describe, fatal_rows, load, run_reference

from phantomeos_cli.eos import get_model

TABULATED_IEOS = [10, 15, 16, 24]


@pytest.fixture(scope="module")
def table_dirs(tmp_path_factory):
    cache = {}

    def get(ieos):
        if ieos in cache:
            return cache[ieos]
        meta = json.loads((TABULATED / f"eos{ieos:02d}.json").read_text())
        shas = meta["tables"]["sha256"]
        committed = TABULATED / "tables" / f"ieos{ieos:02d}"
        if meta["tables"]["committed"]:
            d = committed
        else:
            spec = importlib.util.spec_from_file_location("make_tabulated_reference",
                                                          TABULATED.parent / "make_tabulated_reference.py")
            mk = importlib.util.module_from_spec(spec)
            spec.loader.exec_module(mk)
            d = tmp_path_factory.mktemp(f"tables{ieos:02d}")
            mk.write_tables(ieos, d)
        for name, sha in shas.items():
            got = hashlib.sha256((d / name).read_bytes()).hexdigest()
            assert got == sha, (f"{d / name}: sha256 {got} is not that of the table Phantom read ({sha}); the "
                                f"writer {meta['tables']['writer']} changed or differs on this platform")
        cache[ieos] = d
        return d

    return get


def _have(ieos):
    return (TABULATED / f"eos{ieos:02d}.csv").is_file()


def _skip_if_absent(ieos):
    if not _have(ieos):
        pytest.skip(f"tests/data/tabulated/eos{ieos:02d}.csv not made yet (tests/data/make_tabulated_reference.py "
                    f"run {ieos} --driver PATH, with a driver linked against Phantom's objects)")


@pytest.mark.parametrize("ieos", TABULATED_IEOS)
def test_matches_phantom_on_synthetic_tables(ieos, table_dirs):
    _skip_if_absent(ieos)
    rows, ours = run_reference(ieos, modes=(0,), tables=table_dirs(ieos))
    report = compare(rows, ours)
    assert report, "nothing compared"
    tol = get_model(ieos).tolerance
    for name, (err, i, count) in report.items():
        print(f"ieos {ieos} {name}: worst rel err {err:.3g} over {count} rows")
        assert err <= tol, f"ieos {ieos} {name}: rel err {err:.3g} at {describe(rows, i)}"


@pytest.mark.parametrize("ieos", TABULATED_IEOS)
def test_phantom_fatal_rows_are_nan(ieos, table_dirs):
    _skip_if_absent(ieos)
    rows, ours = run_reference(ieos, modes=(0,), tables=table_dirs(ieos))
    fatal = fatal_rows(rows)
    if not fatal.any():
        pytest.skip(f"Phantom stopped on no row of ieos {ieos}")
    assert np.all(np.isnan(ours["pressure"][fatal])), [describe(rows, i) for i in np.flatnonzero(fatal)]


@pytest.mark.parametrize("ieos", TABULATED_IEOS)
def test_grid_crosses_the_table_edges(ieos):
    """The rows are not all in the table: Phantom's own off-table warnings are among them."""
    _skip_if_absent(ieos)
    rows, _ = load(ieos)
    regimes = " ".join(rows["regime"])
    assert "in table" in regimes and ("below" in regimes or "above" in regimes)
    assert sum(s.startswith("ok") for s in rows["status"]) >= 50
