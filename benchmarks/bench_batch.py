"""A whole run: dumps per second of `phantom-eos recompute RUN_DIR` at -j 1, -j 2 and on a 2-worker dask
LocalCluster, on a run of copies of a sample dump; prints a table.

    python benchmarks/bench_batch.py [--dumps 60] [--sample star_00000] [--n 0] [--markdown]

Each configuration runs in a fresh process on a fresh output folder (so nothing is skipped as up to
date), with `--quiet`; the wall time includes the process start, the workers' start-up (numba loads its
cached kernels in every worker process) and the run summary CSV.  --n > 0 uses a generated dump of that
many particles (benchmarks/make_big_dump.py) instead of the sample.
"""
from __future__ import annotations

import argparse
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(HERE))

EXE = [sys.executable, "-c", "import sys; from phantomeos_cli.cli import main; sys.exit(main())"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dumps", type=int, default=60)
    ap.add_argument("--sample", default="star_00000")
    ap.add_argument("--n", type=int, default=0)
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--markdown", action="store_true")
    a = ap.parse_args()
    load0 = os.getloadavg()[0]
    rows = []
    failures: list[str] = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        run = tmp / "run"
        run.mkdir()
        if a.n:
            from make_big_dump import make

            src = make(tmp / "src", a.n, 2)
            prefix, infile = "big", next((tmp / "src").glob("*.in"))
        else:
            src = ROOT / "sample_dumps" / a.sample
            prefix = a.sample.rsplit("_", 1)[0]
            infile = ROOT / "sample_dumps" / f"{prefix}.in"
        for i in range(a.dumps):
            shutil.copy(src, run / f"{prefix}_{i:05d}")
        shutil.copy(infile, run / f"{prefix}.in")
        n_particles = None
        configs = [("-j 1", ["-j", "1"]), ("-j 2", ["-j", "2"]), ("dask LocalCluster, 2 workers", ["--scheduler", "local"])]
        times: dict = {c: [] for c, _ in configs}
        for rep in range(a.repeats):
            for name, args in configs:
                out = tmp / f"out-{rep}-{len(times[name])}-{args[-1]}"
                t0 = time.perf_counter()
                res = subprocess.run(EXE + ["recompute", str(run), "-o", str(out), "--quiet", *args],
                                     capture_output=True, text=True)
                dt = time.perf_counter() - t0
                if res.returncode != 0:  # reported, and the script exits 1 at the end
                    print(f"# {name} failed: {res.stderr[-300:]}", file=sys.stderr)
                    failures.append(name)
                    continue
                times[name].append(dt)
                if n_particles is None:
                    import h5py

                    with h5py.File(next(out.glob("*.eos.h5")), "r") as f:
                        n_particles = f["index"].shape[0]
                shutil.rmtree(out)
        for name, _ in configs:
            if times[name]:
                best = min(times[name])
                rows.append((name, best, a.dumps / best, a.dumps * (n_particles or 0) / best))
    load1 = os.getloadavg()[0]
    head = (f"date {time.strftime('%Y-%m-%d %H:%M')}, {platform.machine()} {os.cpu_count()} cores, load {load0:.2f} -> "
            f"{load1:.2f}; {a.dumps} dumps of {n_particles} particles; best of {a.repeats} fresh processes")
    cols = ["configuration", "wall s", "dumps/s", "particles/s"]
    if a.markdown:
        print(head + "\n")
        print("| " + " | ".join(cols) + " |")
        print("|---|---|---|---|")
        for name, t, d, p in rows:
            print(f"| {name} | {t:.2f} | {d:.2f} | {p:.3g} |")
    else:
        print("# " + head)
        for name, t, d, p in rows:
            print(f"{name:>30}  {t:8.2f} s  {d:8.2f} dumps/s  {p:10.3g} particles/s")
    if failures:
        sys.exit(f"bench_batch: {len(failures)} run(s) failed: {'; '.join(failures)}")


if __name__ == "__main__":
    main()
