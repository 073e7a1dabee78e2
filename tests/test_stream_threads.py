"""A streamed recompute on two threads (chunks read and evaluated on the pool while the main thread writes)
gives the file of one thread bit for bit, for the I/O-light iterative EOS (ieos 12, 20) as for ieos 2."""
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

from phantomeos_cli.pipeline import recompute_to_file

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
from make_big_dump import make  # noqa: E402


@pytest.mark.parametrize("ieos", [2, 12, 20])
def test_two_threads_write_the_file_of_one(tmp_path, ieos):
    dump = make(tmp_path, 3001, ieos)
    files = {}
    for th in (1, 2):
        out = tmp_path / f"{th}.h5"
        s = recompute_to_file(dump, out, chunk=256, threads=th)  # 12 chunks, the last short
        files[th] = (out, s)
    (a, sa), (b, sb) = files[1], files[2]
    assert sa.n == sb.n == 3001 and sa.flags == sb.flags
    with h5py.File(a, "r") as fa, h5py.File(b, "r") as fb:
        names = [k for k in fa if isinstance(fa[k], h5py.Dataset)]
        assert "pressure" in names and "sound_speed" in names
        assert set(names) == {k for k in fb if isinstance(fb[k], h5py.Dataset)}
        for k in names:
            x, y = fa[k][()], fb[k][()]
            assert x.dtype == y.dtype and x.shape == y.shape, k
            if x.dtype.kind == "f":
                assert np.isfinite(x).all(), k  # real values, not NaN = NaN
                assert np.array_equal(x.view(np.uint8), y.view(np.uint8)), k
            else:
                assert np.array_equal(x, y), k
