"""issue 18 item 1: one quantity table.  Every list of quantities is built from
quantities.QUANTITIES, so a quantity added there (and yielded by an EOS) is accepted by compute(),
``recompute -q``, ``plot -q`` and add_columns, and written with its dimension's units; and the
aliases work alike everywhere (``plot -q pres`` as ``recompute -q pres``)."""
import dataclasses
import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest
from click.testing import CliRunner

from phantomeos_cli import quantities
from phantomeos_cli.cli import cli
from phantomeos_cli.eos import registry

SAMPLES = Path(__file__).resolve().parents[1] / "sample_dumps"


@pytest.fixture
def star(tmp_path):
    shutil.copy(SAMPLES / "star_00000", tmp_path / "star_00000")
    shutil.copy(SAMPLES / "star.in", tmp_path / "star.in")
    return tmp_path / "star_00000"


@pytest.fixture
def vtest(monkeypatch):
    """A quantity 'vtest' (alias 'vt', a velocity: twice the sound speed) added to the table, and
    yielded by ieos 2 (the star sample's EOS)."""
    monkeypatch.setitem(quantities.QUANTITIES, "vtest",
                        quantities.Quantity("vtest", "velocity", ("vt",), "test speed", "v_t", short="vT",
                                            phantom_tag="vtest"))
    m2 = registry.get_model(2)

    def func(state, p):
        out = m2.func(dataclasses.replace(state, quantities=state.quantities | {"sound_speed"}), p)
        out["vtest"] = 2.0 * out["sound_speed"]
        return out

    monkeypatch.setitem(registry._REGISTRY, 2, dataclasses.replace(m2, func=func, yields=m2.yields | {"vtest"}))
    return m2


def test_a_quantity_added_to_the_table_is_accepted_everywhere(star, vtest, tmp_path):
    import phantomeos_cli as pe

    dr = pe.recompute(star, quantities=["vt"])
    assert list(dr.result) == ["vtest"]
    cs = pe.recompute(star, quantities=["cs"]).result["sound_speed"]
    np.testing.assert_array_equal(dr.result["vtest"], 2.0 * cs)
    assert registry.models_yielding("vtest") == [2]
    frame = pe.add_columns(star, "vt")
    np.testing.assert_array_equal(frame["vT"].to_numpy()[dr.index - 1], 2.0 * cs)

    out = tmp_path / "o.eos.h5"
    r = CliRunner().invoke(cli, ["recompute", str(star), "-q", "vt", "-o", str(out), "--units", "cgs"])
    assert r.exit_code == 0, r.output
    with h5py.File(out) as f:
        assert "vtest" in f and f["vtest"].attrs["units"] == "cm/s"
        np.testing.assert_allclose(f["vtest"][()], 2.0 * cs * dr.dump.units.udist / dr.dump.units.utime, rtol=1e-15)

    png = tmp_path / "v.png"
    r = CliRunner().invoke(cli, ["plot", str(star), "-q", "vt", "--kind", "hist", "-o", str(png)])
    assert r.exit_code == 0, r.output
    assert png.read_bytes()[:4] == b"\x89PNG"

    r = CliRunner().invoke(cli, ["recompute", str(star), "-q", "vt", "-o", str(tmp_path / "c.eos"), "--format", "phantom"])
    assert r.exit_code == 0, r.output
    from phantomeos_cli.io.read import read_dump

    np.testing.assert_allclose(read_dump(tmp_path / "c.eos").column("vtest")[dr.index - 1], 2.0 * cs, rtol=1e-6)


def test_plot_takes_the_aliases_recompute_takes(star, tmp_path):
    """`recompute -q pres` worked and `plot -q pres` was refused (click.Choice of four names)."""
    r = CliRunner().invoke(cli, ["recompute", str(star), "-q", "pres", "-o", str(tmp_path / "p.eos.h5")])
    assert r.exit_code == 0, r.output
    png = tmp_path / "p.png"
    r = CliRunner().invoke(cli, ["plot", str(star), "-q", "pres", "--kind", "hist", "-o", str(png)])
    assert r.exit_code == 0, r.output
    assert png.is_file()
    r = CliRunner().invoke(cli, ["plot", str(star), "-q", "nonsense"])
    assert r.exit_code != 0 and "not a quantity a plot shows" in r.output and "pressure (P, pres)" in r.output


def test_every_list_of_quantities_comes_from_the_table():
    from phantomeos_cli.analysis.plot_style import PLOT_QUANTITIES
    from phantomeos_cli.history import HISTORY_QUANTITIES
    from phantomeos_cli.io.frames import _column_name
    from phantomeos_cli.io.write_native import tags_for

    q = quantities.QUANTITIES
    assert set(PLOT_QUANTITIES) == {n for n in q if q[n].plottable}
    assert HISTORY_QUANTITIES == {n: q[n].history for n in ("temperature", "pressure", "sound_speed")}
    assert [_column_name(n, "short") for n in ("density", "pressure", "sound_speed", "temperature", "mu")] == \
        ["rho", "P", "cs", "T", "mu"]
    assert tags_for(["sound_speed", "pressure"], {"pressure"}) == {"sound_speed": "csound", "pressure": "pressure_eos"}
    for m in registry.all_models().values():
        assert m.yields <= set(quantities.eos_outputs()), m.ieos
