"""Scale (issue 13): real MPI multi-block dumps and gfortran subrecords written by Phantom itself
(tests/data, with Phantom's own per-particle values), chunk boundaries, thread counts, streamed
outputs equal to the whole-array path bit for bit, and memory bounded by the chunk."""
import csv
import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest
from phantom_reference import relative_error

from phantomeos_cli.errors import DumpReadError
from phantomeos_cli.io import write_native
from phantomeos_cli.io.native import scan
from phantomeos_cli.io.read import read_dump
from phantomeos_cli.pipeline import plan, recompute_dump, recompute_to_file

DATA = Path(__file__).resolve().parent / "data"
CASES = sorted(DATA.glob("*/*.eosref.csv"))


def _ref(path: Path) -> dict:
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh, skipinitialspace=True))
    return {k.strip(): np.array([float(r[k]) if r[k].strip() not in ("", "nan") else np.nan for r in rows])
            for k in rows[0]}


def _meta(path: Path) -> dict:
    meta = {}
    for line in path.read_text().splitlines():
        if " = " in line:
            k, v = line.split(" = ", 1)
            meta[k.strip()] = v.strip()
    return meta


def _copy_case(ref: Path, tmp: Path) -> Path:
    stem = ref.name[: -len(".eosref.csv")]
    shutil.copy(ref.with_name(stem), tmp / stem)
    for inf in ref.parent.glob("*.in"):
        shutil.copy(inf, tmp / inf.name)
    return tmp / stem


@pytest.mark.parametrize("ref", CASES, ids=[f"{p.parent.name}/{p.name.split('.')[0]}" for p in CASES])
def test_phantom_written_dumps_match_phantom(ref, tmp_path):
    """Every block, in file order; index = position in the file; values as Phantom's serial read_dump
    + equationofstate computed them."""
    meta = _meta(ref.with_name(ref.name.replace(".csv", ".meta.txt")))
    dump = _copy_case(ref, tmp_path)
    want = _ref(ref)
    d = read_dump(dump)
    assert int(d.header["nblocks"]) == int(meta["nblocks"])
    res = recompute_dump(dump, chunk=333)  # chunks that straddle the MPI block boundaries
    np.testing.assert_array_equal(res.index, want["index"].astype(np.int64))
    tol = max(res.model.tolerance, 1e-14)
    for col, ours in (("rho", res.density), ("P", res.result["pressure"]), ("cs", res.result["sound_speed"]),
                      ("T", res.result["temperature"])):
        err = relative_error(ours, want[col])
        assert err.max() <= tol, f"{col}: {err.max():.3g}"
    if "iorig" in d.source.dtypes:
        np.testing.assert_array_equal(np.asarray(d.column("iorig"))[np.searchsorted(d.index, res.index)],
                                      want["iorig"].astype(np.int64))


def test_sinks_written_by_every_rank_are_read_once():
    d = read_dump(DATA / "mpidisc_ieos3" / "disc_00000")
    assert int(d.header["nblocks"]) == 4 and d.nsink == 1
    layout = scan(d.path)
    assert sum(1 for b in layout.mpi_blocks for k in b.kinds if k.kind == 2 and k.n) == 4


def test_subrecord_dump_has_negative_markers_and_reads():
    path = DATA / "subrecords_ieos2" / "star_00000"
    layout = scan(path)
    split = [r for b in layout.blocks for r in b.arrays if len(r.segments) > 1]
    assert len(split) >= 8 and all(sum(n for _, n in r.segments) == r.nbytes for r in split)
    x = read_dump(path).column("x")
    assert x.shape == (1002,) and np.isfinite(x).all()


def test_phantom2hdf5_of_an_mpi_dump_is_refused():
    """phantom2hdf5 writes only the first MPI block (and says nothing): 507 of 2000 particles."""
    with pytest.raises(DumpReadError, match="507 particles but the header says nparttot = 2000.*first of the 4 MPI"):
        recompute_dump(DATA / "phantom2hdf5_partial" / "disc_00002.h5")


@pytest.mark.parametrize("chunk", [1, 7, 511, 512, 513, 1000, 1999, 2000, 2001, 1 << 20])
def test_chunk_boundaries_bit_for_bit(chunk, tmp_path):
    dump = _copy_case(DATA / "mpidisc_ieos3" / "disc_00002.eosref.csv", tmp_path)
    whole = recompute_dump(dump, chunk=1 << 22, threads=1)
    part = recompute_dump(dump, chunk=chunk, threads=1)
    np.testing.assert_array_equal(part.index, whole.index)
    np.testing.assert_array_equal(part.density, whole.density)
    for q in whole.result:
        np.testing.assert_array_equal(part.result[q], whole.result[q], err_msg=q)
    assert part.result.flags == whole.result.flags


def test_threads_one_and_two_bit_for_bit(tmp_path):
    dump = _copy_case(DATA / "mpistar2_ieos2" / "star_00002.eosref.csv", tmp_path)
    a = recompute_dump(dump, chunk=100, threads=1)
    b = recompute_dump(dump, chunk=100, threads=2)
    for q in a.result:
        np.testing.assert_array_equal(a.result[q], b.result[q], err_msg=q)
    np.testing.assert_array_equal(a.index, b.index)


def test_streamed_h5_equals_whole_arrays(tmp_path):
    dump = _copy_case(DATA / "mpidisc_ieos3" / "disc_00002.eosref.csv", tmp_path)
    whole = recompute_dump(dump)
    s = recompute_to_file(dump, tmp_path / "o.h5", chunk=300, threads=2)
    assert s.n == whole.index.size and s.flags == whole.result.flags
    with h5py.File(tmp_path / "o.h5", "r") as f:
        np.testing.assert_array_equal(f["index"][()], whole.index)
        np.testing.assert_array_equal(f["density"][()], whole.density)
        for q in whole.result:
            np.testing.assert_array_equal(f[q][()], whole.result[q])
        assert f["pressure"].chunks is not None and f["pressure"].attrs["units"].startswith("code units")


def test_native_copy_of_an_mpi_dump_with_subrecords(tmp_path, monkeypatch):
    """--format phantom of a 4-block dump, written with gfortran-style subrecords (limit lowered to
    1000 bytes here, as -fmax-subrecord-length=1000 does): read back, every original array and the
    new ones per block, equal to the recomputed values."""
    dump = _copy_case(DATA / "mpidisc_ieos3" / "disc_00002.eosref.csv", tmp_path)
    monkeypatch.setattr(write_native, "MAX_SUBRECORD", 1000)
    s = recompute_to_file(dump, tmp_path / "disc_00002.eos", fmt="phantom", chunk=300)
    out = read_dump(tmp_path / "disc_00002.eos")
    lay = scan(out.path)
    assert len(lay.mpi_blocks) == 4
    new = [r for b in lay.blocks for r in b.arrays if r.tag in s.tags.values()]
    assert len(new) == 4 * 3 and all(len(r.segments) > 1 for r in new if r.nbytes > 1000)
    orig = read_dump(dump)
    for c in orig.columns:
        np.testing.assert_array_equal(out.column(c), orig.column(c), err_msg=c)
    whole = recompute_dump(dump)
    rows = np.searchsorted(out.index, whole.index)
    for q, tag in s.tags.items():
        np.testing.assert_array_equal(np.asarray(out.column(tag))[rows], whole.result[q])
    assert out.nsink == 1


def test_empty_and_single_particle_dumps(tmp_path):
    import pandas as pd
    import sarracen

    params = {"massoftype": 1e-6, "hfact": 1.2, "ieos": np.int32(2), "gamma": 5 / 3, "RK2": 0.0, "udist": 1.0,
              "umass": 1.0, "utime": 1.0, "umagfd": 1.0}
    one = pd.DataFrame({"x": [0.5], "y": [0.0], "z": [0.0], "h": np.array([0.1], np.float32), "u": [1.0]})
    sarracen.write_phantom(str(tmp_path / "one_00000"), sarracen.SarracenDataFrame(one, params=params))
    s = recompute_to_file(tmp_path / "one_00000", tmp_path / "one.h5", infile=False)
    assert s.n == 1
    with h5py.File(tmp_path / "one.h5", "r") as f:
        assert f["pressure"][0] == pytest.approx((5 / 3 - 1) * 1e-6 * (1.2 / np.float64(np.float32(0.1))) ** 3, rel=1e-15)
    gone = one.assign(h=np.array([-0.1], np.float32))  # the only particle accreted: no gas left
    sarracen.write_phantom(str(tmp_path / "gone_00000"), sarracen.SarracenDataFrame(gone, params=params))
    s = recompute_to_file(tmp_path / "gone_00000", tmp_path / "gone.h5", infile=False)
    assert s.n == 0 and any("no gas particles" in w for w in s.warnings)
    with h5py.File(tmp_path / "gone.h5", "r") as f:
        assert f["density"].shape == (0,) and f["index"].shape == (0,)


def test_plan_reads_only_the_columns_the_eos_needs():
    pl = plan(DATA / "mpistar2_ieos2" / "star_00000", infile=False)
    assert pl.columns == ["h", "u"]
    pl3 = plan(DATA / "mpidisc_ieos3" / "disc_00000", infile=False)
    assert pl3.columns == ["h", "x", "y", "z"]
