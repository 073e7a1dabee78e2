"""The tabulated families' kernels (ieos 10, 15, 16, 24) are compiled once and then loaded from
numba's on-disk cache: two fresh processes share the suite's own cache (beside the sources, or
$NUMBA_CACHE_DIR, filled by the session's kernel warm-up in a full run); the first compiles what the
cache lacks, the second loads every kernel it runs from the cache (hits, no misses) and gives the same
answers.  That an empty cache is written by a first process and read by a second is shown by
tests/test_kernel_cache.py (compiling these four families again in an empty folder cost about a minute
of CPU and showed nothing more).

Each process evaluates all four families on a few particles through ``phantomeos_cli.compute``
with synthetic tables from phantomeos_cli.testing, then prints backend.cache_statistics().
"""
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from phantomeos_cli.eos import tables
from phantomeos_cli.testing import mesa_tables as mt
from phantomeos_cli.testing.helmholtz_tables import write_helm_table
from phantomeos_cli.testing.lombardi_tables import write_lombardi_table
from phantomeos_cli.testing.shen_tables import write_shen_table

SCRIPT = r"""
import json, sys
import numpy as np
from phantomeos_cli import compute
from phantomeos_cli.eos.backend import cache_statistics

d = sys.argv[1]
out = {}
# ieos 15: T from u, starting from a guess; ieos 10: (rho, u); ieos 16: the u slot holds T [K]; ieos 24: (rho, u)
r15 = compute(15, [1e4, 1e6, 1.0], u=[1e17, 3e17, 1e15], temperature=[1e8, 3e8, 1e6], tables=d)
r10 = compute(10, [1e-3, 1e-2, 1.0], u=[1e14, 3e14, 1e15], tables=d)
r16 = compute(16, np.array([1e-3, 1e-2, 0.3]) * 1.660538921e-24 / 1e-39, u=[2e10, 5e10, 1e11], tables=d)
r24 = compute(24, [1e-10, 1e-12, 1e-5], u=[1e11, 1e11, 1e12], tables=d)
for ieos, r in ((15, r15), (10, r10), (16, r16), (24, r24)):
    out[ieos] = [float(x) for x in r["pressure"]]
print(json.dumps({"stats": cache_statistics(), "pressure": out}))
"""


@pytest.fixture(scope="module")
def table_dir(tmp_path_factory):
    """One folder holding the four families' tables (helm_data.tab, the 15 MESA files,
    eos_binary_table.dat, eos_lom.dat)."""
    d = tmp_path_factory.mktemp("tabulated")
    write_helm_table(d)
    mt.write_uniform_tables(d)
    write_shen_table(d)
    write_lombardi_table(d)
    return d


def _run(script, table_dir):
    env = dict(os.environ)
    env.pop(tables.ENV_VAR, None)
    env.pop("NUMBA_DISABLE_JIT", None)
    proc = subprocess.run([sys.executable, str(script), str(table_dir)], env=env, capture_output=True, text=True,
                          timeout=600)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_second_process_loads_every_kernel_from_the_cache(tmp_path, table_dir):
    script = tmp_path / "run_tabulated.py"
    script.write_text(SCRIPT)
    first = _run(script, table_dir)
    second = _run(script, table_dir)
    assert second["stats"]["misses"] == 0 and second["stats"]["hits"] > 0, second
    assert first["stats"]["hits"] + first["stats"]["misses"] > 0, first  # the first ran compiled kernels
    # same answers from compiled and cached code, and real ones
    assert first["pressure"] == second["pressure"]
    for ieos, p in first["pressure"].items():
        assert np.all(np.isfinite(p)) and np.all(np.asarray(p) > 0), (ieos, p)
