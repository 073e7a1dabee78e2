"""The phantom-eos command line, on copies of the sample dumps."""
import hashlib
import json
import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest
from click.testing import CliRunner

from phantomeos_cli.cli import cli
from phantomeos_cli.constants import Rg
from phantomeos_cli.eos.registry import unsupported_ieos

SAMPLES = Path(__file__).resolve().parents[1] / "sample_dumps"


@pytest.fixture
def run(tmp_path):
    for f in SAMPLES.iterdir():
        if f.suffix in ("", ".in"):
            shutil.copy(f, tmp_path / f.name)
    return tmp_path


def _sha(p):
    return hashlib.sha256(Path(p).read_bytes()).hexdigest()


def test_recompute_writes_layout_and_attrs(run):
    dump = run / "disc_00000"
    before = _sha(dump)
    res = CliRunner().invoke(cli, ["recompute", str(dump)])
    assert res.exit_code == 0, res.output
    out = run / "disc_00000.eos.h5"
    assert out.is_file() and _sha(dump) == before
    assert not list(run.glob("*.tmp"))  # the temporary file was renamed away
    with h5py.File(out) as f:
        for name in ("density", "pressure", "sound_speed", "temperature", "index"):
            assert f[name].shape == (3000,)
        for name in ("density", "pressure", "sound_speed", "temperature"):
            assert f[name].dtype == np.float64 and "units" in f[name].attrs and "unit_cgs" in f[name].attrs
        assert f.attrs["ieos"] == 3 and f.attrs["dump"] == "disc_00000"
        params = json.loads(f.attrs["parameters"])
        assert params["mu"] == {"value": 2.381, "source": ".in"}
        assert params["polyk"]["source"] == "header" and params["ieos"]["source"] == ".in"
        assert f.attrs["phantom_eos_version"]
        assert (f["index"][:] == np.arange(1, 3001)).all()
        # T = unit_velocity^2/Rg mu P/rho, checked by hand from the stored columns
        uv = f.attrs["udist"] / f.attrs["utime"]
        T = uv * uv / Rg * 2.381 * f["pressure"][:] / f["density"][:]
        np.testing.assert_allclose(f["temperature"][:], T, rtol=1e-13)
        assert f["pressure"].attrs["unit_cgs"] == pytest.approx(f.attrs["umass"] / (f.attrs["udist"] * f.attrs["utime"] ** 2))


def test_recompute_cgs_units(run):
    CliRunner().invoke(cli, ["recompute", str(run / "disc_00000"), "-o", str(run / "code.h5")])
    res = CliRunner().invoke(cli, ["recompute", str(run / "disc_00000"), "--units", "cgs", "-o", str(run / "cgs.h5")])
    assert res.exit_code == 0, res.output
    with h5py.File(run / "code.h5") as a, h5py.File(run / "cgs.h5") as b:
        fac = a["pressure"].attrs["unit_cgs"]
        np.testing.assert_allclose(b["pressure"][:], a["pressure"][:] * fac, rtol=1e-15)
        assert b["pressure"].attrs["units"] == "dyn/cm^2" and b["pressure"].attrs["unit_cgs"] == 1.0
        np.testing.assert_array_equal(b["temperature"][:], a["temperature"][:])


def test_batch_over_folder_and_quantities(run):
    out = run / "eos"
    res = CliRunner().invoke(cli, ["recompute", str(run), "-o", str(out), "-q", "temperature"])
    assert res.exit_code == 0, res.output
    names = sorted(p.name for p in out.iterdir())
    assert names == ["cbdisc_00000.eos.h5", "disc_00000.eos.h5", "phantom-eos-run.csv", "star_00000.eos.h5"]
    with h5py.File(out / "star_00000.eos.h5") as f:
        assert "temperature" in f and "pressure" not in f and f.attrs["ieos"] == 2


def test_set_overrides_infile(run):
    res = CliRunner().invoke(cli, ["recompute", str(run / "star_00000"), "--set", "mu=1.2", "-o", str(run / "a.h5")])
    assert res.exit_code == 0, res.output
    CliRunner().invoke(cli, ["recompute", str(run / "star_00000"), "-o", str(run / "b.h5")])
    with h5py.File(run / "a.h5") as a, h5py.File(run / "b.h5") as b:
        np.testing.assert_allclose(a["temperature"][:], b["temperature"][:] * 1.2 / 0.6, rtol=1e-14)
        assert json.loads(a.attrs["parameters"])["mu"]["source"] == "--set"


@pytest.mark.parametrize("args,msg", [
    (["recompute", "{run}/nothere_00001"], "no such file"),
    (["recompute", "{run}/disc.in"], "not a Phantom dump"),
    (["recompute", "{run}/disc_00000", "--set", f"ieos={unsupported_ieos()}"], "not a supported equation of state"),
    (["recompute", "{run}/disc_00000", "--set", "ieos=6", "--set", "isink=5"], "isink=5"),
    (["recompute", "{run}/star_00000", "--set", "ieos=14"], "needs sink particles"),
    (["recompute", "{run}/disc_00000", "--set", "bogus=1"], "bogus"),
    (["recompute", "{run}/disc_00000", "--infile", "{run}/none.in"], "not found"),
])
def test_errors_are_one_line_without_traceback(run, args, msg):
    res = CliRunner().invoke(cli, [a.format(run=run) for a in args])
    assert res.exit_code != 0
    assert msg in res.output
    assert "Traceback" not in res.output
    assert len(res.output.strip().splitlines()) == 1
    assert not isinstance(res.exception, Exception) or isinstance(res.exception, SystemExit)


def test_refuses_to_overwrite_input(run):
    dump = run / "disc_00000"
    before = _sha(dump)
    res = CliRunner().invoke(cli, ["recompute", str(dump), "-o", str(dump)])
    assert res.exit_code != 0 and "refusing to overwrite" in res.output
    assert _sha(dump) == before


def test_failed_write_leaves_no_partial_file(run, monkeypatch):
    import phantomeos_cli.io.write_h5 as output

    def boom(*a, **k):
        raise RuntimeError("disk full")

    monkeypatch.setattr(output, "_columns", boom)
    res = CliRunner().invoke(cli, ["recompute", str(run / "disc_00000")], catch_exceptions=False)
    assert res.exit_code == 1 and "disk full" in res.output and len(res.output.strip().splitlines()) == 1
    assert not list(run.glob("*.eos.h5")) and not list(run.glob(".*.tmp"))


def test_info_and_list(run):
    res = CliRunner().invoke(cli, ["info", str(run / "cbdisc_00000")])
    assert res.exit_code == 0, res.output
    assert "ieos:      14" in res.output and "sinks:     2" in res.output and "[.in]" in res.output
    res = CliRunner().invoke(cli, ["list-eos"])
    assert res.exit_code == 0 and "  3  locally isothermal" in res.output


def test_help_teaches():
    res = CliRunner().invoke(cli, ["recompute", "--help"])
    assert res.exit_code == 0 and "--set" in res.output and ".in" in res.output and "--units" in res.output


def test_strict_turns_flagged_particles_into_an_error(tmp_path):
    """u < 0 is fatal in Phantom: NaN + a warning by default, a one-line error with --strict."""
    import warnings as _w

    import pandas as pd
    import sarracen

    rng = np.random.default_rng(5)
    u = rng.uniform(0.1, 1.0, 20)
    u[[2, 7]] = -1.0
    params = {"file_identifier": "FT:Phantom:test: (hydro)", "ieos": np.int32(2), "hfact": 1.2, "massoftype": 1e-3,
              "gamma": 5 / 3, "RK2": 0.0, "udist": 1.0, "umass": 1.0, "utime": 1.0, "umagfd": 1.0, "time": 0.0}
    cols = {"x": rng.normal(size=20), "y": rng.normal(size=20), "z": rng.normal(size=20),
            "h": rng.uniform(0.1, 0.2, 20).astype(np.float32), "u": u}
    with _w.catch_warnings():
        _w.simplefilter("ignore")
        sarracen.write_phantom(str(tmp_path / "neg_00000"), sarracen.SarracenDataFrame(pd.DataFrame(cols), params=params))
    res = CliRunner().invoke(cli, ["recompute", str(tmp_path / "neg_00000"), "-o", str(tmp_path / "a.h5")])
    assert res.exit_code == 0 and "2 particle(s): u < 0" in res.output
    with h5py.File(tmp_path / "a.h5") as f:
        assert np.isnan(f["pressure"][:][[2, 7]]).all() and np.isfinite(np.delete(f["pressure"][:], [2, 7])).all()
        assert json.loads(f.attrs["flags"]) == {"u < 0 (Phantom stops: 'utherm < 0'); set to NaN": 2}
    res = CliRunner().invoke(cli, ["recompute", str(tmp_path / "neg_00000"), "--strict", "-o", str(tmp_path / "b.h5")])
    assert res.exit_code != 0 and "--strict" in res.output and "neg_00000" in res.output
    assert len(res.output.strip().splitlines()) == 1 and not (tmp_path / "b.h5").exists()


def test_batch_goes_on_past_a_bad_dump(run):
    (run / "broken_00001").write_bytes(b"\x00" * 7)
    out = run / "eos"
    res = CliRunner().invoke(cli, ["recompute", str(run), "-o", str(out)])
    assert res.exit_code == 1 and "Traceback" not in res.output
    assert "1 of 4 dumps failed (broken_00001)" in res.output and "broken_00001" in res.output
    assert sorted(p.name for p in out.iterdir()) == ["cbdisc_00000.eos.h5", "disc_00000.eos.h5", "phantom-eos-run.csv",
                                                     "star_00000.eos.h5"]
