"""Model only what a scene needs: time and peak memory of a full recompute against a `R < 10` selection and a
map of a 10% window, on a generated ieos 3 disc dump (benchmarks/make_big_dump.py), each in a fresh process.

    python benchmarks/bench_selection.py [--n 10000000] [--dir /tmp/phantom-eos-bigdumps] [--markdown]

The disc's radii are log-uniform in [0.1, 100] code units (rho ~ R^-2.25, so h ~ R^0.75), so `R < 10` keeps
about two thirds of the particles; the map's window is x in [10, 40], y in [-15, 15] (15 % of the disc's
extent per axis), and the EOS is evaluated for the particles within 2h of it.  The table gives the particles
each one evaluated, wall time and peak RSS above an interpreter that loaded the same modules.
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE))

from make_big_dump import make  # noqa: E402

CHILD = r"""
import json, resource, sys, time
import numpy as np
import phantomeos_cli as pe
from phantomeos_cli.pipeline import recompute_to_file
from phantomeos_cli.analysis.plots import plot
from phantomeos_cli.memory import keep_block_memory
keep_block_memory()  # as the command line's process does (the library leaves the allocator to its caller)
pe.compute(3, np.ones(4), xyz=np.ones((4, 3)), params={"polyk": 1e-3})
base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
what, dump, out = sys.argv[1], sys.argv[2], sys.argv[3]
t0 = time.perf_counter()
if what == "full":
    s = recompute_to_file(dump, out, threads=1); n = s.n
elif what == "select":
    s = recompute_to_file(dump, out, threads=1, select="R < 10"); n = s.n
else:
    _, info = plot(dump, out, kind="map", window=(10.0, 40.0, -15.0, 15.0), size=(400, 300), dpi=50)
    n = info["n_evaluated"]
t = time.perf_counter() - t0
print(json.dumps({"seconds": t, "n": n, "peak_kb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, "base_kb": base}))
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=10_000_000)
    ap.add_argument("--dir", type=Path, default=Path("/tmp/phantom-eos-bigdumps"))
    ap.add_argument("--markdown", action="store_true")
    a = ap.parse_args()
    load0 = os.getloadavg()[0]
    dump = make(a.dir, a.n, 3)
    # an untimed pass of each on a small dump first: the first process ever to run a kernel compiles it
    # into numba's cache (benchmarks/bench_startup.py measures that); the table is what every later run costs
    small = make(a.dir, 20_000, 3)
    for what, out in (("full", a.dir / "w.h5"), ("select", a.dir / "w.h5"), ("map", a.dir / "w.png")):
        subprocess.run([sys.executable, "-c", CHILD, what, str(small), str(out)], capture_output=True, check=True)
        out.unlink(missing_ok=True)
    rows = []
    failures: list[str] = []
    for what, label, out in (("full", "full recompute", a.dir / "full.h5"),
                             ("select", "--select 'R < 10'", a.dir / "sel.h5"),
                             ("map", "map of the window x in [10, 40], y in [-15, 15]", a.dir / "map.png")):
        res = subprocess.run([sys.executable, "-c", CHILD, what, str(dump), str(out)], capture_output=True, text=True)
        if res.returncode:  # reported, and the script exits 1 at the end
            print(f"# {label} failed: {res.stderr[-400:]}", file=sys.stderr)
            failures.append(label)
            continue
        r = json.loads(res.stdout.strip().splitlines()[-1])
        rows.append((label, r["n"], r["seconds"], (r["peak_kb"] - r["base_kb"]) / 1024))
        out.unlink(missing_ok=True)
    load1 = os.getloadavg()[0]
    head = (f"date {time.strftime('%Y-%m-%d %H:%M')}, {platform.machine()} {os.cpu_count()} cores, load {load0:.2f} -> "
            f"{load1:.2f}; ieos 3 disc of {a.n:.0e} particles; one thread; peak RSS above the loaded interpreter")
    if a.markdown:
        print(head + "\n")
        print("| what | particles evaluated | wall s | peak MB |")
        print("|---|---|---|---|")
        for label, n, t, mb in rows:
            print(f"| {label} | {n} | {t:.2f} | {mb:.0f} |")
    else:
        print("# " + head)
        for label, n, t, mb in rows:
            print(f"{label:>36}  {n:>10} particles  {t:7.2f} s  {mb:7.0f} MB")
    if failures:
        sys.exit(f"bench_selection: {len(failures)} run(s) failed: {'; '.join(failures)}")


if __name__ == "__main__":
    main()
