"""Peak memory of `recompute` for one quantity vs all, per reader, on a large generated dump.

    python benchmarks/bench_memory.py [--n 1000000]

Writes a native dump (sarracen's writer) and its HDF5 twin (h5py, phantom2hdf5's current layout)
with N particles (x, y, z, vx, vy, vz, u float64; h, alpha, divv float32; iorig int64) into a
temporary folder, removed at the end.  Each case runs in a fresh subprocess: after the imports it
resets the kernel's peak-RSS mark (``/proc/self/clear_refs``; importing the EOS registry, with
numba, peaks at several hundred MB and would hide everything else), then reads the dump and
recomputes, and reports the new peak RSS (VmHWM), that peak minus the RSS after imports, and the
tracemalloc peak (numpy arrays included) of reading + recomputing.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

CHILD = r"""
import json, resource, sys, time, tracemalloc
import numpy as np
from phantomeos_cli.pipeline import recompute_dump
from phantomeos_cli.io.read import read_dump
path, engine, ieos, qs = sys.argv[1], sys.argv[2], sys.argv[3], sys.argv[4]
if engine == "sarracen":
    import sarracen  # noqa: F401  (its import cost is not the reading cost)
else:
    import h5py  # noqa: F401
qs = None if qs == "all" else qs.split(",")
def status(key):
    for line in open("/proc/self/status"):
        if line.startswith(key + ":"):
            return int(line.split()[1]) / 1024  # MB
    return float("nan")
try:  # reset the peak-RSS mark (Linux >= 4.0) so import-time peaks (numba, LLVM) do not hide ours
    with open("/proc/self/clear_refs", "w") as fh:
        fh.write("5")
    reset = True
except OSError:
    reset = False
base = status("VmRSS")
tracemalloc.start()
t0 = time.perf_counter()
d = read_dump(path, engine=engine)
dr = recompute_dump(d, infile=False, overrides={"ieos": ieos, **({"mu": "0.6"} if ieos != "3" else {})},
                    quantities=qs)
dt = time.perf_counter() - t0
_, peak = tracemalloc.get_traced_memory()
tracemalloc.stop()
hwm = status("VmHWM") if reset else resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
loaded = d.columns.loaded() if hasattr(d.columns, "loaded") else sorted(d.columns)
print(json.dumps({"rss_mb": hwm, "rss_above_imports_mb": hwm - base,
                  "traced_peak_mb": peak / 2**20, "seconds": dt, "quantities": list(dr.result),
                  "columns_read": len(loaded), "columns_in_file": len(d.columns)}))
"""


def make_dumps(folder: Path, n: int, seed: int = 1) -> tuple[Path, Path]:
    import h5py
    import pandas as pd
    import sarracen

    rng = np.random.default_rng(seed)
    r = rng.uniform(0.5, 5.0, n)
    phi = rng.uniform(0, 2 * np.pi, n)
    cols = {"iorig": np.arange(1, n + 1, dtype=np.int64),
            "x": r * np.cos(phi), "y": r * np.sin(phi), "z": rng.normal(0, 0.05, n),
            "vx": rng.normal(size=n), "vy": rng.normal(size=n), "vz": rng.normal(size=n),
            "u": rng.uniform(0.5, 2.0, n), "h": rng.uniform(0.05, 0.2, n).astype(np.float32),
            "alpha": np.full(n, 0.1, np.float32), "divv": rng.normal(size=n).astype(np.float32)}
    params = {"massoftype": np.float64(1e-6), "hfact": np.float64(1.2), "ieos": np.int32(2),
              "gamma": np.float64(5 / 3), "RK2": np.float64(1.5e-3), "qfacdisc": np.float64(0.25),
              "cs_min": np.float64(0.0), "udist": 1.496e13, "umass": 1.9891e33,
              "utime": 5.022728790082334e6, "umagfd": 1.0}
    native = folder / "big_00000"
    t0 = time.perf_counter()
    sarracen.write_phantom(str(native), sarracen.SarracenDataFrame(pd.DataFrame(cols), params=params))
    print(f"wrote {native.name} ({native.stat().st_size / 2**20:.0f} MB, N={n}) in {time.perf_counter() - t0:.1f} s")
    h5 = folder / "big_00000.h5"
    with h5py.File(h5, "w") as f:
        g = f.create_group("header")
        for k, v in params.items():
            g[k] = np.zeros(8) + np.asarray([v] + [0] * 7) if k == "massoftype" else v
        g["npartoftype"] = np.array([n] + [0] * 7, np.int32)
        p = f.create_group("particles")
        p["xyz"] = np.column_stack([cols["x"], cols["y"], cols["z"]])
        p["vxyz"] = np.column_stack([cols["vx"], cols["vy"], cols["vz"]])
        for k in ("u", "h", "alpha", "divv", "iorig"):
            p[k] = cols[k]
        f.create_group("sinks")
    return native, h5


def run_case(path: Path, engine: str, ieos: str, qs: str) -> dict:
    out = subprocess.run([sys.executable, "-c", CHILD, str(path), engine, ieos, qs],
                         capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1_000_000)
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory(prefix="phantomeos-bench-") as tmp:
        native, h5 = make_dumps(Path(tmp), args.n)
        cases = [("native", native, "sarracen", "2", "pressure"), ("native", native, "sarracen", "2", "all"),
                 ("native", native, "auto", "2", "pressure"), ("native", native, "auto", "2", "all"),
                 ("native", native, "auto", "1", "pressure"), ("native", native, "auto", "3", "all"),
                 ("hdf5", h5, "auto", "2", "pressure"), ("hdf5", h5, "auto", "2", "all"),
                 ("hdf5", h5, "auto", "1", "pressure")]
        print(f"\n{'file':<7} {'reader':<9} {'ieos':>4} {'quantities':<36} {'cols read':>9} "
              f"{'peak RSS':>9} {'over base':>9} {'traced':>8} {'time':>7}")
        for kind, path, engine, ieos, qs in cases:
            r = run_case(path, engine, ieos, qs)
            reader = "sarracen" if engine == "sarracen" else ("h5py" if kind == "hdf5" else "lazy")
            print(f"{kind:<7} {reader:<9} {ieos:>4} {','.join(r['quantities']):<36} "
                  f"{r['columns_read']:>4}/{r['columns_in_file']:<4} {r['rss_mb']:>7.0f}MB {r['rss_above_imports_mb']:>7.0f}MB "
                  f"{r['traced_peak_mb']:>6.0f}MB {r['seconds']:>6.2f}s")


if __name__ == "__main__":
    main()
