"""recompute --format phantom (a native dump with the EOS arrays added) and --format h5 (default)."""
import shutil
import warnings
from pathlib import Path

import h5py
import numpy as np
import pytest
from click.testing import CliRunner
from phantom_reference import needs_shared, shared_dump

from phantomeos_cli.cli import cli
from phantomeos_cli.errors import PhantomEOSError
from phantomeos_cli.io.write_native import write_phantom_dump
from phantomeos_cli.pipeline import recompute_dump

SAMPLES = Path(__file__).resolve().parents[1] / "sample_dumps"


def _sarracen(path):
    import sarracen

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = sarracen.read_phantom(str(path), separate_types="sinks", ignore_inactive=False)
    return (res[0], res[1]) if isinstance(res, list) else (res, None)


def _copy(src: Path, dst: Path) -> Path:
    """Copy a dump and its .in file into tmp_path (never write next to reference data)."""
    shutil.copy(src, dst / src.name)
    for inf in src.parent.glob("*.in"):
        shutil.copy(inf, dst / inf.name)
    return dst / src.name


def _check_read_back(orig: Path, new: Path, dr, tags):
    a, sa = _sarracen(orig)
    b, sb = _sarracen(new)
    file_cols = [c for c in a.columns if c != "mass"]  # sarracen's derived mass column comes last
    assert [c for c in b.columns if c != "mass"] == file_cols + list(tags.values())
    for c in a.columns:
        assert b[c].dtype == a[c].dtype
        np.testing.assert_array_equal(b[c].to_numpy(), a[c].to_numpy(), err_msg=c)
    assert b.params == a.params
    if sa is not None:
        for c in sa.columns:
            np.testing.assert_array_equal(sb[c].to_numpy(), sa[c].to_numpy())
    rows = dr.index - 1
    for q, tag in tags.items():
        col = b[tag].to_numpy()
        assert col.dtype == np.float64
        np.testing.assert_array_equal(col[rows], dr.result[q])
        others = np.setdiff1d(np.arange(len(col)), rows)
        assert np.isnan(col[others]).all()


@pytest.mark.parametrize("name", ["disc_00000", "cbdisc_00000", "star_00000"])
def test_phantom_format_reads_back_in_sarracen(tmp_path, name):
    src = _copy(SAMPLES / name, tmp_path)
    before = src.read_bytes()
    res = CliRunner().invoke(cli, ["recompute", str(src), "--format", "phantom"])
    assert res.exit_code == 0, res.output
    out = tmp_path / (name + ".eos")
    assert out.is_file() and src.read_bytes() == before
    assert not list(tmp_path.glob(".*.tmp"))
    dr = recompute_dump(src)
    _check_read_back(src, out, dr, {"pressure": "pressure", "sound_speed": "csound", "temperature": "temperature"})
    # the rest of the file is the input byte for byte: only the real*8 count and the new arrays differ
    new = out.read_bytes()
    assert len(new) == len(before) + 3 * (8 + 16 + 8 + 8 * 3000)


def test_read_back_by_our_reader_and_recomputable(tmp_path):
    src = _copy(SAMPLES / "star_00000", tmp_path)
    out, tags = write_phantom_dump(recompute_dump(src), tmp_path / "star2_00000")
    assert out.name == "star2_00000"
    again = recompute_dump(out)
    np.testing.assert_array_equal(again.result["pressure"], np.asarray(again.dump.column("pressure")))
    assert again.stored["pressure"]["max_rel_diff"] == 0.0


@pytest.mark.parametrize("case,name", [("disc_ieos6_isink1", "disc_00002"), ("shock_ieos2", "shock_00002"),
                                       ("dustydisc1f_ieos3", "disc_00002"), ("star_ieos12", "star_00002")])
def test_real_dumps(tmp_path, case, name):
    whole = shared_dump(f"{case}/{name}")
    if whole is None:
        pytest.skip(needs_shared(f"../shared/dumps/{case}/{name}"))
    src = _copy(whole, tmp_path)
    dr = recompute_dump(src)
    out, tags = write_phantom_dump(dr, tmp_path / (name + ".eos"))
    if case == "star_ieos12":  # Phantom stored pressure and temperature: ours get a suffix
        assert tags["pressure"] == "pressure_eos" and tags["temperature"] == "temperature_eos"
    _check_read_back(src, out, dr, tags)
    if case == "disc_ieos6_isink1":  # 6 accreted particles: NaN rows, all 2000 kept
        b, _ = _sarracen(out)
        assert len(b) == 2000 and np.isnan(b["pressure"].to_numpy()).sum() == 6


def test_phantom_format_refusals(tmp_path):
    src = _copy(SAMPLES / "disc_00000", tmp_path)
    dr = recompute_dump(src)
    with pytest.raises(PhantomEOSError, match="refusing to overwrite"):
        write_phantom_dump(dr, src)
    with pytest.raises(PhantomEOSError, match="code units"):
        write_phantom_dump(dr, tmp_path / "x.eos", system="cgs")
    res = CliRunner().invoke(cli, ["recompute", str(src), "--format", "phantom", "--units", "cgs"])
    assert res.exit_code != 0 and "code units" in res.output and "Traceback" not in res.output
    h5 = tmp_path / "disc_00000.h5"
    with h5py.File(h5, "w") as f:  # an HDF5 dump cannot be extended as a native one
        g = f.create_group("header")
        g["hfact"], g["massoftype"], g["RK2"], g["ieos"] = 1.2, np.array([1e-5]), 1.5, np.int32(1)
        p = f.create_group("particles")
        p["xyz"], p["h"] = np.zeros((3, 3)), np.ones(3, np.float32)
    res = CliRunner().invoke(cli, ["recompute", str(h5), "--format", "phantom", "--infile", str(tmp_path / "disc.in")])
    assert res.exit_code != 0 and "HDF5" in res.output and "--format h5" in res.output
    assert not (tmp_path / "disc_00000.h5.eos").exists()


def test_failed_phantom_write_leaves_nothing(tmp_path, monkeypatch):
    import phantomeos_cli.io.write_native as op

    src = _copy(SAMPLES / "disc_00000", tmp_path)

    def boom(*a, **k):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(op, "_write_segments", boom)
    res = CliRunner().invoke(cli, ["recompute", str(src), "--format", "phantom"])
    assert res.exit_code != 0 and "No space" in res.output
    assert not list(tmp_path.glob("*.eos")) and not list(tmp_path.glob(".*.tmp"))


def test_h5_stays_default_and_batch_phantom(tmp_path):
    for n in ("disc_00000", "star_00000"):
        _copy(SAMPLES / n, tmp_path)
    res = CliRunner().invoke(cli, ["recompute", str(tmp_path / "disc_00000")])
    assert res.exit_code == 0 and (tmp_path / "disc_00000.eos.h5").is_file()
    out = tmp_path / "out"
    res = CliRunner().invoke(cli, ["recompute", str(tmp_path), "--format", "phantom", "-o", str(out)])
    assert res.exit_code == 0, res.output
    assert sorted(p.name for p in out.iterdir()) == ["disc_00000.eos", "disc_00000.eos.json", "phantom-eos-run.csv",
                                                     "star_00000.eos", "star_00000.eos.json"]
