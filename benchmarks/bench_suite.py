"""What the test suite costs a newcomer: the README's test command on a fresh clone, then the slow tier.

    python benchmarks/bench_suite.py [--markdown]
    python benchmarks/bench_suite.py --select tests/test_readme.py     # a part of the suite (a smoke test)

The project's HEAD is cloned into a temporary folder (``git clone``: no numba cache, no ``__pycache__``;
``../shared`` is not beside the clone, as on a newcomer's machine), and in it, one after the other:

1. ``python -m pytest -q`` (the README's command, the default tier): the first run compiles every kernel;
2. ``python -m pytest -q -m slow`` (the slow tier alone; the kernels are cached by then);
3. ``python -m pytest -q`` again (what every later run of the default tier costs, the cache warm).

For each: wall time, CPU time (user + system of pytest and every process it started, from
``getrusage(RUSAGE_CHILDREN)``), the test counts of pytest's last line and the load average before and
after; wall time depends on what else the machine runs, CPU time much less.  The clone runs its own code
(``PYTHONPATH`` is the clone).  Exits 1 when a run fails (a test failure is not a figure).
"""
from __future__ import annotations

import argparse
import os
import platform
import re
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))
from report import print_table  # noqa: E402

RUNS = (("default tier, fresh clone (compiles the kernels)", []), ("slow tier alone (-m slow)", ["-m", "slow"]),
        ("default tier again (cache warm)", []))


def _cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--select", nargs="*", default=[], help="test files or node ids (default: the whole suite)")
    ap.add_argument("--markdown", action="store_true")
    a = ap.parse_args()
    commit = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True,
                            text=True).stdout.strip()
    load0 = os.getloadavg()[0]
    rows, failed = [], []
    with tempfile.TemporaryDirectory(prefix="phantom-eos-suite-") as tmp:
        clone = Path(tmp) / "phantom-eos"
        subprocess.run(["git", "clone", "-q", str(ROOT), str(clone)], check=True)
        env = dict(os.environ, PYTHONPATH=str(clone))
        env.pop("NUMBA_CACHE_DIR", None)
        env.pop("PHANTOM_EOS_SHARED", None)
        for label, extra in RUNS:
            cmd = [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", *extra, *a.select]
            l0, c0, t0 = os.getloadavg()[0], _cpu(), time.perf_counter()
            res = subprocess.run(cmd, cwd=clone, env=env, capture_output=True, text=True)
            wall, cpu, l1 = time.perf_counter() - t0, _cpu() - c0, os.getloadavg()[0]
            last = (res.stdout.strip().splitlines() or [""])[-1].strip("= ")
            last = re.sub(r" in [\d.]+s.*$", "", last)
            if res.returncode not in (0, 5) or (res.returncode == 5 and not extra):
                failed.append(f"{label}: exit {res.returncode}: {last}")
            rows.append([label, "python -m pytest -q " + " ".join(extra + a.select), f"{wall:.0f}", f"{cpu:.0f}",
                         last, f"{l0:.2f} -> {l1:.2f}"])
        shutil.rmtree(clone, ignore_errors=True)
    head = (f"date {time.strftime('%Y-%m-%d %H:%M')}, {platform.machine()} {os.cpu_count()} cores, load "
            f"{load0:.2f} -> {os.getloadavg()[0]:.2f}; a fresh clone of commit {commit}, without ../shared")
    cols = ["run", "command", "wall s", "CPU s (user+sys)", "tests", "load average"]
    print_table(head, cols, rows, a.markdown)
    if failed:
        sys.exit("bench_suite: " + "; ".join(failed))


if __name__ == "__main__":
    main()
