"""The session's kernel warm-up (tests/kernel_warmup.py, run by tests/conftest.py before the first test of a
full run) and the slow tier's selection (tests/conftest.py)."""
from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent


@pytest.mark.skipif(os.environ.get("NUMBA_DISABLE_JIT", "0") not in ("", "0"), reason="JIT disabled")
def test_warmup_covers_every_ieos_every_sample_dump_and_every_kernel_module(tmp_path):
    """Every ieos of the registry and every sample dump is a task and runs without error, and every module
    that defines a compiled kernel has kernels compiled by the warm-up: a kernel module the warm-up does not
    reach (say an EOS whose compute() fails on the warm-up's generic inputs) fails here.  Run in a fresh
    process against the suite's own cache (already warm in a full run: then it only loads)."""
    from phantomeos_cli.eos.backend import compiled_kernels
    from phantomeos_cli.eos.registry import load_all, supported

    report_file = tmp_path / "report.json"
    res = subprocess.run([sys.executable, str(HERE / "kernel_warmup.py"), "--jobs", "1", "--report", str(report_file)],
                         capture_output=True, text=True, timeout=1800)
    assert res.returncode == 0, res.stderr[-3000:]
    report = json.loads(report_file.read_text())
    failed = {t: r["error"] for t, r in report["tasks"].items() if r["error"]}
    assert not failed, failed
    tasks = set(report["tasks"])
    assert {f"ieos:{i}" for i in supported()} <= tasks
    dumps = {p.name for p in (ROOT / "sample_dumps").iterdir() if p.is_file() and p.name.endswith("_00000")}
    assert dumps and {f"dump:{d}" for d in dumps} <= tasks
    # the closed forms' other argument types (per-particle mu/gamma, float64 h, int64 itype) are warmed too:
    # tests/test_closed_form_kernels.py calls them, and each compiled where first called took ~7 s
    assert {"variants:1", "variants:2", "variants:12"} <= tasks

    load_all()
    inline = set(report["inline"])
    modules: dict[str, int] = {}
    for d in compiled_kernels():
        name = f"{d.py_func.__module__}.{d.py_func.__name__}"
        if name in inline:
            continue
        modules.setdefault(d.py_func.__module__, 0)
        modules[d.py_func.__module__] += report["kernels"].get(name, 0) > 0
    assert modules and len(modules) >= 15, modules
    cold = sorted(m for m, warmed in modules.items() if not warmed)
    assert not cold, f"kernel modules the warm-up compiles nothing of: {cold}"



SLOW_TESTS = '''
import pytest

def test_fast():
    assert 1 + 1 == 2

@pytest.mark.slow
def test_slow():
    assert sum(range(10)) == 45
'''


@pytest.fixture(scope="module")
def tiny_suite(tmp_path_factory) -> Path:
    d = tmp_path_factory.mktemp("tiny-suite")
    shutil.copy(HERE / "conftest.py", d / "conftest.py")
    (d / "test_tiny.py").write_text(SLOW_TESTS)
    return d


def _pytest(folder: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "pytest", "-p", "no:cacheprovider", *args], cwd=folder,
                          capture_output=True, text=True, timeout=300)


@pytest.mark.parametrize("args, ran, deselected", [
    ((), ["test_fast"], 1),                                 # the default run deselects the slow tier
    (("--slow",), ["test_fast", "test_slow"], 0),           # --slow: both tiers
    (("-m", "slow"), ["test_slow"], 1),                     # only the slow tier
    (("test_tiny.py::test_slow",), ["test_slow"], 0),       # named alone: run, not "no tests ran" (exit 5)
])
def test_slow_tier_selection(tiny_suite, args, ran, deselected):
    res = _pytest(tiny_suite, "-v", *args)
    assert res.returncode == 0, res.stdout + res.stderr
    passed = sorted(line.split("::")[1].split()[0] for line in res.stdout.splitlines() if " PASSED" in line)
    assert passed == ran, res.stdout
    assert (f"{deselected} deselected" in res.stdout) == bool(deselected), res.stdout


def test_slow_marker_is_registered(tiny_suite):
    res = _pytest(tiny_suite, "--markers")
    assert "@pytest.mark.slow: the slow tier" in res.stdout, res.stdout
    res = _pytest(tiny_suite, "--strict-markers")
    assert res.returncode == 0, res.stdout


def test_whole_suite_worker_count_follows_the_environment(monkeypatch):
    """$PHANTOM_EOS_TEST_WORKERS sets the workers of a whole-suite run; unset, one per core, at most 2."""
    import conftest

    monkeypatch.setenv("PHANTOM_EOS_TEST_WORKERS", "0")
    assert conftest.default_workers() == 0
    monkeypatch.setenv("PHANTOM_EOS_TEST_WORKERS", "3")
    assert conftest.default_workers() == 3
    monkeypatch.delenv("PHANTOM_EOS_TEST_WORKERS")
    assert 1 <= conftest.default_workers() <= 2
