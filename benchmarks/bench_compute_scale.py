"""compute() per particle against N (issue 23 target 1): does the cost per particle grow with N?

    python benchmarks/bench_compute_scale.py [--n 1000000 10000000 100000000] [--ieos 2 3 12 20] [--reps 5]
                                             [--seconds 20 --max-reps 15]

For each ieos and N, in this one process: untimed calls (kernels loaded, the heap and the buffers touched), then --reps
calls each way (more for a cheap cell with --seconds: as many as fit in that many seconds per mode by the untimed
``out=`` call's time, up to --max-reps; column 'calls'), interleaved: with fresh output arrays (compute() allocates them) and with ``out=`` (buffers
made once by ``api.output_buffers`` and reused).  Per call: wall time, and the load-independent counts
``resource.getrusage(RUSAGE_SELF)`` gives: minor page faults (first touches of fresh memory; with
transparent huge pages one fault may stand for 2 MB, so the count is also given with huge pages off for
numpy's arrays, ``--no-huge``) and system CPU time.  Columns: ns/particle min and median, the median's
ratio to the same mode's smallest N, minor faults per particle, system and user ns per particle (medians).
One thread (``threads=1``): the per-particle cost, not the split.  Inputs: ieos 2 (rho, u), 3 (rho, xyz),
12 and 20 (rho, u; solar units: P, cs, T asked for).  Memory: about (inputs + 2 x outputs) x 8 bytes x N
(1e8 particles: ~6 GB for ieos 12).  Quote with the date, machine and load printed in the header.
"""
from __future__ import annotations

import argparse
import os
import platform
import resource
import statistics
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE))

from report import print_table, repeats_within  # noqa: E402

import phantomeos_cli as pe  # noqa: E402
from phantomeos_cli import api, memory  # noqa: E402

SOLAR = {"udist": 1.496e13, "umass": 1.9891e33, "utime": 5.0226e6}


def inputs(ieos: int, n: int) -> tuple[np.ndarray, dict]:
    rng = np.random.default_rng(ieos)
    if ieos == 3:
        rho = rng.uniform(1e-3, 1.0, n)
        xyz = rng.normal(size=(n, 3)) * 10.0
        return rho, {"xyz": xyz, "params": {"polyk": 1e-3, "qfacdisc": 0.25}}
    if ieos in (12, 20):
        rho = 10.0 ** rng.uniform(-12, -6, n)  # code units of SOLAR: ~6e-12..6e-6 g/cm^3
        u = 10.0 ** rng.uniform(-3, 0, n)
        return rho, {"u": u, "units": SOLAR, "quantities": ["pressure", "sound_speed", "temperature"]}
    rho = rng.uniform(1e-3, 1.0, n)
    return rho, {"u": rng.uniform(0.1, 2.0, n), "params": {"gamma": 5 / 3}}


def one_call(ieos: int, rho, kw: dict) -> tuple[float, int, float, float]:
    a = resource.getrusage(resource.RUSAGE_SELF)
    t = time.perf_counter()
    res = pe.compute(ieos, rho, threads=1, **kw)
    t = time.perf_counter() - t
    b = resource.getrusage(resource.RUSAGE_SELF)
    del res
    return t, b.ru_minflt - a.ru_minflt, b.ru_stime - a.ru_stime, b.ru_utime - a.ru_utime


def calls_text(a) -> str:
    if a.seconds <= 0:
        return f"{a.reps} calls"
    return f"{a.reps} to {max(a.reps, a.max_reps)} calls (as many as fit in {a.seconds:g} s by the untimed call)"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=float, nargs="+", default=[1e6, 1e7, 1e8])
    ap.add_argument("--ieos", type=int, nargs="+", default=[2, 3, 12, 20])
    ap.add_argument("--reps", type=int, default=5, help="calls per mode and cell, at least")
    ap.add_argument("--seconds", type=float, default=0.0,
                    help="more calls for cheap cells: as many as fit in this many seconds per mode (by the untimed "
                         "out= call), up to --max-reps; 0: exactly --reps")
    ap.add_argument("--max-reps", type=int, default=15)
    ap.add_argument("--no-huge", action="store_true",
                    help="numpy's arrays without transparent huge pages (fault counts then count 4 kB pages)")
    ap.add_argument("--default-malloc", action="store_true",
                    help="leave glibc's malloc thresholds alone (by default the process calls "
                         "phantomeos_cli.memory.keep_block_memory(), as the command line does)")
    ap.add_argument("--markdown", action="store_true")
    a = ap.parse_args()
    if not a.default_malloc:
        memory.keep_block_memory()  # the library leaves the allocator to its caller (memory.py): we opt in
    if a.no_huge:
        np._core.multiarray._set_madvise_hugepage(False)
    load0 = os.getloadavg()
    rows = []
    for ieos in a.ieos:
        base = {}
        for n in sorted(int(x) for x in a.n):
            rho, kw = inputs(ieos, n)
            first = pe.compute(ieos, rho, threads=1, **kw)
            out = api.output_buffers(list(first), n, diagnostics=first.iterations is not None)
            del first
            t = time.perf_counter()
            pe.compute(ieos, rho, threads=1, **kw, out=out)  # the buffers' own first touch, untimed
            t = time.perf_counter() - t
            reps = repeats_within(a.reps, t, a.seconds, a.max_reps)
            runs: dict = {"fresh": [], "out=": []}
            for _ in range(reps):
                runs["fresh"].append(one_call(ieos, rho, kw))
                runs["out="].append(one_call(ieos, rho, dict(kw, out=out)))
            for mode, rs in runs.items():
                ns = [1e9 * t / n for t, *_ in rs]
                med = statistics.median(ns)
                base.setdefault(mode, med)
                rows.append([str(ieos), f"{n:.0e}", mode, str(reps), f"{min(ns):.2f}", f"{med:.2f}", f"{med / base[mode]:.2f}",
                             f"{statistics.median(f for _, f, _, _ in rs) / n:.5f}",
                             f"{1e9 * statistics.median(s for _, _, s, _ in rs) / n:.2f}",
                             f"{1e9 * statistics.median(u for _, _, _, u in rs) / n:.2f}"])
            del rho, kw, out
    load1 = os.getloadavg()
    thp = Path("/sys/kernel/mm/transparent_hugepage/enabled")
    thp_text = thp.read_text().strip() if thp.is_file() else "unknown"
    head = (f"date {time.strftime('%Y-%m-%d %H:%M')}, {platform.machine()} {os.cpu_count()} cores, load "
            f"{load0[0]:.2f} -> {load1[0]:.2f} (1-min), {load1[1]:.2f} (5-min); threads=1; "
            f"malloc {'glibc default' if a.default_malloc else 'keep_block_memory()'}; "
            f"{calls_text(a)} per mode, interleaved; block {api.BLOCK} particles; transparent huge pages: {thp_text}"
            f"{', off for numpy (--no-huge)' if a.no_huge else ''}")
    cols = ["ieos", "N", "outputs", "calls", "ns/particle min", "ns/particle median", "median / smallest N",
            "minor faults/particle", "sys ns/particle", "user ns/particle"]
    print_table(head, cols, rows, a.markdown)


if __name__ == "__main__":
    main()
