"""Selections (issue 14): --select/--box parsed safely, the same rows as filtering a full recompute
(bit for bit) on native, HDF5 and multi-block dumps, empty selections valid, bad expressions one line,
and only the selection's columns read where it keeps nothing."""
import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest
from click.testing import CliRunner

from phantomeos_cli.cli import cli
from phantomeos_cli.errors import ParameterError
from phantomeos_cli.io import native
from phantomeos_cli.pipeline import recompute_dump, recompute_to_file
from phantomeos_cli.selection import box_expression, parse

SAMPLES = Path(__file__).resolve().parents[1] / "sample_dumps"
DATA = Path(__file__).resolve().parent / "data"
AU = 1.496e13


def _expected_mask(full, expr_fn):
    d = full.dump
    rows = np.searchsorted(d.index, full.index)
    cols = {c: np.asarray(d.column(c), dtype=np.float64)[rows] for c in ("x", "y", "z") if d.has(c)}
    return expr_fn(cols, full.index, d)


CASES = [
    ("R < 10", lambda c, i, d: np.hypot(c["x"], c["y"]) < 10),
    ("abs(z) < 0.1*R", lambda c, i, d: np.abs(c["z"]) < 0.1 * np.hypot(c["x"], c["y"])),
    ("index in 1000:2000", lambda c, i, d: (i >= 1000) & (i < 2000)),
    ("1 < r < 30 and not x > 0", lambda c, i, d: (np.sqrt(c["x"] ** 2 + c["y"] ** 2 + c["z"] ** 2) > 1)
     & (np.sqrt(c["x"] ** 2 + c["y"] ** 2 + c["z"] ** 2) < 30) & ~(c["x"] > 0)),
    ("r_sink1 < 5", lambda c, i, d: np.sqrt((c["x"] - d.sinks["x"][0]) ** 2 + (c["y"] - d.sinks["y"][0]) ** 2
                                            + (c["z"] - d.sinks["z"][0]) ** 2) < 5),
]


@pytest.mark.parametrize("expr,fn", CASES, ids=[c[0] for c in CASES])
@pytest.mark.parametrize("dump", [SAMPLES / "disc_00000", DATA / "mpidisc_ieos3" / "disc_00002"],
                         ids=["native", "mpi4"])
def test_selection_equals_filtered_full_recompute(dump, expr, fn):
    full = recompute_dump(dump)
    sel = recompute_dump(dump, select=expr, chunk=257)
    want = _expected_mask(full, fn)
    assert want.any() and not want.all()
    np.testing.assert_array_equal(sel.index, full.index[want])
    np.testing.assert_array_equal(sel.density, full.density[want])
    for q in full.result:
        np.testing.assert_array_equal(sel.result[q], full.result[q][want], err_msg=q)
    assert sel.attrs["selection"] == expr


def test_selection_on_hdf5_twin(tmp_path):
    from test_batch import _h5_twin

    twin = _h5_twin(SAMPLES / "star_00000", tmp_path / "star_00000.h5")
    shutil.copy(SAMPLES / "star.in", tmp_path / "star.in")
    full = recompute_dump(twin)
    sel = recompute_dump(twin, select="r < 0.5 and index in 10:2000")
    d = full.dump
    r = np.sqrt(sum(np.asarray(d.column(c), dtype=float) ** 2 for c in "xyz"))
    want = (r < 0.5) & (full.index >= 10) & (full.index < 2000)
    np.testing.assert_array_equal(sel.result["temperature"], full.result["temperature"][want])


def test_units_in_expressions():
    full = recompute_dump(SAMPLES / "disc_00000")
    a = recompute_dump(SAMPLES / "disc_00000", select="R < 10 au")
    b = recompute_dump(SAMPLES / "disc_00000", select=f"R < {10 * AU / full.dump.units.udist!r}")
    np.testing.assert_array_equal(a.index, b.index)
    c = recompute_dump(SAMPLES / "disc_00000", select="R < 1.496e14 cm")
    np.testing.assert_array_equal(a.index, c.index)


def test_box_shorthand():
    assert box_expression("0,1,-2,2") == "(0) <= x < (1) and (-2) <= y < (2)"
    full = recompute_dump(SAMPLES / "disc_00000")
    sel = recompute_dump(SAMPLES / "disc_00000", select=box_expression("-10,10,0,10au,-1,1"))
    d = full.dump
    x, y, z = (np.asarray(d.column(c), dtype=float) for c in "xyz")
    want = (x >= -10) & (x < 10) & (y >= 0) & (y < 10) & (z >= -1) & (z < 1)
    np.testing.assert_array_equal(sel.index, full.index[want])


def test_nothing_selected_gives_an_empty_valid_output(tmp_path):
    s = recompute_to_file(SAMPLES / "disc_00000", tmp_path / "e.h5", select="R > 1e9")
    assert s.n == 0 and any("matches no gas particle" in w for w in s.warnings)
    with h5py.File(tmp_path / "e.h5", "r") as f:
        assert f["pressure"].shape == (0,) and f.attrs["selection"] == "R > 1e9"


@pytest.mark.parametrize("expr,match", [
    ("__import__('os').system('true')", "not allowed"),
    ("R <", "not a valid expression"),
    ("Rr < 1", "unknown column 'Rr'"),
    ("x.real > 0", "not allowed"),
    ("x[0] > 1", "not allowed"),
    ("R + 1", "not a condition"),
    ("r_sink3 < 1", "sink 3 but the dump has 1"),
    ("'a' < x", "text is not allowed"),
])
def test_bad_expressions_are_one_line_errors(expr, match):
    with pytest.raises(ParameterError, match=match) as info:
        recompute_dump(SAMPLES / "disc_00000", select=expr)
    assert "\n" not in str(info.value)


def test_units_need_physical_units(tmp_path):
    with pytest.raises(ParameterError, match="units of 1"):
        _units_of_one(tmp_path)


def _units_of_one(tmp_path):
    import pandas as pd
    import sarracen

    df = pd.DataFrame({"x": [0.1, 0.2], "y": [0.0, 0.0], "z": [0.0, 0.0], "h": np.array([0.1, 0.1], np.float32),
                       "u": [1.0, 1.0]})
    params = {"massoftype": 1e-3, "hfact": 1.2, "ieos": np.int32(2), "gamma": 1.4, "RK2": 0.0, "udist": 1.0,
              "umass": 1.0, "utime": 1.0, "umagfd": 1.0}
    sarracen.write_phantom(str(tmp_path / "u1_00000"), sarracen.SarracenDataFrame(df, params=params))
    recompute_dump(tmp_path / "u1_00000", infile=False, select="r < 1 au")


def test_only_selection_columns_are_read_where_nothing_is_selected(monkeypatch, tmp_path):
    """index in 1:100 on a 2000-particle, 4-block dump with chunks of 100: the EOS inputs (x, y, z for
    ieos 3) are read for the first chunk only; every other chunk reads h only."""
    dump = DATA / "mpidisc_ieos3" / "disc_00000"
    reads = []
    real = native.read_array

    def spy(layout, rec, start=0, stop=None):
        if rec.n > 1:  # particle arrays (the sink block, read at open, has one row)
            reads.append((rec.tag, start, rec.n if stop is None else stop))
        return real(layout, rec, start, stop)

    monkeypatch.setattr(native, "read_array", spy)
    res = recompute_dump(dump, select="index in 1:100", chunk=100, threads=1)
    assert res.index.tolist() == list(range(1, 100))
    eos_reads = [r for r in reads if r[0] in ("x", "y", "z")]
    assert eos_reads and all(stop <= 100 for _, _, stop in eos_reads)
    assert {t for t, _, _ in reads} == {"h", "x", "y", "z"}


def test_cli_select_and_box(tmp_path):
    shutil.copy(SAMPLES / "disc_00000", tmp_path / "disc_00000")
    shutil.copy(SAMPLES / "disc.in", tmp_path / "disc.in")
    res = CliRunner().invoke(cli, ["recompute", str(tmp_path / "disc_00000"), "--select", "R < 10 au", "--box",
                                   "0,100,0,100"])
    assert res.exit_code == 0, res.output
    with h5py.File(tmp_path / "disc_00000.eos.h5", "r") as f:
        x = f["index"][()]
        assert 0 < x.size < 3000 and "R < 10 au" in f.attrs["selection"] and "<= x <" in f.attrs["selection"]
    line = [ln for ln in res.output.splitlines() if ln.startswith("disc_00000:")]
    assert len(line) == 1 and f"{x.size} of 3000 particles (selected by" in line[0] and "R < 10 au" in line[0]
    bad = CliRunner().invoke(cli, ["recompute", str(tmp_path / "disc_00000"), "--select", "open('x')"])
    assert bad.exit_code != 0 and "not allowed" in bad.output and len(bad.output.strip().splitlines()) == 1


def test_parse_names_and_columns():
    s = parse("abs(z) < 0.1*R and itype == 1 and r_sink2 < 3")
    assert s.names == {"z", "R", "itype", "r_sink2"} and s.columns == {"x", "y", "z", "itype"}
    assert s.sinks_needed() == 2


def test_lazy_quantities_compute_only_what_is_asked(monkeypatch):
    import dataclasses

    import phantomeos_cli as pe
    from phantomeos_cli.eos import registry

    seen = []
    m2 = registry.get_model(2)

    def spy(state, p):
        seen.append(set(state.quantities))
        return m2.func(state, p)

    monkeypatch.setitem(registry._REGISTRY, 2, dataclasses.replace(m2, func=spy))
    lazy = pe.recompute(SAMPLES / "star_00000", lazy=True)
    t = lazy["temperature"]
    assert seen == [{"temperature"}] and lazy.evaluations == [("temperature",)]
    full = pe.recompute(SAMPLES / "star_00000")
    np.testing.assert_array_equal(t, full.result["temperature"])
    lazy["T"]  # cached: no new evaluation
    assert lazy.evaluations == [("temperature",)]
    np.testing.assert_array_equal(lazy["pressure"], full.result["pressure"])
    assert lazy.evaluations == [("temperature",), ("pressure",)]


def test_lazy_result_to_frame_and_with_units_compute_the_rest_once():
    import pandas as pd

    import phantomeos_cli as pe

    lazy = pe.recompute(SAMPLES / "disc_00000", lazy=True)
    lazy["temperature"]
    frame = lazy.to_frame()
    rest = tuple(q for q in lazy if q != "temperature")
    assert lazy.evaluations == [("temperature",), rest]  # the rest in one pass
    full = pe.recompute(SAMPLES / "disc_00000")
    pd.testing.assert_frame_equal(frame, full.to_frame())
    lazy.to_frame()
    assert len(lazy.evaluations) == 2  # nothing left to compute
    P = lazy.with_units()["pressure"]
    np.testing.assert_array_equal(P.to("dyn/cm**2").value, full.with_units()["pressure"].to("dyn/cm**2").value)


def test_lazy_iterative_eos_computes_its_outputs_together(tmp_path):
    from phantom_reference import needs_shared, shared_dump

    import phantomeos_cli as pe

    src = shared_dump("star_ieos12/star_00002")
    if src is None:
        pytest.skip(needs_shared("../shared/dumps/star_ieos12/star_00002"))
    shutil.copy(src, tmp_path / "star_00002")
    shutil.copy(src.with_name("star.in"), tmp_path / "star.in")
    lazy = pe.recompute(tmp_path / "star_00002", lazy=True)
    lazy["temperature"]
    lazy["pressure"]
    lazy["gamma"]
    assert len(lazy.evaluations) == 1 and set(lazy.evaluations[0]) >= {"pressure", "temperature", "gamma"}


def test_map_evaluates_only_the_window_and_says_how_many(tmp_path, monkeypatch):
    """plot --kind map: the window's particles and those within 2h of it are the only ones given to the
    EOS (counted by a spy on the model), and the title/CLI line say how many of the dump's were used."""
    import dataclasses

    from phantomeos_cli.analysis.plots import plot
    from phantomeos_cli.eos import registry

    evaluated = []
    m3 = registry.get_model(3)

    def spy(state, p):
        evaluated.append(state.n)
        return m3.func(state, p)

    monkeypatch.setitem(registry._REGISTRY, 3, dataclasses.replace(m3, func=spy))
    png, info = plot(SAMPLES / "disc_00000", tmp_path / "m.png", kind="map", window=(0.0, 10.0, 0.0, 10.0),
                     size=(300, 240), dpi=50)
    from phantomeos_cli.io.read import read_dump

    d = read_dump(SAMPLES / "disc_00000")
    x, y, h = (np.asarray(d.column(c), dtype=float) for c in ("x", "y", "h"))
    want = (x >= -2 * h) & (x <= 10 + 2 * h) & (y >= -2 * h) & (y <= 10 + 2 * h)
    assert sum(evaluated) == info["n_evaluated"] == int(want.sum()) < 3000 and info["n_gas"] == 3000
    res = CliRunner().invoke(cli, ["plot", str(SAMPLES / "disc_00000"), "--kind", "map", "--box", "0,10au,0,10au",
                                   "-o", str(tmp_path / "m2.png"), "--size", "300x240", "--dpi", "50"])
    assert res.exit_code == 0, res.output
    assert f"of 3000 (EOS evaluated for the {int(want.sum())} within 2h of the window)" in res.output


def test_check_and_plot_take_the_same_selection(tmp_path):
    res = CliRunner().invoke(cli, ["check", str(SAMPLES / "disc_00000"), "--select", "R < 10 au", "--json"])
    assert res.exit_code == 0, res.output
    import json

    doc = json.loads(res.output)
    n_sel = int(recompute_dump(SAMPLES / "disc_00000", select="R < 10 au").index.size)
    assert doc["dumps"][0]["n_gas"] == n_sel
    out = CliRunner().invoke(cli, ["plot", str(SAMPLES / "disc_00000"), "--kind", "hist", "--select", "R < 10 au",
                                   "-o", str(tmp_path / "h.png"), "--size", "300x240", "--dpi", "50"])
    assert out.exit_code == 0 and f"{n_sel} particles shown" in out.output


def test_rho_is_a_selection_name_and_matches_the_recomputed_density():
    """'rho' is the SPH density m (hfact/|h|)^3 the EOS uses (code units): selecting on it keeps exactly the
    rows whose recomputed density passes the same test."""
    import phantomeos_cli as pe

    full = pe.recompute(SAMPLES / "star_00000")
    cut = float(np.median(full.density))
    sel = pe.recompute(SAMPLES / "star_00000", select=f"rho > {cut!r}")
    np.testing.assert_array_equal(sel.index, full.index[full.density > cut])
    np.testing.assert_array_equal(sel.result["temperature"], full.result["temperature"][full.density > cut])
    assert 0 < sel.index.size < full.index.size
