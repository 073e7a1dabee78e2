"""benchmarks/bench_scale.py's floor is the recompute's streamed pass without the EOS, cold then warm in
one process (issue 24 item 6: a whole-dump floor in a fresh process was 'beaten' 0.47x by a warm run)."""
import json
import subprocess
import sys

import h5py
import numpy as np
from benchmark_modules import load as load_bench

from phantomeos_cli.io.read import read_dump
from phantomeos_cli.planning import DEFAULT_CHUNK


def test_floor_streams_the_recomputes_chunks_cold_then_warm(tmp_path):
    bench = load_bench("bench_scale")
    n = DEFAULT_CHUNK + 1234  # two chunks
    dump = load_bench("make_big_dump").make(tmp_path, n, 2)
    out = tmp_path / "floor.h5"
    res = subprocess.run([sys.executable, "-c", bench.FLOOR.format(nout=5), str(dump), str(out)], capture_output=True,
                         text=True, timeout=300, check=True)
    got = json.loads(res.stdout.strip().splitlines()[-1])
    assert got["seconds"] > 0 and got["warm_seconds"] > 0  # both states, so each run has the floor of its own
    h = np.asarray(read_dump(dump).column("h"), dtype=np.float64)
    with h5py.File(out) as f:
        assert sorted(f) == [f"q{i}" for i in range(5)]
        for name in f:
            np.testing.assert_array_equal(f[name][:], h)  # every row, in order, through the chunk loop
