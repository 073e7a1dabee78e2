"""The compiled kernels hit numba's on-disk cache: a second process compiles nothing.

Two checks, each in fresh processes that evaluate families through :func:`phantomeos_cli.compute` and
print :func:`phantomeos_cli.eos.backend.cache_statistics`:

* the mechanism, in an empty ``NUMBA_CACHE_DIR``: the first process must compile (misses > 0) and write
  the cache, the second must load everything from it (misses == 0, hits > 0).  One cheap family
  (ieos 2) is enough to show that the cache is written and read;
* every family below, in the suite's own cache (beside the sources, or ``$NUMBA_CACHE_DIR``; the session's
  kernel warm-up, tests/kernel_warmup.py, has filled it in a full run, so nothing is compiled again
  here): after a first process (which compiles only what the cache lacks), a second one must load every
  kernel it runs (misses == 0, hits > 0).  A kernel built at run time (a closure, a factory) never
  reaches the cache and fails this test.

Adding a family is one line in ``FAMILIES``: the keyword arguments of ``compute`` (JSON).
"""
import json
import os
import subprocess
import sys

import pytest

FAMILIES = [
    {"ieos": 12, "rho": [1e-3, 1.0, 0.0], "u": [1e12, 1e14, 1e10], "params": {"mu": 0.6}},
    {"ieos": 20, "rho": [1e-8, 1e-4, 1e-2], "u": [2e12, 1.3e12, 5e13], "params": {"X": 0.7, "Z": 0.02}},
    {"ieos": 25, "rho": [1e-3, 1.0, 1e3]},
    {"ieos": 2, "rho": [1e-3, 1.0, 0.0], "u": [1.0, 2.0, 3.0], "params": {"gamma": 1.4}},
    {"ieos": 8, "rho": [1e-20, 1e-15, 1e-2], "params": {"polyk": 0.05, "polyk2": 0.3}},
]

SCRIPT = """
import json, sys
import numpy as np
from phantomeos_cli import compute
from phantomeos_cli.eos.backend import cache_statistics
for case in json.loads(sys.argv[1]):
    case = dict(case)
    ieos = case.pop("ieos")
    rho = np.asarray(case.pop("rho"), dtype=float)
    if "u" in case:
        case["u"] = np.asarray(case["u"], dtype=float)
    res = compute(ieos, rho, **case)
    assert np.isfinite(res["sound_speed"]).any(), ieos
print(json.dumps(cache_statistics()))
"""


def _run(cache_dir, families=FAMILIES) -> dict:
    """cache_statistics() of a fresh process running ``families``; cache_dir None: the suite's own cache."""
    env = dict(os.environ)
    if cache_dir is not None:
        env["NUMBA_CACHE_DIR"] = str(cache_dir)
    out = subprocess.run([sys.executable, "-c", SCRIPT, json.dumps(families)], env=env, capture_output=True,
                         text=True, timeout=600, check=False)
    assert out.returncode == 0, out.stderr
    return json.loads(out.stdout.strip().splitlines()[-1])


JIT_OFF = pytest.mark.skipif(os.environ.get("NUMBA_DISABLE_JIT", "0") not in ("", "0"), reason="JIT disabled")


@JIT_OFF
def test_an_empty_cache_is_written_by_the_first_process_and_read_by_the_second(tmp_path):
    cheap = [f for f in FAMILIES if f["ieos"] == 2]
    first = _run(tmp_path, cheap)
    assert first["misses"] > 0, first
    assert any(tmp_path.rglob("*.nbi")), "numba wrote no cache index"
    second = _run(tmp_path, cheap)
    assert second["misses"] == 0 and second["hits"] > 0, second


@JIT_OFF
def test_second_process_loads_every_kernel_from_the_cache():
    _run(None)  # compiles what the suite's cache lacks (nothing after the session's warm-up)
    second = _run(None)
    assert second["misses"] == 0 and second["hits"] > 0, second
