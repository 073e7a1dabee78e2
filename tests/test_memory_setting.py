"""Who tunes glibc's malloc (phantomeos_cli.memory.keep_block_memory): the command line's process and the run's
worker processes, never the library on its caller's behalf (the setting is process-wide and permanent)."""
import os
import subprocess
import sys
from pathlib import Path

import pytest

SAMPLES = Path(__file__).resolve().parents[1] / "sample_dumps"
GLIBC = sys.platform.startswith("linux") and os.confstr("CS_GNU_LIBC_VERSION") is not None

LIBRARY = r"""
import sys
import numpy as np
import phantomeos_cli as pe
from phantomeos_cli import api, memory
from phantomeos_cli.pipeline import recompute_to_file
n = 2 * api.BLOCK + 5  # several blocks
pe.compute(2, np.ones(n), u=np.ones(n), params={"gamma": 5 / 3}, threads=2)
recompute_to_file(sys.argv[1], sys.argv[2], threads=2)
pe.recompute(sys.argv[1])
print(memory._done)
"""

CLI = r"""
import sys
from phantomeos_cli import memory
from phantomeos_cli.cli import main
try:
    main(["recompute", sys.argv[1], "-o", sys.argv[2], "--quiet", "-j", "1", "--no-history"])
except SystemExit as e:
    assert not e.code, e.code
print(memory._done)
"""


def _run(code, tmp_path, **env):
    environ = {k: v for k, v in os.environ.items() if not k.startswith("MALLOC_") and k != "PHANTOM_EOS_MALLOC"}
    res = subprocess.run([sys.executable, "-c", code, str(SAMPLES / "star_00000"), str(tmp_path / "o.h5")],
                         capture_output=True, text=True, timeout=300, env=dict(environ, **env))
    assert res.returncode == 0, res.stderr[-2000:]
    assert (tmp_path / "o.h5").is_file()
    return res.stdout.strip().splitlines()[-1]


def test_the_library_leaves_the_allocator_alone(tmp_path):
    assert _run(LIBRARY, tmp_path) == "None"  # keep_block_memory() never called


@pytest.mark.skipif(not GLIBC, reason="glibc's mallopt")
def test_the_command_line_sets_it_and_the_switch_turns_it_off(tmp_path):
    assert _run(CLI, tmp_path) == "True"
    assert _run(CLI, tmp_path, PHANTOM_EOS_MALLOC="0") == "False"
    assert _run(CLI, tmp_path, MALLOC_TRIM_THRESHOLD_="1000000") == "False"  # the user's own setting wins


@pytest.mark.skipif(not GLIBC, reason="glibc's mallopt")
def test_the_runs_worker_processes_set_it(tmp_path):
    # hermetic: no MALLOC_*/PHANTOM_EOS_MALLOC of the test process, and not the test process's cwd
    code = ("import os, signal, sys\nfrom phantomeos_cli import memory\nfrom phantomeos_cli.executors import worker_init\n"
            "worker_init()\nsignal.signal(signal.SIGINT, signal.default_int_handler)\n"
            "print(sorted(k for k in os.environ if 'MALLOC' in k), memory.__file__, file=sys.stderr)\n"
            "print(memory._done)")
    environ = {k: v for k, v in os.environ.items() if not k.startswith("MALLOC_") and k != "PHANTOM_EOS_MALLOC"}
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, env=environ,
                         cwd=tmp_path)
    assert res.returncode == 0 and res.stdout.strip() == "True", (res.stdout, res.stderr[-2000:])
