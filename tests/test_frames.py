"""pandas in and out (issue 12): recompute() of a sarracen DataFrame gives what recompute() of the
path gives, bit for bit; to_frame() and add_columns() label rows as sarracen does; what a frame
cannot say (MPI labels, no header, no path) is refused or warned about in one line."""
import shutil
import warnings
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from phantom_reference import DUMPS, needs_shared, shared_dump

import phantomeos_cli as pe
from phantomeos_cli.errors import DumpReadError, MissingInputError, ParameterError
from phantomeos_cli.pipeline import recompute_dump, recompute_to_file

sarracen = pytest.importorskip("sarracen")

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "sample_dumps"
DATA = ROOT / "tests" / "data"
SAMPLE_DUMPS = ["disc_00000", "cbdisc_00000", "star_00000"]


def read(path, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return sarracen.read_phantom(str(path), **kw)


def gas(frames):
    return frames[0] if isinstance(frames, list) else frames


def assert_same(a, b):
    assert a.ieos == b.ieos
    np.testing.assert_array_equal(a.index, b.index)
    np.testing.assert_array_equal(a.density, b.density)
    assert set(a.result) == set(b.result)
    for q in a.result:
        np.testing.assert_array_equal(a.result[q], b.result[q], err_msg=q)


def _shared_single_block():
    if not DUMPS.is_dir():
        return []
    out = []
    for d in sorted(DUMPS.glob("*/*_0000[0-9]")):
        if d.suffix or "mpi" in d.parent.name:
            continue
        out.append(pytest.param(d, id=f"{d.parent.name}/{d.name}"))
    return out


@pytest.mark.parametrize("name", SAMPLE_DUMPS)
def test_frame_with_path_equals_path(name):
    path = SAMPLES / name
    frames = read(path)
    assert_same(pe.recompute(frames, path=path), pe.recompute(path))


@pytest.mark.skipif(not DUMPS.is_dir(), reason=needs_shared("../shared/dumps (the real Phantom dumps, whole)"))
@pytest.mark.parametrize("path", _shared_single_block())
def test_real_phantom_dumps_frame_equals_path(path):
    """Real Phantom dumps (accreted particles, sinks, one-fluid dust, boundary particles): the frame's
    labels + 1 are the file positions the native reader gives."""
    assert_same(pe.recompute(read(path), path=path), pe.recompute(path))


def test_labels_are_file_positions_for_a_filtered_frame():
    """A frame the user filtered (sdf[sdf.x > 0]) keeps sarracen's labels: its rows are those of the
    full recompute with the same labels."""
    path = SAMPLES / "star_00000"
    sdf = read(path)
    part = sdf[sdf["x"] > 0]
    assert 0 < len(part) < len(sdf)
    full = pe.recompute(path)
    sub = pe.recompute(part, path=path)
    np.testing.assert_array_equal(sub.index, np.asarray(part.index) + 1)
    rows = np.searchsorted(full.index, sub.index)
    for q in full.result:
        np.testing.assert_array_equal(sub.result[q], full.result[q][rows])


def test_to_frame_joins_back_onto_sarracen_rows():
    path = SAMPLES / "disc_00000"
    sdf = gas(read(path))
    dr = pe.recompute(path)
    f = dr.to_frame()
    assert list(f.columns) == ["rho", "P", "cs", "T"]
    np.testing.assert_array_equal(np.asarray(f.index), dr.index - 1)
    joined = sdf.join(f)
    assert len(joined) == len(sdf)
    np.testing.assert_array_equal(joined["P"].to_numpy(), dr.result["pressure"])
    # the join lines up rows: h in the frame gives the density the EOS used
    hfact, m = sdf.params["hfact"], sdf.params["massoftype"]
    x = hfact / np.abs(joined["h"].to_numpy().astype(np.float64))
    np.testing.assert_array_equal(joined["rho"].to_numpy(), m * (x * x * x))
    long = dr.to_frame(names="long", system="cgs")
    assert list(long.columns) == ["density", "pressure", "sound_speed", "temperature"]
    np.testing.assert_array_equal(long["pressure"].to_numpy(), dr.result["pressure"] * dr.dump.units.unit_pressure)
    np.testing.assert_array_equal(long["temperature"].to_numpy(), dr.result["temperature"])
    with pytest.raises(ParameterError, match="names="):
        dr.to_frame(names="medium")


def test_to_frame_diagnostics_of_an_iterative_eos(tmp_path):
    """ieos 12 (iterative): iterations/converged on request; a Dump built from arrays works too."""
    from phantomeos_cli.io.dump import Dump
    from phantomeos_cli.units import Units

    n = 50
    rng = np.random.default_rng(1)
    header = {"ieos": 12, "hfact": 1.2, "massoftype": np.array([1e-6]), "gamma": 5 / 3,
              "udist": 6.9595e10, "umass": 1.9891e33, "utime": 1.5926e3}
    cols = {"h": (0.02 + 0.1 * rng.random(n)).astype(np.float32), "u": 0.1 + rng.random(n)}
    d = Dump(tmp_path / "star_00000", "phantom", header, Units.from_header(header), columns=cols)
    dr = recompute_dump(d, infile=False)
    f = dr.to_frame(diagnostics=True)
    assert {"iterations", "converged"} <= set(f.columns)
    np.testing.assert_array_equal(f["iterations"].to_numpy(), dr.result.iterations)
    assert "iterations" not in dr.to_frame().columns


def test_add_columns_to_a_frame_and_to_a_path():
    path = SAMPLES / "cbdisc_00000"
    frames = read(path)
    out = pe.add_columns(frames, path=path)
    assert isinstance(out, list) and len(out) == 2
    g = out[0]
    assert {"P", "cs", "T"} <= set(g.columns) and "rho" not in g.columns
    assert "P" not in frames[0].columns, "the input frame is not modified"
    assert g.params == frames[0].params
    assert out[1] is frames[1]
    dr = pe.recompute(path)
    np.testing.assert_array_equal(g["T"].to_numpy(), dr.result["temperature"])
    by_path = pe.add_columns(path)
    assert isinstance(by_path, pd.DataFrame)
    pd.testing.assert_frame_equal(pd.DataFrame(by_path), pd.DataFrame(g))
    t = pe.add_columns(path, quantities=["T", "density"], names="long", system="cgs")
    assert {"temperature", "density"} <= set(t.columns) and "pressure" not in t.columns
    np.testing.assert_array_equal(t["density"].to_numpy(), dr.density * dr.dump.units.unit_density)


def test_add_columns_gives_nan_where_no_eos_value():
    """Rows that are not gas (here itype 2, dust) get NaN; gas rows their values."""
    path = SAMPLES / "star_00000"
    sdf = gas(read(path)).copy()
    it = np.ones(len(sdf), dtype=np.int8)  # as Phantom stores itype (int8)
    it[::7] = 2
    sdf["itype"] = it
    out = pe.add_columns(sdf, path=path)
    assert np.isnan(out["P"].to_numpy()[::7]).all()
    ref = pe.recompute(path)
    keep = it == 1
    np.testing.assert_array_equal(out["P"].to_numpy()[keep], ref.result["pressure"][keep])


def test_separate_types_all_gives_the_same_result():
    path = SAMPLES / "cbdisc_00000"
    assert_same(pe.recompute(read(path, separate_types="all"), path=path), pe.recompute(path))


def test_sinks_given_apart_or_missing():
    path = SAMPLES / "cbdisc_00000"  # ieos 14: needs the binary
    g, s = read(path)
    assert_same(pe.recompute(g, sinks=s, path=path), pe.recompute(path))
    with pytest.raises(MissingInputError, match="sinks="):
        pe.recompute(g, path=path)
    with pytest.raises(ParameterError, match="twice"):
        pe.recompute([g, s], sinks=s, path=path)


def test_without_path_warns_and_takes_defaults_and_infile_works():
    path = SAMPLES / "disc_00000"
    frames = read(path)
    bare = pe.recompute(frames)
    assert any("no .in file was looked for" in w and "infile=" in w for w in bare.warnings)
    assert sum("no .in file" in w for w in bare.warnings) == 1
    by_path = pe.recompute(path)
    assert by_path.infile_path is not None and by_path.params.sources["mu"] == ".in"
    given = pe.recompute(frames, infile=by_path.infile_path)
    assert_same(given, by_path)
    assert given.params.sources["mu"] == ".in"
    assert bare.params.sources["mu"] == "default"
    lazy = pe.recompute(frames, lazy=True, infile=by_path.infile_path)
    np.testing.assert_array_equal(lazy["temperature"], by_path.result["temperature"])


def test_mpi_frames_are_refused_and_the_path_works():
    path = DATA / "mpistar2_ieos2" / "star_00000"
    sdf = gas(read(path))
    with pytest.raises(DumpReadError, match=r"several MPI blocks.*pass the dump's path"):
        pe.recompute(sdf)
    # even when the user's filtering left labels that happen not to repeat: the header says nblocks
    first = sdf[~sdf.index.duplicated()]
    with pytest.raises(DumpReadError, match="nblocks = 2"):
        pe.recompute(first)
    out = pe.add_columns(path)
    dr = pe.recompute(path)
    np.testing.assert_array_equal(np.asarray(out.index), dr.index - 1)
    np.testing.assert_array_equal(out["P"].to_numpy(), dr.result["pressure"])


def test_frames_that_are_not_sarracen_dumps_are_refused():
    path = SAMPLES / "star_00000"
    sdf = gas(read(path))
    with pytest.raises(ParameterError, match="no sarracen params"):
        pe.recompute(pd.DataFrame(sdf))
    with pytest.raises(ParameterError, match="separate_types=None"):
        pe.recompute(read(SAMPLES / "cbdisc_00000", separate_types=None))
    relabelled = sdf.reset_index(drop=True)
    relabelled.index = relabelled.index.astype(float)
    relabelled.params = sdf.params
    with pytest.raises(DumpReadError, match="not integers"):
        pe.recompute(relabelled)
    with pytest.raises(ParameterError, match="for DataFrames"):
        pe.recompute(path, path=path)
    with pytest.raises(DumpReadError, match="sarracen cannot read"):
        pe.add_columns(DATA / "subrecords_ieos2" / "star_00002")


def test_recompute_to_file_from_a_frame(tmp_path):
    import h5py

    path = SAMPLES / "star_00000"
    sdf = read(path)
    with pytest.raises(ParameterError, match="give out="):
        recompute_to_file(sdf)
    out = tmp_path / "star.eos.h5"
    recompute_to_file(sdf, out, infile=SAMPLES / "star.in")
    ref = tmp_path / "ref.eos.h5"
    shutil.copy(path, tmp_path / "star_00000")
    shutil.copy(SAMPLES / "star.in", tmp_path / "star.in")
    recompute_to_file(tmp_path / "star_00000", ref)
    with h5py.File(out) as a, h5py.File(ref) as b:
        assert a.attrs["dump_format"] == "dataframe"
        for k in b:
            if isinstance(b[k], h5py.Dataset):  # not the SWIFT groups (hard links to these)
                np.testing.assert_array_equal(a[k][()], b[k][()], err_msg=k)


@pytest.mark.skipif(shared_dump("disc_ieos6_isink1/disc_00002") is None,
                    reason=needs_shared("../shared/dumps/disc_ieos6_isink1/disc_00002"))
def test_frames_with_accreted_particles_kept():
    """sarracen's ignore_inactive=False keeps h <= 0 rows (accreted): they get no EOS value (NaN), the
    others their values, as from the path."""
    path = shared_dump("disc_ieos6_isink1/disc_00002")
    frames = read(path, ignore_inactive=False)
    g = gas(frames)
    dead = g["h"].to_numpy() <= 0
    assert dead.sum() == 6
    assert_same(pe.recompute(frames, path=path), pe.recompute(path))
    out = gas(pe.add_columns(frames, path=path))
    assert np.isnan(out["T"].to_numpy()[dead]).all() and np.isfinite(out["T"].to_numpy()[~dead]).all()
