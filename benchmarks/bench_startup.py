"""Start-up: `phantom-eos recompute` of a small sample dump in fresh processes, per ieos; prints a table.

    python benchmarks/bench_startup.py [--repeats 9] [--ieos 2 12 20 3] [--markdown]

A small dump costs almost nothing to compute, so the wall time of a fresh process is its start-up:
the interpreter, the imports (numba's among them) and the loading of the EOS's compiled kernels from
numba's cache.  For each ieos the sample star (sample_dumps/star_00000, u stored; ``--set ieos=N``, the
disc's sample for the locally isothermal ones) is recomputed:

* "first process": with an empty numba cache (NUMBA_CACHE_DIR set to a new folder), so the kernels
  are compiled and written to it;
* "later processes": the median and min of ``--repeats`` more runs with that cache (each loads the
  kernels, compiles nothing): what every run after the first pays.  They run in rounds, every ieos once per
  round (and the imports-only process), so that a busy spell of the machine is shared by every row;
* "imports only": a process that imports the program's module (``phantomeos_cli.__main__``: the command
  line, with one BLAS thread, see ``phantomeos_cli/blas.py``) and numba (as the program imports it) and exits;
* the machine's floors, in the same rounds: ``python -c pass`` (the interpreter), ``import numpy`` (one BLAS
  thread, as the program starts it) and a numba program's floor: numpy, numba (imported as the package
  imports it, without scipy and PyYAML) and one trivial ``cache=True`` kernel loaded by numba's own cache
  loading (its context refresh included, see ``phantomeos_cli/eos/backend.py``) and called.  Each ieos's
  row gives its median over the imports-only process and over ``import numpy``: the machine's speed
  changes from hour to hour (the same recompute took 0.45 s and 0.9 s on one day here), and these columns
  change much less with it;
* load-independent columns: the CPU time (user + system) of the later processes, and the modules a
  recompute imports (all, and the EOS modules: only the dump's family is loaded);
* where that CPU time goes (median of ``--repeats`` more processes, each timing its own stages with
  ``time.process_time``, the CPU of every thread), in the order a recompute imports them: ``import numpy``
  (with the program's one BLAS thread), the command line's modules,
  numba (as ``phantomeos_cli.eos.backend`` imports it in the program: without scipy and PyYAML, with
  importlib.metadata and numba.experimental lazy), and the command itself, run
  as the program runs it (reading, the EOS family's module, the kernels and numba's runtime from the cache,
  writing); and whether ``scipy.linalg`` was imported (it is when numba's context
  refresh runs, i.e. when something was compiled: see ``phantomeos_cli/eos/backend.py``).

Bytecode is written once under a private PYTHONPYCACHEPREFIX (PYTHONDONTWRITEBYTECODE is dropped for the
children), as an installed package has it.

The kernel cache is numba's; see docs/DEVELOPING.md.
"""
from __future__ import annotations

import argparse
import os
import platform
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))
from report import print_table  # noqa: E402

SAMPLES = ROOT / "sample_dumps"
CASES = {2: ("star_00000", []), 12: ("star_00000", ["--set", "ieos=12"]), 20: ("star_00000", ["--set", "ieos=20"]),
         3: ("disc_00000", []), 14: ("cbdisc_00000", [])}


CPU: list = []  # user + system seconds of each timed child (load-independent, unlike wall time)

COUNT = r"""
import sys
from phantomeos_cli.__main__ import main  # the console script's module
sys.argv = ["phantom-eos", *sys.argv[1:]]
try:
    main()  # as the program runs it (argv None: numba's scan for extension packages skipped)
except SystemExit as e:
    assert not e.code, e.code
print(len(sys.modules), sum(m.startswith("phantomeos_cli.eos.") for m in sys.modules))
"""


STAGES = r"""
import sys, time
from phantomeos_cli.blas import single_threaded_blas
from phantomeos_cli.own_process import claim
claim()  # as the program's module (phantomeos_cli.__main__) does: numba imported with two modules lazy
single_threaded_blas()  # as the program's module does before numpy loads
T = time.process_time  # the whole process's CPU: BLAS's threads count too
t = [T()]
import numpy
t.append(T())
from phantomeos_cli.cli.main import main
t.append(T())
from phantomeos_cli.eos import backend  # numba, as the package imports it (eos/backend.py: _import_numba)
t.append(T())
sys.argv = ["phantom-eos", *sys.argv[1:]]
try:
    main()  # as the program runs it (argv None)
except SystemExit as e:
    assert not e.code, e.code
t.append(T())
print(*(f"{b - a:.4f}" for a, b in zip(t, t[1:])), int("scipy.linalg" in sys.modules))
"""


FLOOR_KERNEL = """
import numba

@numba.njit(cache=True, nogil=True, error_model="numpy")
def twice(x):
    return 2.0 * x
"""

FLOOR = r"""
import sys
sys.path.insert(0, sys.argv[1])
import numpy
blocked = [m for m in ("scipy", "yaml") if m not in sys.modules]
for m in blocked:
    sys.modules[m] = None  # as phantomeos_cli.eos.backend imports numba
import numba
for m in blocked:
    del sys.modules[m]
import floor_kernel
assert floor_kernel.twice(1.5) == 3.0
"""


def _timed(cmd: list[str], env: dict) -> float:
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(cmd, env=env, check=True, capture_output=True)
    t = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    CPU.append(r1.ru_utime - r0.ru_utime + r1.ru_stime - r0.ru_stime)
    return t


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=9)
    ap.add_argument("--ieos", type=int, nargs="+", default=[2, 12, 20, 3, 14], choices=sorted(CASES))
    ap.add_argument("--markdown", action="store_true")
    a = ap.parse_args()
    load0 = os.getloadavg()[0]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        # bytecode as an installed package has it (PYTHONDONTWRITEBYTECODE would recompile every module of
        # the project in every process): written once under a private prefix, nothing written in the tree
        env = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
        # every process runs this tree's code: the ``phantom-eos`` entry point imports the installed package,
        # ``python -c`` the one in the working folder, and in a clone beside the installed checkout these
        # differ (another source path is another numba cache entry: a compilation, and scipy.linalg)
        env.update(NUMBA_CACHE_DIR=str(Path(tmp) / "numba-cache"), PYTHONPYCACHEPREFIX=str(Path(tmp) / "pyc"),
                   PYTHONPATH=os.pathsep.join(filter(None, (str(ROOT), env.get("PYTHONPATH")))))
        cmds, envs, first, later, cpus = {}, {}, {}, {}, {}
        for ieos in a.ieos:
            dump, extra = CASES[ieos]
            envs[ieos] = dict(env, NUMBA_CACHE_DIR=str(Path(tmp) / f"numba-cache-{ieos}"))
            cmds[ieos] = [str(Path(sys.executable).parent / "phantom-eos"), "recompute", str(SAMPLES / dump), "-o",
                          str(Path(tmp) / f"out{ieos}.h5"), "--force", "--quiet", "--no-history", "-j", "1", *extra]
            first[ieos] = _timed(cmds[ieos], envs[ieos])
            later[ieos], cpus[ieos] = [], []
        # the later processes in rounds (each round: the imports-only process, then every ieos once), so that a
        # busy minute of the machine falls on every column alike rather than on one ieos's block of runs
        (Path(tmp) / "floor_kernel.py").write_text(FLOOR_KERNEL)
        env_floor = dict(env, OPENBLAS_NUM_THREADS="1", NUMBA_CACHE_DIR=str(Path(tmp) / "numba-cache-floor"))
        floor_cmd = [sys.executable, "-c", FLOOR, tmp]
        _timed(floor_cmd, env_floor)  # compiles the floor's kernel into its cache
        imports, bare, with_numpy, floor = [], [], [], []
        for _ in range(a.repeats):
            bare.append(_timed([sys.executable, "-c", "pass"], env))
            with_numpy.append(_timed([sys.executable, "-c", "import numpy"], env_floor))
            floor.append(_timed(floor_cmd, env_floor))
            imports.append(_timed([sys.executable, "-c", "import phantomeos_cli.__main__, phantomeos_cli.eos.backend"],
                                  env))
            for ieos in a.ieos:
                later[ieos].append(_timed(cmds[ieos], envs[ieos]))
                cpus[ieos].append(CPU[-1])
        for ieos in a.ieos:
            dump, extra = CASES[ieos]
            cmd, env_i = cmds[ieos], envs[ieos]
            stages = [subprocess.run([sys.executable, "-c", STAGES, *cmd[1:]], env=env_i, check=True,
                                     capture_output=True, text=True).stdout.split() for _ in range(a.repeats)]
            split = [statistics.median(float(x[k]) for x in stages) for k in range(4)]
            linalg = "yes" if any(x[4] == "1" for x in stages) else "no"
            counted = subprocess.run([sys.executable, "-c", COUNT, *cmd[1:]], env=env_i, check=True,
                                     capture_output=True, text=True).stdout.split()
            rows.append((ieos, dump + (" " + " ".join(extra) if extra else ""), first[ieos],
                         statistics.median(later[ieos]), min(later[ieos]), statistics.median(cpus[ieos]), counted[-2],
                         counted[-1], split, linalg))
    load1 = os.getloadavg()[0]
    med = statistics.median
    fl, npy, imp = med(floor), med(with_numpy), med(imports)
    head = (f"date {time.strftime('%Y-%m-%d %H:%M')}, {platform.machine()} {os.cpu_count()} cores, load {load0:.2f} -> "
            f"{load1:.2f}; medians over {a.repeats} processes each, in the same rounds: python -c pass "
            f"{med(bare):.3f} s, import numpy {npy:.3f} s, a numba program's floor (numpy, numba and one cached kernel, "
            f"numba's own loading) {fl:.3f} s, imports only (numba + the command line) {imp:.3f} s "
            f"(min {min(imports):.3f} s)")
    cols = ["ieos", "dump", "first process s (compiles)", "later processes s, median", "min",
            "over imports only s", "/ import numpy",
            "later CPU s (user + sys), median", "CPU s: numpy / CLI / numba / command (in-process)",
            "scipy.linalg imported", "modules imported", "of them phantomeos_cli.eos.*"]
    lines = [[str(i), d, f"{f:.2f}", f"{m:.2f}", f"{mn:.2f}", f"{m - imp:.3f}", f"{m / npy:.2f}", f"{c:.2f}",
              " / ".join(f"{x:.2f}" for x in sp), li, nm, ne] for i, d, f, m, mn, c, nm, ne, sp, li in rows]
    print_table(head, cols, lines, a.markdown)


if __name__ == "__main__":
    main()
