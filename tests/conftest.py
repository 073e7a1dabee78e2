"""Test options and the session's set-up.

* **Kernel warm-up.**  Before the first test of a run that collects at least ``WARM_MIN_TESTS`` tests
  (the whole suite), ``tests/kernel_warmup.py`` compiles the kernels the tests call into numba's cache,
  in two processes (both cores): every test and every process a test starts then loads them instead of
  compiling them wherever they happen to be first called.  ``--warm-kernels yes|no|auto`` (or
  $PHANTOM_EOS_WARM_KERNELS) forces it on or off; the time it took is printed at the end of the run.
* **The slow tier.**  Tests marked ``@pytest.mark.slow`` (long fuzz runs, large-N scale tests: what the
  default run's tests already cover at a smaller size; the closed forms' other argument types beyond ieos 1
  and 2, each a compilation of its own) are deselected by default; ``--slow`` runs them
  too, ``-m slow`` only them (any ``-m`` expression decides on its own).  A run whose every collected test
  is slow (e.g. one named on the command line) runs them, so that no selection ends with "no tests ran".
  README.md ("Developing") says what each tier costs.
* **Two workers for the whole suite.**  When pytest runs the whole suite (no test paths, node ids, ``-k``
  or ``-m`` given: ``python -m pytest -q``, the README's command) and pytest-xdist is installed (the
  ``dev`` extra), the run uses ``-n 2 --dist loadfile`` (one worker per core; a test file runs in one
  worker, so its module fixtures are built once).  ``-n N`` on the command line decides instead (``-n 0``:
  one process); ``$PHANTOM_EOS_TEST_WORKERS`` sets the default count (0 or 1: one process).  The kernel
  warm-up runs in the controlling process before the workers start.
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

import pytest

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


def _is_worker(config) -> bool:
    return hasattr(config, "workerinput")


def _whole_suite(config) -> bool:
    """True for a run of the whole suite: no paths or node ids, no -k, -m or --lf selecting a part."""
    import pytest

    source = getattr(config, "args_source", None)
    return (source == pytest.Config.ArgsSource.TESTPATHS and not config.getoption("keyword")
            and not config.getoption("markexpr") and not config.getoption("lf", False)
            and not config.getoption("collectonly"))


def default_workers() -> int:
    """Workers of a whole-suite run: $PHANTOM_EOS_TEST_WORKERS, else one per core, at most 2."""
    env = os.environ.get("PHANTOM_EOS_TEST_WORKERS", "").strip()
    if env:
        return max(0, int(env))
    return max(1, min(2, os.cpu_count() or 1))


@pytest.hookimpl(tryfirst=True)
def pytest_cmdline_main(config):
    # runs before pytest-xdist's own pytest_cmdline_main (a conftest registers after the plugin; among
    # tryfirst hooks the later registered is called first), so setting numprocesses here is as if
    # "-n 2 --dist loadfile" had been typed
    if _is_worker(config) or not config.pluginmanager.hasplugin("xdist"):
        return
    if config.getoption("numprocesses", None) is not None or not _whole_suite(config):
        return
    workers = default_workers()
    if workers > 1:
        config.option.numprocesses = workers
        if config.getoption("dist", "no") == "no":
            config.option.dist = "loadfile"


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


def _distributed(config) -> bool:
    """True in the controlling process of a pytest-xdist run (it collects nothing; its workers do)."""
    return (not _is_worker(config) and config.pluginmanager.hasplugin("xdist")
            and config.getoption("dist", "no") != "no" and bool(config.getoption("tx", None)))


def pytest_sessionstart(session):
    # under pytest-xdist the controller warms the kernels before its workers start (xdist starts them in
    # its own trylast pytest_sessionstart); a worker never warms
    config = session.config
    if _distributed(config) and not config.option.collectonly:
        _warm(config, ntests=None)


def pytest_collection_finish(session):
    config = session.config
    if _is_worker(config) or _distributed(config) or config.option.collectonly:
        return
    _warm(config, ntests=len(session.items))


def _warm(config, ntests: int | None) -> None:
    """Run tests/kernel_warmup.py unless told not to (``ntests`` None: a distributed run, always big)."""
    mode = config.getoption("--warm-kernels")
    if (mode == "no" or os.environ.get("NUMBA_DISABLE_JIT", "0") not in ("", "0")
            or (mode == "auto" and ntests is not None and ntests < WARM_MIN_TESTS)):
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
    workers = config.getoption("numprocesses", None) if _distributed(config) else None
    if workers:
        terminalreporter.section("phantom-eos test workers")
        terminalreporter.write_line(f"{workers} pytest-xdist workers, --dist {config.getoption('dist')} "
                                    f"(-n 0 runs in one process; $PHANTOM_EOS_TEST_WORKERS sets the count)")
    if _WARMUP:
        terminalreporter.section("phantom-eos kernel warm-up")
        report = _WARMUP.get("report") or {}
        ntasks = len(report.get("tasks", {}))
        terminalreporter.write_line(f"{ntasks} tasks in {_WARMUP['seconds']:.1f} s wall, {_WARMUP['jobs']} processes "
                                    f"(tests/kernel_warmup.py)")
        if _WARMUP["returncode"]:
            terminalreporter.write_line(f"the warm-up failed (exit {_WARMUP['returncode']}); the tests compiled "
                                        f"what it did not:\n{_WARMUP['stderr']}")
    lines = _fuzz_lines() or _FROM_WORKERS.get("fuzz")
    if lines:
        terminalreporter.section("phantom-eos fuzz outcomes")
        for line in lines:
            terminalreporter.write_line(line)


_FROM_WORKERS: dict = {}


def _fuzz_lines() -> list | None:
    mod = sys.modules.get("test_fuzz")
    return mod.summary_lines() if getattr(mod, "OUTCOMES", None) else None


def pytest_sessionfinish(session):
    # a worker hands its fuzz counts to the controller, which prints them (loadfile: one worker ran them all)
    if _is_worker(session.config):
        lines = _fuzz_lines()
        if lines:
            session.config.workeroutput["phantom_eos_fuzz"] = lines


@pytest.hookimpl(optionalhook=True)
def pytest_testnodedown(node, error):
    lines = getattr(node, "workeroutput", {}).get("phantom_eos_fuzz")
    if lines:
        _FROM_WORKERS.setdefault("fuzz", []).extend(lines)
