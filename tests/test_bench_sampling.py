"""The sample counts of the benchmarks that judge issue 23's targets: bench_vs_phantom's per-ieos sets
(--sets-for) and bench_scale's processes per cell (--repeats-small), and their one-line refusals."""
import subprocess
import sys

import pytest
from benchmark_modules import BENCH
from benchmark_modules import load as load_bench


def test_sets_for_pairs_and_refusals():
    parse = load_bench("bench_vs_phantom").parse_sets_for
    assert parse([]) == {}
    assert parse(["20=1", "12=5"]) == {20: 1, 12: 5}
    for bad in ("20", "20x", "20=1=2", "a=1"):
        with pytest.raises(ValueError, match="IEOS=K"):
            parse([bad])
    with pytest.raises(ValueError, match="at least 1"):
        parse(["20=0"])


def test_sets_for_refused_on_the_command_line_before_the_driver_is_looked_for():
    res = subprocess.run([sys.executable, str(BENCH / "bench_vs_phantom.py"), "--sets-for", "20x"],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 2
    assert "--sets-for takes IEOS=K pairs" in res.stderr and "Traceback" not in res.stderr


def test_processes_per_cell_small_sizes_up_to_1e7():
    per_cell = load_bench("bench_scale").processes_per_cell
    assert per_cell(10_000_000, 2, 7) == 7
    assert per_cell(1_000_000, 2, 7) == 7
    assert per_cell(10_000_001, 2, 7) == 2
    assert per_cell(100_000_000, 2, 7) == 2
    assert per_cell(1_000_000, 3, None) == 3
    with pytest.raises(ValueError, match="at least 1"):
        per_cell(1_000_000, 2, 0)


def test_repeats_small_refused_before_any_dump_is_made(tmp_path):
    res = subprocess.run([sys.executable, str(BENCH / "bench_scale.py"), "--n", "1000", "--repeats-small", "0",
                          "--dir", str(tmp_path)], capture_output=True, text=True, timeout=120)
    assert res.returncode == 2 and "at least 1" in res.stderr and "Traceback" not in res.stderr
    assert not any(tmp_path.iterdir())
