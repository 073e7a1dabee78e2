"""Test options and the session's set-up.

* **Kernel warm-up.**  Before the first test of a run that collects at least ``WARM_MIN_TESTS`` tests
  (the whole suite), ``tests/kernel_warmup.py`` compiles the kernels the tests call into numba's cache,
  in two processes (both cores): every test and every process a test starts then loads them instead of
  compiling them wherever they happen to be first called.  ``--warm-kernels yes|no|auto`` (or
  $PHANTOM_EOS_WARM_KERNELS) forces it on or off; the time it took is printed at the end of the run.
* **The slow tier.**  Tests marked ``@pytest.mark.slow`` (long fuzz runs, large-N scale tests: what the
  default run's tests already cover at a smaller size) are deselected by default; ``--slow`` runs them
  too, ``-m slow`` only them (any ``-m`` expression decides on its own).  A run whose every collected test
  is slow (e.g. one named on the command line) runs them, so that no selection ends with "no tests ran".
  README.md ("Developing") says what each tier costs.
* **Fuzzing.**  ``--fuzz-cases N`` (or $PHANTOM_EOS_FUZZ_CASES) sets how many mutated dumps
  tests/test_fuzz.py tries in the default run (64); its slow tier tries ``--fuzz-slow-cases`` (or
  $PHANTOM_EOS_FUZZ_SLOW_CASES, 400) more with other seeds; ``--fuzz-seed S`` (or $PHANTOM_EOS_FUZZ_SEED)
  the seed.  The fuzz outcome counts are printed at the end of the run.
"""
from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
#: a run collecting at least this many tests warms the kernels first (a targeted run compiles only what it calls)
WARM_MIN_TESTS = 150
_WARMUP: dict = {}


def pytest_addoption(parser):
    g = parser.getgroup("phantom-eos")
    g.addoption("--fuzz-cases", type=int, default=None,
                help="mutated dumps the default fuzz test tries (default $PHANTOM_EOS_FUZZ_CASES or 64)")
    g.addoption("--fuzz-slow-cases", type=int, default=None,
                help="mutated dumps the slow fuzz tier tries (default $PHANTOM_EOS_FUZZ_SLOW_CASES or 400)")
    g.addoption("--fuzz-seed", type=int, default=None,
                help="seed of the fuzz test (default $PHANTOM_EOS_FUZZ_SEED or 11)")
    g.addoption("--slow", action="store_true", default=False,
                help="also run the slow tier (tests marked slow: long fuzz runs, large-N scale tests)")
    g.addoption("--warm-kernels", choices=("auto", "yes", "no"),
                default=os.environ.get("PHANTOM_EOS_WARM_KERNELS", "auto"),
                help=f"compile the kernels into numba's cache before the first test, in two processes "
                     f"(auto: when at least {WARM_MIN_TESTS} tests are collected)")


def pytest_configure(config):
    config.addinivalue_line(
        "markers", "slow: the slow tier (long fuzz runs, large-N scale tests); deselected unless --slow or -m slow")


def fuzz_settings(config) -> tuple[int, int]:
    """(cases, seed) of the default fuzz run."""
    cases = config.getoption("--fuzz-cases")
    if cases is None:
        cases = int(os.environ.get("PHANTOM_EOS_FUZZ_CASES", "64"))
    seed = config.getoption("--fuzz-seed")
    if seed is None:
        seed = int(os.environ.get("PHANTOM_EOS_FUZZ_SEED", "11"))
    return cases, seed


def fuzz_slow_cases(config) -> int:
    cases = config.getoption("--fuzz-slow-cases")
    return int(os.environ.get("PHANTOM_EOS_FUZZ_SLOW_CASES", "400")) if cases is None else cases


def pytest_collection_modifyitems(config, items):
    if config.getoption("--slow") or config.getoption("markexpr"):
        return
    slow = [it for it in items if it.get_closest_marker("slow")]
    if not slow or len(slow) == len(items):
        return
    keep = [it for it in items if not it.get_closest_marker("slow")]
    config.hook.pytest_deselected(items=slow)
    items[:] = keep


def pytest_collection_finish(session):
    config = session.config
    mode = config.getoption("--warm-kernels")
    if (config.option.collectonly or mode == "no" or os.environ.get("NUMBA_DISABLE_JIT", "0") not in ("", "0")
            or (mode == "auto" and len(session.items) < WARM_MIN_TESTS)):
        return
    jobs = max(1, min(2, os.cpu_count() or 1))
    with tempfile.TemporaryDirectory(prefix="phantom-eos-warmup-report-") as tmp:
        report_file = Path(tmp) / "report.json"
        t0 = time.perf_counter()
        res = subprocess.run([sys.executable, str(HERE / "kernel_warmup.py"), "--jobs", str(jobs),
                              "--report", str(report_file)], capture_output=True, text=True, timeout=3600,
                             check=False)
        _WARMUP["seconds"] = time.perf_counter() - t0
        _WARMUP["jobs"] = jobs
        _WARMUP["returncode"] = res.returncode
        _WARMUP["stderr"] = res.stderr[-3000:]
        if report_file.is_file():
            _WARMUP["report"] = json.loads(report_file.read_text())


def pytest_terminal_summary(terminalreporter, exitstatus, config):
    if _WARMUP:
        terminalreporter.section("phantom-eos kernel warm-up")
        report = _WARMUP.get("report") or {}
        ntasks = len(report.get("tasks", {}))
        terminalreporter.write_line(f"{ntasks} tasks in {_WARMUP['seconds']:.1f} s wall, {_WARMUP['jobs']} processes "
                                    f"(tests/kernel_warmup.py)")
        if _WARMUP["returncode"]:
            terminalreporter.write_line(f"the warm-up failed (exit {_WARMUP['returncode']}); the tests compiled "
                                        f"what it did not:\n{_WARMUP['stderr']}")
    mod = sys.modules.get("test_fuzz")
    outcomes = getattr(mod, "OUTCOMES", None)
    if outcomes:
        terminalreporter.section("phantom-eos fuzz outcomes")
        for line in mod.summary_lines():
            terminalreporter.write_line(line)
