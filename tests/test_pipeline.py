"""Dump-level rules: which particles get EOS values, gas density, ieos from .in vs header."""
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from phantomeos_cli.io.read import read_dump
from phantomeos_cli.pipeline import recompute_dump

SAMPLES = Path(__file__).resolve().parents[1] / "sample_dumps"


def _write(path, cols, **params):
    import sarracen

    base = {"file_identifier": "FT:Phantom:test: (hydro)", "ieos": np.int32(1), "hfact": 1.2, "massoftype": 1e-3,
            "gamma": 1.0, "RK2": 1.5e-2, "udist": 1.496e13, "umass": 1.9891e33, "utime": 5.0227e6, "umagfd": 1.0,
            "time": 0.0, "isink": np.int32(0), "qfacdisc": 0.75, "qfacdisc2": 0.75, "polyk2": 0.0, "cs_min": 0.0}
    base.update(params)
    sdf = sarracen.SarracenDataFrame(pd.DataFrame(cols), params=base)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sarracen.write_phantom(str(path), sdf)


def _cols(n, rng, **extra):
    c = {"x": rng.normal(size=n), "y": rng.normal(size=n), "z": rng.normal(size=n),
         "h": rng.uniform(0.1, 0.2, n).astype(np.float32)}
    c.update(extra)
    return c


def test_accreted_particles_are_skipped_and_index_kept(tmp_path):
    rng = np.random.default_rng(0)
    cols = _cols(50, rng)
    cols["h"][[3, 10, 11]] = -cols["h"][[3, 10, 11]]
    _write(tmp_path / "acc_00001", cols)
    dr = recompute_dump(tmp_path / "acc_00001", infile=False)
    assert dr.density.size == 47
    assert list(np.setdiff1d(np.arange(1, 51), dr.index)) == [4, 11, 12]
    h = cols["h"][dr.index - 1].astype(np.float64)
    np.testing.assert_allclose(dr.density, 1e-3 * (1.2 / h) ** 3, rtol=1e-15)


def test_types_dust_excluded_boundary_included(tmp_path):
    rng = np.random.default_rng(1)
    itype = np.array([1] * 20 + [3] * 5 + [7] * 10, dtype=np.int8)
    _write(tmp_path / "mix_00000", _cols(35, rng, itype=itype), npartoftype=np.int32(20),
           npartoftype_3=np.int32(5), npartoftype_7=np.int32(10), massoftype_3=2e-3, massoftype_7=5e-4,
           ntypes=np.int32(8))
    d = read_dump(tmp_path / "mix_00000")
    dr = recompute_dump(d, infile=False)
    assert dr.density.size == 25 and (dr.index == np.arange(1, 26)).all()
    h = d.columns["h"].astype(np.float64)
    np.testing.assert_allclose(dr.density[20:], 2e-3 * (1.2 / h[20:25]) ** 3, rtol=1e-15)  # own massoftype(3)


@pytest.mark.parametrize("ident,uses_dustfrac", [("(hydro+1dust)", True), ("(hydro+dust)", False)])
def test_dustfrac_only_in_one_fluid_dumps(tmp_path, ident, uses_dustfrac):
    rng = np.random.default_rng(2)
    df = np.full(30, 0.2)
    _write(tmp_path / "dust_00000", _cols(30, rng, dustfrac=df), file_identifier=f"FT:Phantom:test: {ident}")
    dr = recompute_dump(tmp_path / "dust_00000", infile=False)
    h = read_dump(tmp_path / "dust_00000").columns["h"].astype(np.float64)
    rho = 1e-3 * (1.2 / h) ** 3
    np.testing.assert_allclose(dr.density, rho * (0.8 if uses_dustfrac else 1.0), rtol=1e-15)
    np.testing.assert_allclose(dr.result["pressure"], 1e-2 * dr.density, rtol=1e-15)


def test_ieos_from_infile_wins_with_warning(tmp_path):
    rng = np.random.default_rng(3)
    _write(tmp_path / "run_00000", _cols(10, rng), ieos=np.int32(1))
    (tmp_path / "run.in").write_text("ieos = 11 ! zero pressure\nmu = 2.0\n")
    dr = recompute_dump(tmp_path / "run_00000")
    assert dr.ieos == 11 and dr.params.sources["ieos"] == ".in"
    assert any("ieos differs" in w for w in dr.warnings)
    dr = recompute_dump(tmp_path / "run_00000", overrides={"ieos": "1"})
    assert dr.ieos == 1 and dr.params.sources["ieos"] == "--set"
    assert np.allclose(dr.result["pressure"], 1e-2 * dr.density)


def test_no_infile_warns_and_uses_defaults(tmp_path):
    rng = np.random.default_rng(4)
    _write(tmp_path / "lone_00003", _cols(10, rng))
    dr = recompute_dump(tmp_path / "lone_00003")
    assert dr.params.sources["mu"] == "default" and dr.params.mu == 2.381
    assert any("no .in file" in w for w in dr.warnings)


def test_lazy_result_plans_the_dump_once_for_several_quantities(monkeypatch):
    """issue 18: LazyDumpResult planned three times for two quantities (once at the start, again in
    every evaluation); now each evaluation narrows the one plan, and the values are the eager ones."""
    import phantomeos_cli as pe
    from phantomeos_cli import results

    calls = []
    real = results.plan

    def counting(*a, **k):
        calls.append(1)
        return real(*a, **k)

    monkeypatch.setattr(results, "plan", counting)
    lazy = pe.recompute(SAMPLES / "disc_00000", lazy=True)
    t, p = lazy["temperature"], lazy["pressure"]
    assert len(calls) == 1 and lazy.evaluations == [("temperature",), ("pressure",)]
    full = pe.recompute(SAMPLES / "disc_00000")
    np.testing.assert_array_equal(t, full.result["temperature"])
    np.testing.assert_array_equal(p, full.result["pressure"])
    np.testing.assert_array_equal(lazy.density, full.density)
