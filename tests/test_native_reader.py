"""The array-by-array native reader (phantom_native) gives exactly what sarracen gives, and reads
only the arrays the EOS uses."""
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from phantom_reference import DUMPS

from phantomeos_cli.errors import DumpReadError
from phantomeos_cli.io import native as phantom_native
from phantomeos_cli.io.read import read_dump
from phantomeos_cli.pipeline import recompute_dump

SAMPLES = Path(__file__).resolve().parents[1] / "sample_dumps"


def _native_files():
    files = sorted(p for p in SAMPLES.glob("*_0*") if "." not in p.name)
    if DUMPS.is_dir():
        files += sorted(p for p in DUMPS.glob("*/*_0*") if "." not in p.name)
    return [pytest.param(p, id=f"{p.parent.name}/{p.name}") for p in files]


def assert_same_dump(a, b):
    assert list(a.columns) == list(b.columns)
    for c in b.columns:
        x, y = np.asarray(a.columns[c]), np.asarray(b.columns[c])
        assert x.dtype == y.dtype, c
        np.testing.assert_array_equal(x, y, err_msg=c)
    if int(b.header.get("nblocks", 1)) > 1:
        # sarracen's row labels restart in every MPI block; ours are the positions in the file
        assert len(set(b.index.tolist())) < b.n
        np.testing.assert_array_equal(a.index, np.arange(1, a.n_rows + 1)[np.asarray(a.source.read("h", 0, a.n_rows)) > 0])
    else:
        np.testing.assert_array_equal(a.index, b.index)
    assert list(a.sinks) == list(b.sinks)
    for c in b.sinks:
        assert a.sinks[c].dtype == b.sinks[c].dtype
        np.testing.assert_array_equal(a.sinks[c], b.sinks[c], err_msg=c)
    assert list(a.header) == list(b.header)
    for k, v in b.header.items():
        assert type(a.header[k]) is type(v), k
        np.testing.assert_array_equal(np.asarray(a.header[k]), np.asarray(v), err_msg=k)


@pytest.mark.parametrize("path", _native_files())
def test_equal_to_sarracen(path):
    a, b = read_dump(path), read_dump(path, engine="sarracen")
    assert_same_dump(a, b)


def _sarracen_dump(path, *, real=np.float64, n=120, seed=0, itypes=False):
    import sarracen

    rng = np.random.default_rng(seed)
    df = pd.DataFrame({"x": rng.normal(size=n).astype(real), "y": rng.normal(size=n).astype(real),
                       "z": rng.normal(size=n).astype(real), "h": rng.uniform(0.1, 0.2, n).astype(np.float32),
                       "u": rng.uniform(1, 2, n).astype(real)})
    df.loc[7, "h"] = np.float32(-0.15)
    params = {"massoftype": np.float64(1e-3), "hfact": np.float64(1.2), "ieos": np.int32(2),
              "gamma": np.float64(1.4), "udist": 1.0, "umass": 1.0, "utime": 1.0, "umagfd": 1.0,
              "def_real_dtype": real}
    if itypes:
        df.insert(0, "itype", np.where(np.arange(n) < n - 20, 1, 3).astype(np.int8))
        params["massoftype_3"] = np.float64(2e-3)
    sarracen.write_phantom(str(path), sarracen.SarracenDataFrame(df, params=params))
    return path


@pytest.mark.parametrize("real", [np.float64, np.float32])
@pytest.mark.parametrize("itypes", [False, True])
def test_equal_to_sarracen_on_written_dumps(tmp_path, real, itypes):
    p = _sarracen_dump(tmp_path / "w_00000", real=real, itypes=itypes)
    a, b = read_dump(p), read_dump(p, engine="sarracen")
    assert_same_dump(a, b)
    assert a.n == 119 and a.index[7] == 9
    ra, rb = recompute_dump(a, infile=False), recompute_dump(b, infile=False)
    np.testing.assert_array_equal(ra.result["pressure"], rb.result["pressure"])


def test_reads_only_what_the_eos_uses(monkeypatch):
    calls = []
    real = phantom_native.read_array

    def spy(layout, rec, *args):
        if rec.n > 1:  # particle arrays (the sample disc has one sink)
            calls.append(rec.tag)
        return real(layout, rec, *args)

    monkeypatch.setattr(phantom_native, "read_array", spy)
    d = read_dump(SAMPLES / "disc_00000")
    recompute_dump(d, overrides={"ieos": "1"})  # isothermal: rho from h only
    assert calls == ["h"], calls
    calls.clear()
    recompute_dump(d)  # ieos 3 needs positions; each recompute reads its columns chunk by chunk
    assert sorted(calls) == ["h", "x", "y", "z"]


def test_truncated_and_bad_files_are_one_line(tmp_path):
    raw = (SAMPLES / "star_00000").read_bytes()
    for cut in (30, 500, len(raw) // 2, len(raw) - 3):
        p = tmp_path / f"cut{cut}_00000"
        p.write_bytes(raw[:cut])
        with pytest.raises(DumpReadError) as exc:
            read_dump(p)
        assert str(p) in str(exc.value) and "\n" not in str(exc.value)
    bad = bytearray(raw)
    bad[8:12] = (1234).to_bytes(4, "little")  # capture pattern broken
    p = tmp_path / "bad_00000"
    p.write_bytes(bytes(bad))
    with pytest.raises(DumpReadError, match="capture pattern"):
        read_dump(p)
