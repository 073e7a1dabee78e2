"""The tabulated EOS (ieos 10 MESA, 15 Helmholtz, 16 Shen, 24 Stamatellos/Lombardi) against Phantom's
own numbers on small synthetic tables written in Phantom's formats.

tests/data/tabulated/eosNN.csv + .json hold the rows Phantom's equationofstate computed (commit
f68ddd74) after its own table readers read the synthetic tables; tests/data/make_tabulated_reference.py
made them and says how (tests/data/tabulated/README.md).  The tables are committed under
tests/data/tabulated/tables/ieosNN when small, else regenerated here by the same writer and held to
the sha256 of the table Phantom read (a different table would make the comparison meaningless).

Every row Phantom answered (status ok or ok_with_message) is compared at the model's stated
tolerance; where Phantom stopped (fatal) we return NaN.  ieos 16 only: where Phantom's Shen lookup
printed "Invalid ..." and returned (T >= 74.989 MeV) its P and cs are left unset (P = 0, cs whatever
was in memory): those rows are not compared but held to the decided behaviour (NaN, flagged).
"""
import hashlib
import importlib.util
import json

import numpy as np
import pytest
from phantom_reference import TABULATED, compare, describe, fatal_rows, load, run_reference

from phantomeos_cli.eos import get_model

TABULATED_IEOS = [10, 15, 16, 24]


def _unset(rows, ieos):
    """Rows where Phantom answered but left P and cs unset (ieos 16's 'Invalid ...' lookups)."""
    ok = np.char.startswith(np.array(rows["status"]).astype(str), "ok")
    if ieos != 16:
        return np.zeros(ok.size, bool)
    return ok & np.array(["Invalid" in m for m in rows["messages"]])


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
    from phantom_reference import reference_dir

    if _have(ieos) and reference_dir(ieos) != TABULATED:
        pytest.fail(f"{reference_dir(ieos)} has eos{ieos:02d}.csv (real tables?): it shadows tests/data/tabulated; "
                    "compare it in a test of its own")
    if not _have(ieos):
        pytest.skip(f"tests/data/tabulated/eos{ieos:02d}.csv not made yet (tests/data/make_tabulated_reference.py "
                    f"run {ieos} --driver PATH, with a driver linked against Phantom's objects)")


@pytest.mark.parametrize("ieos", TABULATED_IEOS)
def test_matches_phantom_on_synthetic_tables(ieos, table_dirs):
    _skip_if_absent(ieos)
    rows, ours = run_reference(ieos, modes=(0,), tables=table_dirs(ieos))
    report = compare(rows, ours, select=~_unset(rows, ieos))
    assert report, "nothing compared"
    tol = get_model(ieos).tolerance
    for name, (err, i, count) in report.items():
        print(f"ieos {ieos} {name}: worst rel err {err:.3g} over {count} rows")
        assert err <= tol, f"ieos {ieos} {name}: rel err {err:.3g} at {describe(rows, i)}"


@pytest.mark.parametrize("ieos", [15, 16, 24])
def test_phantom_fatal_rows_are_nan(ieos, table_dirs):
    """ieos 15: rho = 0 and T guess = 0 (Phantom stops); 16: 'Invalid density' then read(5,*) (with
    stdin at EOF Phantom stops); 24: u < 0 (fatal).  (Phantom stopped on no ieos 10 row.)"""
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


def test_shen_invalid_lookups_are_nan(table_dirs):
    """T >= 74.989 MeV: Phantom prints 'Invalid High Temperature' and leaves P and cs unset; we
    return NaN for P and cs there (decided behaviour, flagged)."""
    _skip_if_absent(16)
    rows, ours = run_reference(16, modes=(0,), tables=table_dirs(16))
    unset = _unset(rows, 16)
    assert unset.sum() >= 10
    assert np.all(np.isnan(ours["pressure"][unset])) and np.all(np.isnan(ours["sound_speed"][unset]))


@pytest.mark.xfail(strict=True, reason="ieos 16 at T >= 74.989 MeV: Phantom returns the temperature it was given "
                   "(tempi = eni) even though its P and cs are unset; phantom-eos returns NaN for T too")
def test_shen_invalid_lookups_keep_phantoms_temperature(table_dirs):
    _skip_if_absent(16)
    rows, ours = run_reference(16, modes=(0,), tables=table_dirs(16))
    unset = _unset(rows, 16)
    np.testing.assert_array_equal(ours["temperature"][unset], rows["temperature"][unset])
