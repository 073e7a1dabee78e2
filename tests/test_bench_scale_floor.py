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


def test_short_rounds_get_more_processes_within_the_bounds():
    """--seconds: as many rounds as fit by the first round's time, never fewer than --repeats, never more
    than --max-repeats; 0 keeps exactly --repeats."""
    more = load_bench("report").repeats_within  # bench_scale's and bench_compute_scale's rule
    assert more(2, 28.0, 150, 6) == 5      # ieos 2 at 1e8: a round of ~28 s
    assert more(2, 260.0, 150, 6) == 2     # ieos 20 at 1e8: one round is longer than the budget
    assert more(2, 1.0, 150, 6) == 6       # capped
    assert more(7, 1.0, 150, 6) == 7       # --repeats-small's 7 stays
    assert more(2, 1.0, 0, 6) == 2
