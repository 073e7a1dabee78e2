"""Scale: a streamed `phantom-eos recompute` against N, end to end, in fresh processes; prints a table.

    python benchmarks/bench_scale.py [--n 1000000 10000000 100000000] [--ieos 2 12 20] [--dir /tmp/bigdumps]
                                     [--drop-cache]

For each N: a native dump with only the columns the EOS needs (benchmarks/make_big_dump.py; kept in --dir),
then, each in its own process, interleaved and repeated (a recompute runs twice in its process: cold, paying
the imports and the loading of the kernels from numba's cache, then warm):
* the I/O floor, the same minute: `cat DUMP > /dev/null` (every byte of the dump) plus `dd` writing as many
  bytes as the recompute's output has, each a fresh process; the page cache state of the dump before each
  timed read is measured (fincore) and printed; --drop-cache drops the dump's pages first (posix_fadvise,
  this file only, no root);
* the no-EOS pass: the same streamed pass with nothing computed: the EOS's columns read in the recompute's
  chunks (at the records' offsets), as many float64 datasets appended chunk by chunk with h5py as the
  recompute writes them (no chunk cache, whole chunks direct, on a writer thread), timed cold
  then warm in its process as the recompute is (issue 24; the warm run is also divided by its warm pass);
* `phantom-eos recompute DUMP --profile` with 1 and 2 threads: wall time, its split (read, density, EOS in
  thread-seconds; write), and peak memory: the child's max RSS minus the RSS of a process that imported
  the same modules and loaded the kernels (the interpreter's share).
Columns: ieos, N, sizes, floor s (read + write), the no-EOS pass, recompute s (cold and warm, 1 and 2
threads), ratios to the floor, the 1-to-2-thread speedup (issue 23 target 4: >= 1.6 for ieos 12 and 20, >= 1
for ieos 2), peak MB above the interpreter, the warm split, and how much of the dump was cached.  Quote with the date, machine and load printed in the header.
Rounds alternate which thread setting runs first; --seconds gives a cell whose rounds are short more of them.
Before every timed write (dd, the no-EOS pass, the recompute cold and warm) the previous output is removed
and the page cache synced, untimed (fresh_target): each writes a new file with nothing dirty.  The split's
write is the writer thread's time, which overlaps the next chunk's EOS (pipeline._WriteBehind).
"""
from __future__ import annotations

import argparse
import json
import os
import platform
import re
import statistics
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE))

from make_big_dump import make  # noqa: E402
from report import print_table, repeats_within  # noqa: E402

PY = sys.executable

BASELINE = r"""
import resource, json, numpy as np, h5py
import phantomeos_cli.cli, phantomeos_cli.batch, phantomeos_cli.pipeline
from phantomeos_cli.analysis.stats import RunningStats
RunningStats().update(np.ones(10))
import phantomeos_cli as pe
pe.compute({ieos}, np.ones(10), u=np.ones(10), xyz=np.ones((10, 3)), params={{"gamma": 5/3, "polyk": 1e-3}})
print(json.dumps({{"maxrss_kb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss}}))
"""

FLOOR = r"""
import resource, json, time, numpy as np, h5py, sys
from phantomeos_cli.io.native import scan, particle_columns, read_array
from phantomeos_cli.planning import DEFAULT_CHUNK
from phantomeos_cli.io.write_h5 import H5_CHUNK_ROWS, put_rows
from concurrent.futures import ThreadPoolExecutor
import os
secs = []
for _ in range(2):  # cold, then warm in the same process: as RUN times the recompute it is the floor of
    if os.path.exists(sys.argv[2]):
        os.unlink(sys.argv[2])
    os.sync()
    t0 = time.perf_counter()
    lay = scan(sys.argv[1]); cols = particle_columns(lay)
    n = lay.n_particles
    cr = max(1, min(n, H5_CHUNK_ROWS))
    def put(a, b, out):  # as the recompute writes: no chunk cache, whole chunks direct, on a writer thread
        for d in ds:
            d.resize((b,))
            put_rows(d, a, out, cr)
    with h5py.File(sys.argv[2], "w", rdcc_nbytes=0) as f, ThreadPoolExecutor(1) as pool:
        ds = [f.create_dataset(f"q{{q}}", shape=(0,), maxshape=(None,), dtype=np.float64, chunks=(cr,))
              for q in range({nout})]
        pending = None
        for a in range(0, n, DEFAULT_CHUNK):  # the recompute's chunks (and HDF5 chunks): read once, append
            b = min(a + DEFAULT_CHUNK, n)
            arrs = {{name: read_array(lay, pieces[0][1], a, b) for name, pieces in cols.items()}}
            out = np.asarray(arrs["h"], dtype=np.float64)
            if pending is not None:
                pending.result()
            pending = pool.submit(put, a, b, out)
        if pending is not None:
            pending.result()
    secs.append(time.perf_counter() - t0)
print(json.dumps({{"seconds": secs[0], "warm_seconds": secs[1],
                  "maxrss_kb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss}}))
"""

RUN = r"""
import os, resource, json, sys, time
from phantomeos_cli.cli import main
out = sys.argv[sys.argv.index("-o") + 1]
secs = []
for _ in range(2):  # cold (a fresh process: imports, kernels loaded from numba's cache), then warm
    if os.path.exists(out):  # untimed, as before every timed write (see fresh_target)
        os.unlink(out)
    os.sync()
    t0 = time.perf_counter()
    try:
        main(sys.argv[1:])
    except SystemExit as e:
        if e.code: raise
    secs.append(time.perf_counter() - t0)
print(json.dumps({"seconds": secs[0], "warm_seconds": secs[1],
                  "maxrss_kb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss}))
"""


def _child(code: str, *args) -> tuple[dict, str]:
    res = subprocess.run([PY, "-c", code, *map(str, args)], capture_output=True, text=True, check=True)
    last = res.stdout.strip().splitlines()[-1]
    return json.loads(last), res.stdout + res.stderr


def resident(path: Path) -> str:
    """The share of ``path``'s bytes in the page cache now (util-linux fincore), or 'unknown'."""
    try:
        res = subprocess.run(["fincore", "--bytes", "--noheadings", "--output", "RES", str(path)],
                             capture_output=True, text=True, check=True)
        return f"{100 * int(res.stdout.split()[0]) / max(path.stat().st_size, 1):.0f}%"
    except (OSError, ValueError, IndexError, subprocess.CalledProcessError):
        return "unknown"


def drop_cache(path: Path) -> None:
    """Ask the kernel to drop ``path``'s pages from the page cache (this file only: posix_fadvise DONTNEED;
    no root needed, other processes' caches untouched; the kernel may keep some, the table says how much)."""
    fd = os.open(path, os.O_RDONLY)
    try:
        os.posix_fadvise(fd, 0, 0, os.POSIX_FADV_DONTNEED)
    finally:
        os.close(fd)


def fresh_target(*paths: Path) -> None:
    """Before every timed write (dd, the no-EOS pass, each recompute, cold and warm): every previous output
    removed (its dirty pages dropped, never written back) and ``sync``, untimed.  Every contender then
    writes a new file into a page cache with nothing dirty, and no other output's writeback just before
    it.  Writing after the previous 4 GB output had been written back (replaced with ``--force``, or
    synced) made the next writer twice as slow: a 1e8 recompute took 7.7-8.0 s after a sync of the
    previous output against 3.3-3.6 s after its removal (in-process, alternating), and dd took 6.557 s
    after a recompute's output was synced against 4.173 and 2.386 s in two later runs that removed it first,
    so the table depended on what ran before each cell."""
    for path in paths:
        path.unlink(missing_ok=True)
    os.sync()


def io_floor(dump: Path, nbytes: int, scratch: Path, *others: Path) -> tuple[float, float]:
    """Seconds to read the dump's bytes (cat to /dev/null) and to write ``nbytes`` (dd from /dev/zero, 1 MiB
    blocks, no fsync: the recompute does not fsync either), each a fresh process, as a shell would."""
    fresh_target(scratch, *others)
    t0 = time.perf_counter()
    subprocess.run(["cat", str(dump)], stdout=subprocess.DEVNULL, check=True)
    t1 = time.perf_counter()
    count = max(-(-nbytes // (1 << 20)), 1)
    subprocess.run(["dd", "if=/dev/zero", f"of={scratch}", "bs=1M", f"count={count}", "status=none"], check=True)
    t2 = time.perf_counter()
    scratch.unlink(missing_ok=True)
    return t1 - t0, t2 - t1


def processes_per_cell(n: int, repeats: int, repeats_small: int | None) -> int:
    """Fresh processes per cell: ``repeats_small`` up to 1e7 particles when given, else ``repeats``."""
    k = repeats if repeats_small is None or n > 10_000_000 else repeats_small
    if k < 1:
        raise ValueError(f"--repeats and --repeats-small are numbers of processes, at least 1 (got {k})")
    return k


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, nargs="+", default=[1_000_000, 10_000_000])
    ap.add_argument("--ieos", type=int, nargs="+", default=[2])
    ap.add_argument("--dir", type=Path, default=Path("/tmp/phantom-eos-bigdumps"))
    ap.add_argument("--repeats", type=int, default=3, help="fresh processes per cell (each arm), interleaved")
    ap.add_argument("--repeats-small", type=int, default=None, metavar="K",
                    help="fresh processes per cell for N <= 1e7 (default: --repeats); a whole recompute of 1e7 "
                         "particles takes about 0.2 s, and the same call varies by 15-20%% from one process to "
                         "the next, so the small sizes need more processes for a "
                         "median that a 1.5x target can be read from, and cost seconds")
    ap.add_argument("--seconds", type=float, default=0.0,
                    help="more processes for a cell whose rounds are short: as many rounds as fit in this many "
                         "seconds by the first round's time, up to --max-repeats (0: exactly --repeats); the "
                         "cheap EOS at 5e7 and 1e8 then has a median of several processes, not of two")
    ap.add_argument("--max-repeats", type=int, default=6)
    ap.add_argument("--drop-cache", action="store_true",
                    help="drop the dump's pages from the page cache before every timed read (cat and recompute)")
    ap.add_argument("--markdown", action="store_true")
    a = ap.parse_args()
    try:  # before any dump is made
        for n in a.n:
            processes_per_cell(n, a.repeats, a.repeats_small)
    except ValueError as exc:
        ap.error(str(exc))
    load0 = os.getloadavg()[0]
    rows = []
    base = {}
    for ieos in a.ieos:
        base[ieos], _ = _child(BASELINE.format(ieos=ieos))
        # an untimed recompute of a small dump first: the first process ever to run a kernel compiles it into
        # numba's cache (benchmarks/bench_startup.py measures that); the table is what every later run costs
        small = make(a.dir, 10_000, ieos)
        for th in (1, 2):
            _child(RUN, "recompute", small, "-o", a.dir / "warmup.h5", "--force", "--quiet", "-j", "1",
                   "--threads", th, "--no-history")
        (a.dir / "warmup.h5").unlink(missing_ok=True)
        for n in a.n:
            dump = make(a.dir, n, ieos)
            out = a.dir / "out.h5"
            # a run stopped before its own unlink below leaves the results of another dump here, which
            # recompute rightly refuses to replace (--force replaces only this dump's own results)
            out.unlink(missing_ok=True)
            nout = 4  # density, pressure, sound_speed, temperature
            floor, nopass, nopass_warm, runs, warm, cached = [], [], [], {1: [], 2: []}, {1: [], 2: []}, []
            split = {}
            reps = processes_per_cell(n, a.repeats, a.repeats_small)
            i = 0
            while i < reps:
                started = time.perf_counter()
                for th in ((1, 2) if i % 2 == 0 else (2, 1)):  # neither setting always runs first
                    if a.drop_cache:
                        drop_cache(dump)
                    cached.append(resident(dump))
                    fresh_target(out, a.dir / "dd.out")
                    r, text = _child(RUN, "recompute", dump, "-o", out, "--force", "--quiet", "--profile", "-j",
                                     "1", "--threads", th, "--no-history")
                    runs[th].append((r["seconds"], r["maxrss_kb"]))
                    warm[th].append(r["warm_seconds"])
                    m = re.findall(r"read ([\d.]+) s, density ([\d.]+) s, EOS ([\d.]+) s .*write ([\d.]+) s", text)
                    if m:  # the cold run's split, then the warm run's
                        split[th] = tuple(float(x) for x in m[0]) + tuple(float(x) for x in m[-1])
                nbytes = out.stat().st_size
                if a.drop_cache:
                    drop_cache(dump)
                cached.append(resident(dump))
                floor.append(io_floor(dump, nbytes, a.dir / "dd.out", out))
                fresh_target(out, a.dir / "dd.out")
                f, _ = _child(FLOOR.format(nout=nout + 1), dump, out)
                nopass.append(f["seconds"])
                nopass_warm.append(f["warm_seconds"])
                if i == 0:
                    reps = repeats_within(reps, time.perf_counter() - started, a.seconds, a.max_repeats)
                i += 1
            out.unlink(missing_ok=True)
            rd, wr = statistics.median(x for x, _ in floor), statistics.median(y for _, y in floor)
            fl = statistics.median(x + y for x, y in floor)
            t1 = statistics.median(t for t, _ in runs[1])
            t2 = statistics.median(t for t, _ in runs[2])
            w1, w2 = statistics.median(warm[1]), statistics.median(warm[2])
            peak = max(kb for th in runs for _, kb in runs[th]) - base[ieos]["maxrss_kb"]
            rows.append((ieos, n, dump.stat().st_size, nbytes, rd, wr, fl,
                         (statistics.median(nopass), statistics.median(nopass_warm)), t1, t2, w1, w2,
                         peak / 1024, split.get(1), sorted(set(cached)), reps))
    load1 = os.getloadavg()[0]
    head = (f"date {time.strftime('%Y-%m-%d %H:%M')}, {platform.machine()} {os.cpu_count()} cores, load {load0:.2f} -> "
            f"{load1:.2f}; medians of fresh processes per cell (column 'processes'); page cache: "
            f"{'the dump dropped (posix_fadvise) before every timed read' if a.drop_cache else 'as left by the previous read (not dropped)'}"
            f"; the I/O floor is `cat DUMP > /dev/null` plus `dd` of the output's bytes, the same minute; interpreter "
            f"baseline {max(b['maxrss_kb'] for b in base.values()) / 1024:.0f} MB")
    cols = ["ieos", "N", "dump MB", "output MB", "floor s (cat + dd)", "no-EOS pass s (cold/warm)", "cold 1 thr s", "cold 2 thr s",
            "warm 1 thr s", "warm 2 thr s", "cold/floor 1 thr", "warm/floor 1 thr", "warm/floor 2 thr",
            "warm 1 thr / no-EOS warm", "warm 1 thr / 2 thr", "peak MB above interpreter", "split 1 thr warm (read/density/EOS/write s)",
            "dump cached before reads", "processes"]
    fmt_split = lambda s: "/".join(f"{x:.3f}" for x in s) if s else "-"  # noqa: E731
    lines = [[str(ieos), f"{n:.0e}", f"{db / 1e6:.0f}", f"{ob / 1e6:.0f}", f"{fl:.3f} ({rd:.3f} + {wr:.3f})",
              f"{npass[0]:.3f}/{npass[1]:.3f}", f"{t1:.3f}", f"{t2:.3f}", f"{w1:.3f}", f"{w2:.3f}", f"{t1 / fl:.2f}", f"{w1 / fl:.2f}",
              f"{w2 / fl:.2f}", f"{w1 / npass[1]:.2f}", f"{w1 / w2:.2f}", f"{pk:.0f}", fmt_split(s1[4:] if s1 else None), ", ".join(c), str(k)]
             for ieos, n, db, ob, rd, wr, fl, npass, t1, t2, w1, w2, pk, s1, c, k in rows]
    print_table(head, cols, lines, a.markdown)


if __name__ == "__main__":
    main()
