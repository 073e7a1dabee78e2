"""The program's process starts numpy with one BLAS thread (phantomeos_cli/blas.py); the library leaves its
caller's setting alone.  Each check runs in a fresh interpreter, where numpy has not been imported yet."""
import os
import subprocess
import sys
from pathlib import Path

import pytest

SAMPLES = Path(__file__).resolve().parents[1] / "sample_dumps"
LINUX = sys.platform.startswith("linux") and Path("/proc/self/task").is_dir()


def run(code: str, *args: str, **env: str) -> list[str]:
    # OpenBLAS also reads GOTO_NUM_THREADS and OMP_NUM_THREADS (a full-suite worker had one of them set)
    e = {k: v for k, v in os.environ.items() if k not in ("OPENBLAS_NUM_THREADS", "GOTO_NUM_THREADS", "OMP_NUM_THREADS")}
    e.update(env)
    res = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True, timeout=300, env=e)
    assert res.returncode == 0, res.stderr[-2000:]
    return res.stdout.split()


THREADS = "import os; print(os.environ.get('OPENBLAS_NUM_THREADS'), len(os.listdir('/proc/self/task')) if os.path.isdir('/proc/self/task') else -1)"


def test_importing_the_package_imports_no_numpy():
    """The program's module can only set BLAS's threads if importing the package (which Python does first)
    leaves numpy unimported; compute and EOSResult still come from the package's namespace."""
    out = run("import sys, phantomeos_cli as pe; print('numpy' in sys.modules); "
              "print(pe.compute.__module__, pe.EOSResult.__name__, 'compute' in dir(pe))")
    assert out == ["False", "phantomeos_cli.api", "EOSResult", "True"], out


def test_the_programs_module_starts_numpy_with_one_blas_thread():
    out = run("import phantomeos_cli.__main__, numpy\n" + THREADS)
    assert out[0] == "1", out
    if LINUX:
        assert out[1] == "1", out  # the main thread only: OpenBLAS started none


@pytest.mark.skipif(not LINUX or (os.cpu_count() or 1) < 2, reason="threads counted in /proc, on 2+ cores")
def test_without_the_setting_numpy_starts_blas_threads():
    """The control: the thread count above is how the test sees BLAS's threads."""
    out = run("import numpy\n" + THREADS)
    assert out[0] == "None" and int(out[1]) > 1, out


def test_the_users_own_value_is_kept_and_numpy_imported_first_is_left_alone():
    assert run("import phantomeos_cli.__main__\n" + THREADS, OPENBLAS_NUM_THREADS="2")[0] == "2"
    out = run("import numpy\nfrom phantomeos_cli.blas import single_threaded_blas\n"
              "print(single_threaded_blas())\n" + THREADS)
    assert out[:2] == ["False", "None"], out


def test_the_library_never_sets_it():
    """compute() and recompute() in a caller's process: the BLAS setting stays the caller's."""
    code = ("import sys, numpy as np, phantomeos_cli as pe\n"
            "pe.compute(2, np.ones(3), u=np.ones(3), params={'gamma': 5 / 3})\n"
            "pe.recompute(sys.argv[1])\n" + THREADS)
    assert run(code, str(SAMPLES / "star_00000"))[0] == "None"


def test_the_console_script_and_python_m_run_the_programs_module():
    from importlib.metadata import PackageNotFoundError, distribution

    try:
        eps = [ep for ep in distribution("phantom-eos").entry_points if ep.name == "phantom-eos"]
    except PackageNotFoundError:
        pytest.skip("phantom-eos is not installed")
    assert [ep.value for ep in eps] == ["phantomeos_cli.__main__:main"]
    # python -m phantomeos_cli: the same module, run as __main__; a child it starts inherits the setting
    code = ("import runpy, sys, os; sys.argv = ['phantom-eos', '--version']\n"
            "try:\n    runpy.run_module('phantomeos_cli', run_name='__main__')\nexcept SystemExit as e:\n"
            "    assert not e.code, e.code\n"
            "print(os.environ.get('OPENBLAS_NUM_THREADS'))")
    assert run(code)[-1] == "1"
