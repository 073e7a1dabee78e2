"""Size and write time of each output format against N: the splash sidecar (DUMP.cols, text), the HDF5
columns (DUMP.eos.h5) and the native copy (DUMP.eos); prints a table.

    python benchmarks/bench_splash.py [--n 1000000 10000000] [--ieos 2] [--dir /tmp/bigdumps] [--markdown]

For each N: a native dump with only the columns the EOS needs (benchmarks/make_big_dump.py; kept in --dir),
then, each in a fresh process, ``phantom-eos recompute DUMP --format F --profile`` (pressure, sound speed,
temperature): the output's size (and per particle), the wall time of the command, the time spent writing
(the profile's ``write``: formatting and writing the rows), and the child's peak RSS.  --format splash is
written in cgs (its default), the others in code units.  Quote with the date, machine and load printed in
the header; run on a quiet machine (benchmarks/make_perf_docs.py bench_splash).
"""
from __future__ import annotations

import argparse
import os
import platform
import re
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

FORMATS = (("splash", ".cols"), ("h5", ".eos.h5"), ("phantom", ".eos"))


def run_one(dump: Path, fmt: str, suffix: str) -> dict:
    import tempfile

    out = dump.with_name(dump.name + suffix)
    env = dict(os.environ, PYTHONPATH=str(HERE.parent))
    cmd = [sys.executable, "-m", "phantomeos_cli", "recompute", str(dump), "--format", fmt, "--profile",
           "--no-history", "--force", "-q", "pressure,sound_speed,temperature"]
    with tempfile.TemporaryFile("w+") as log:
        t0 = time.perf_counter()
        p = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, text=True, env=env)
        _, status, usage = os.wait4(p.pid, 0)  # this child's own peak RSS
        wall = time.perf_counter() - t0
        p.returncode = os.waitstatus_to_exitcode(status)
        log.seek(0)
        text = log.read()
    if p.returncode != 0:
        raise SystemExit(f"{' '.join(cmd)} failed:\n{text}")
    m = re.search(r"write ([\d.]+) s", text)
    return {"fmt": fmt, "size": out.stat().st_size, "wall": wall, "write": float(m.group(1)) if m else float("nan"),
            "rss": usage.ru_maxrss / 1024, "out": out}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=float, nargs="+", default=[1e6, 1e7])
    ap.add_argument("--ieos", type=int, default=2)
    ap.add_argument("--dir", type=Path, default=Path("/tmp/bigdumps"))
    ap.add_argument("--keep", action="store_true", help="keep the outputs (default: removed after measuring)")
    ap.add_argument("--markdown", action="store_true")
    a = ap.parse_args(argv)
    from make_big_dump import make

    a.dir.mkdir(parents=True, exist_ok=True)
    load0 = os.getloadavg()
    rows = []
    for n in map(int, a.n):
        dump = make(a.dir / f"n{n}", n, ieos=a.ieos)
        dsize = dump.stat().st_size
        for fmt, suffix in FORMATS:
            r = run_one(dump, fmt, suffix)
            rows.append((n, dsize, r))
            if not a.keep:
                for p in (r["out"], r["out"].with_name(r["out"].name + ".json")):
                    p.unlink(missing_ok=True)
    load1 = os.getloadavg()
    head = (f"date {time.strftime('%Y-%m-%d %H:%M')}, {platform.machine()} {os.cpu_count()} cores, "
            f"load {load0[0]:.2f} -> {load1[0]:.2f}; ieos {a.ieos}; P, cs, T written; peak RSS of the command's "
            f"process")
    cols = ["N", "dump MB", "format", "output MB", "bytes/particle", "command s", "write s", "peak RSS MB"]
    lines = []
    for n, dsize, r in rows:
        lines.append([f"{n:.0e}", f"{dsize / 1e6:.1f}", r["fmt"], f"{r['size'] / 1e6:.1f}", f"{r['size'] / n:.1f}",
                      f"{r['wall']:.2f}", f"{r['write']:.2f}", f"{r['rss']:.0f}"])
    if a.markdown:
        print(head + "\n")
        print("| " + " | ".join(cols) + " |")
        print("|" + "---|" * len(cols))
        for ln in lines:
            print("| " + " | ".join(ln) + " |")
    else:
        print(head)
        w = [max(len(c), *(len(ln[i]) for ln in lines)) for i, c in enumerate(cols)]
        print("  ".join(c.rjust(w[i]) for i, c in enumerate(cols)))
        for ln in lines:
            print("  ".join(v.rjust(w[i]) for i, v in enumerate(ln)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
