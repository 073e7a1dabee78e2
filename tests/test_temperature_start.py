"""Where an iterative EOS starts its temperature solve (issue 13: 'use the dump's stored temperature
as the starting guess when there is one, and say so'): the registry's ``temperature_input``, the
output's ``temperature_start`` attribute, ``info``'s line; ieos 12 reads no stored T (its solve
needs no guess) and gives the same values with or without one."""
import h5py
import numpy as np
import pytest
from click.testing import CliRunner
from test_hdf5_reader import write_current_layout

from phantomeos_cli.cli import cli
from phantomeos_cli.eos import get_model
from phantomeos_cli.eos.registry import register
from phantomeos_cli.pipeline import plan, recompute_dump, recompute_to_file


def _dump(tmp_path, ieos, *, stored_t, name):
    rng = np.random.default_rng(ieos)
    n = 300
    h = rng.uniform(0.5, 1.0, n)
    u = rng.uniform(1e-3, 1e-2, n)
    parts = {"u": u}
    if stored_t:
        parts["temperature"] = rng.uniform(3e3, 1e5, n)
    f = write_current_layout(tmp_path / name, xyz=rng.normal(size=(n, 3)), h=h, particles=parts,
                             massoftype=[1e-6], npartoftype=[n], ieos=np.int32(ieos), gamma=5 / 3)
    return f


def test_registry_roles_are_checked():
    assert get_model(12).temperature_input == "unused"
    assert get_model(20).temperature_input == "guess"
    assert get_model(2).temperature_input == ""
    with pytest.raises(ValueError, match="temperature_input"):
        register(999, "x", optional=("temperature",))  # takes T but says nothing of what it is
    with pytest.raises(ValueError, match="temperature_input"):
        register(999, "x", temperature_input="guess")  # says guess but takes no T


@pytest.mark.parametrize("stored", [True, False])
def test_ieos20_says_where_it_started(tmp_path, stored):
    f = _dump(tmp_path, 20, stored_t=stored, name="star_00001.h5")
    pl = plan(f, compare_stored=False)
    assert pl.use_temperature is stored
    assert "temperature" in pl.columns if stored else "temperature" not in pl.columns
    out = recompute_to_file(f, tmp_path / "o.h5").out
    with h5py.File(out) as h5:
        text = h5.attrs["temperature_start"]
    assert ("stored temperature" in text) is stored and ("own first guess" in text) is (not stored)
    res = CliRunner().invoke(cli, ["info", str(f)])
    assert res.exit_code == 0, res.output
    line = [ln for ln in res.output.splitlines() if ln.startswith("T start:")]
    assert len(line) == 1 and ("stored temperature" in line[0]) is stored


def test_ieos12_reads_no_stored_temperature_and_says_so(tmp_path):
    with_t = _dump(tmp_path, 12, stored_t=True, name="a_00001.h5")
    without = _dump(tmp_path, 12, stored_t=False, name="b_00001.h5")
    pl = plan(with_t, compare_stored=False)  # (by default the stored T is read to compare with)
    assert not pl.use_temperature and "temperature" not in pl.columns
    d1, d2 = recompute_dump(with_t), recompute_dump(without)
    assert "does not depend" in d1.attrs["temperature_start"]
    for q in ("pressure", "sound_speed", "temperature"):
        np.testing.assert_array_equal(d1.result[q], d2.result[q])
