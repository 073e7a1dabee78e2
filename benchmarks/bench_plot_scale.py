"""Wall time and peak memory of a plot of a streamed dump against N, per figure kind; prints a table.

    python benchmarks/bench_plot_scale.py [--n 1000000 10000000 100000000] [--geometry disc star]
                                          [--kind profile hist phase map history] [--dir /tmp/bigdumps/plot]
                                          [--markdown]

For each geometry and N: a native dump made chunk by chunk (benchmarks/make_big_dump.py, kept in --dir): a
locally isothermal disc (ieos 3: h, x, y, z) or an adiabatic star (ieos 2: h, x, y, z, u; ``--geometry
star``).  Then, each in a fresh process, ``phantom-eos plot DUMP --kind K -o OUT.png`` (temperature; the
phase diagram density-T; the map a slice through the centre, 300 pixels; the history of the one dump): the command's
wall time (interpreter start and the kernels' load from numba's cache included) and the child's own peak
RSS (wait4).  "growth B/particle" is the rise of the peak RSS from the previous N of the same geometry
and kind divided by the rise in N: what a plot holds per particle beyond its fixed cost (profile, hist
and phase keep the positions, the quantity, density and mass of every gas particle, docs/plots.md; a map
the particles within 2h of its window; a history nothing per particle).  A case that fails (non-zero
exit, e.g. out of memory) is shown as such and the script exits 1.  Quote with the date, machine and
load printed in the header; run on a quiet machine (benchmarks/make_perf_docs.py bench_plot_scale).
"""
from __future__ import annotations

import argparse
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE))

KINDS = ("profile", "hist", "phase", "map", "history")
GEOMETRIES = {"disc": dict(ieos=3), "star": dict(ieos=2, geometry="star")}


def run_one(dump: Path, kind: str) -> dict:
    """One ``phantom-eos plot`` in a fresh process: wall s, peak RSS MB, exit status, PNG size."""
    env = dict(os.environ, PYTHONPATH=str(HERE.parent))
    with tempfile.TemporaryDirectory(prefix="bench-plot-") as tmp:
        png = Path(tmp) / f"{kind}.png"
        cmd = [sys.executable, "-m", "phantomeos_cli", "plot", str(dump), "--kind", kind, "-o", str(png)]
        with tempfile.TemporaryFile("w+") as log:
            t0 = time.perf_counter()
            p = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, text=True, env=env)
            _, status, usage = os.wait4(p.pid, 0)  # this child's own peak RSS
            wall = time.perf_counter() - t0
            code = os.waitstatus_to_exitcode(status)
            log.seek(0)
            text = log.read()
        size = png.stat().st_size if png.is_file() else 0
    if code != 0 or not size:
        print(f"{' '.join(cmd)}: exit {code}, PNG {size} bytes\n{text[-1500:]}", file=sys.stderr)
    return {"wall": wall, "rss": usage.ru_maxrss / 1024, "code": code, "png": size}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=float, nargs="+", default=[1e6, 1e7, 1e8])
    ap.add_argument("--geometry", nargs="+", choices=tuple(GEOMETRIES), default=list(GEOMETRIES))
    ap.add_argument("--kind", nargs="+", choices=KINDS, default=list(KINDS))
    ap.add_argument("--dir", type=Path, default=Path("/tmp/bigdumps/plot"), help="where the dumps are kept")
    ap.add_argument("--markdown", action="store_true")
    a = ap.parse_args(argv)
    from make_big_dump import make

    a.dir.mkdir(parents=True, exist_ok=True)
    load0 = os.getloadavg()
    rows, failed, last = [], [], {}
    for geo in a.geometry:
        for n in sorted(map(int, a.n)):
            dump = make(a.dir, n, **GEOMETRIES[geo])
            for kind in a.kind:
                r = run_one(dump, kind)
                prev = last.get((geo, kind))
                growth = ((r["rss"] - prev[1]) * 2 ** 20 / (n - prev[0])) if prev and r["code"] == 0 else None
                if r["code"] == 0 and r["png"]:
                    last[(geo, kind)] = (n, r["rss"])
                else:
                    failed.append(f"{geo} {n:.0e} {kind}")
                rows.append((geo, n, dump.stat().st_size, kind, r, growth))
    load1 = os.getloadavg()
    head = (f"date {time.strftime('%Y-%m-%d %H:%M')}, {platform.machine()} {os.cpu_count()} cores, "
            f"load {load0[0]:.2f} -> {load1[0]:.2f}; `phantom-eos plot` of T (phase: density-T; map: a slice, "
            f"300 pixels) in a fresh process each; peak RSS of that process")
    cols = ["geometry", "N", "dump MB", "kind", "command s", "peak RSS MB", "growth B/particle"]
    lines = []
    for geo, n, dsize, kind, r, growth in rows:
        ok = r["code"] == 0 and r["png"]
        lines.append([geo, f"{n:.0e}", f"{dsize / 1e6:.0f}", kind, f"{r['wall']:.1f}" if ok else f"FAILED ({r['code']})",
                      f"{r['rss']:.0f}", "" if growth is None else f"{growth:.0f}"])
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
    if failed:
        print(f"{len(failed)} case(s) failed: {', '.join(failed)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
