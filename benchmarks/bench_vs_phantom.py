"""Side by side with Phantom: its own equationofstate loop and phantomeos_cli.compute() on identical inputs,
in the same run, interleaved; prints a table (ns/particle, min and median) and the worst relative difference.

    python benchmarks/bench_vs_phantom.py --driver /path/to/eosdrv [--n 1000000] [--sets 3] [--ieos 2 3 12]
    PHANTOM_EOS_DRIVER=/path/to/eosdrv python benchmarks/bench_vs_phantom.py --markdown

The driver is ../shared/phantom_driver (a small Fortran program of ours linked against Phantom's objects:
build it with ../shared/phantom_driver/build.sh, outside the project).  Without one the script says so
and exits 1 (benchmarks/make_perf_docs.py then writes nothing).  Cases are the project's benchmark cases (benchmarks/cases_*.py) whose parameters the driver
can set (polyk, polyk2, gamma, qfacdisc, mu, X, Z, isink, irecomb, cs_min, sinks) and whose units are
Phantom's set_units(dist, mass, G=1); ieos 12 and 20 also run warm (temperature guess 1.01 x converged T).
Columns: Phantom (the driver's loop), ours with 1 and 2 threads (compute(threads=...)), ours with 1 thread
writing into output buffers made once and reused (compute(out=...), made by api.output_buffers and touched by an
untimed call, as Phantom's driver allocates its arrays once before its timed passes), and the numpy floor (a
pass reading the same inputs and writing P, cs, T: rho*u, sqrt(u), u*c into preallocated arrays).  Two ratios:
Phantom over ours with fresh outputs (what a plain compute() call costs) and over ours with out= (both sides
preallocated: the like-for-like comparison of the loops).

ieos 20: Phantom stops (fatal) on some inputs; those particles are found first with the driver's mode 1
(one pass from istart; it prints FAILIDX i; the search resumes at i+1 on the same input file) and left out
of both sides.
"""
from __future__ import annotations

import argparse
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE))

import phantomeos_cli as pe  # noqa: E402
from phantomeos_cli import api, constants, memory  # noqa: E402

DRIVER_PARAMS = {"polyk": "polyk", "polyk2": "polyk2", "gamma": "gamma", "qfacdisc": "qfacdisc", "mu": "gmw",
                 "X": "X_in", "Z": "Z_in", "isink": "isink", "irecomb": "irecomb", "cs_min": "cs_min"}


def _cases(n: int, only=None) -> list:
    from bench_eos import load_case_modules

    rng = np.random.default_rng(12345)
    out = []
    for mod in load_case_modules():
        for c in mod.cases(n, rng):
            if only and c["ieos"] not in only:
                continue
            kw = c["kwargs"]
            params = dict(kw.get("params") or {})
            if any(k not in DRIVER_PARAMS for k in params):
                continue
            units = _units(kw)
            g1 = np.sqrt(units["udist"] ** 3 / (constants.gg * units["umass"]))
            if abs(g1 / units["utime"] - 1) > 1e-6:
                continue  # not set_units(dist, mass, G=1): the driver could not reproduce the units
            out.append(c)
    return out


def _units(kw: dict) -> dict:
    u = kw.get("units")
    if u is None:
        return {"udist": 1.0, "umass": 1.0, "utime": 1.0}
    if hasattr(u, "udist"):
        return {"udist": u.udist, "umass": u.umass, "utime": u.utime}
    return dict(u)


def _write_input(path: Path, kw: dict, tin) -> int:
    rho = np.asarray(kw["rho"], dtype=np.float64)
    n = rho.size
    xyz = np.asarray(kw.get("xyz") if kw.get("xyz") is not None else np.zeros((n, 3)), dtype=np.float64)
    u = np.asarray(kw.get("u") if kw.get("u") is not None else np.zeros(n), dtype=np.float64)
    t = np.asarray(tin if tin is not None else np.full(n, -1.0), dtype=np.float64)
    with open(path, "wb") as fh:
        fh.write(np.int64(n).tobytes())
        for a in (rho, xyz[:, 0], xyz[:, 1], xyz[:, 2], u, t):
            fh.write(np.ascontiguousarray(a).tobytes())
    return n


def _namelist(path: Path, case: dict, infile: Path, outfile: Path, nrep: int) -> None:
    kw = case["kwargs"]
    units = _units(kw)
    lines = [f"ieos = {case['ieos']}", f"udist = {units['udist']!r}", f"umass = {units['umass']!r}",
             f"infile = '{infile}'", f"outfile = '{outfile}'", f"nrep = {nrep}", "mode = 0"]
    for k, v in (kw.get("params") or {}).items():
        lines.append(f"{DRIVER_PARAMS[k]} = {float(v)!r}" if not isinstance(v, (int, np.integer)) or k not in
                     ("isink", "irecomb") else f"{DRIVER_PARAMS[k]} = {int(v)}")
    sinks = kw.get("sinks")
    if sinks is not None and len(sinks):
        s = np.asarray(sinks, dtype=float)
        lines.append(f"nsink = {len(s)}")
        for i, row in enumerate(s, 1):
            lines.append(f"sinks(1:4,{i}) = " + ", ".join(repr(float(x)) for x in row[:4]))
    path.write_text("&cfg\n" + ",\n".join(lines) + "\n/\n")


def _phantom(driver: str, nml: Path) -> list:
    res = subprocess.run([driver, str(nml)], capture_output=True, text=True, timeout=3600)
    if res.returncode != 0:
        raise RuntimeError(f"driver failed: {res.stdout[-400:]} {res.stderr[-400:]}")
    return [float(line.split()[2]) for line in res.stdout.splitlines() if line.startswith("TIME")]


def _validated(driver: str, case: dict, tmp: Path, tin=None) -> tuple[dict, object]:
    """The case without the particles where Phantom stops with a fatal error, as the throughput data did.
    Mode 1 of the driver runs one pass from ``istart`` and prints FAILIDX i (1-based) where Phantom stops;
    that particle is dropped and the search resumes at i+1 on the same input file (each particle is
    independent: its temperature guess is its own), so the file is written once, not once per failure."""
    kw = dict(case["kwargs"])
    n = np.asarray(kw["rho"]).size
    keep = np.ones(n, dtype=bool)
    infile, nml = tmp / "val.bin", tmp / "val.nml"
    _write_input(infile, kw, tin)
    _namelist(nml, case, infile, Path("none"), 1)
    base = nml.read_text()
    start = 1
    while start <= n:
        nml.write_text(base.replace("mode = 0", f"mode = 1,\nistart = {start}"))
        res = subprocess.run([driver, str(nml)], capture_output=True, text=True, timeout=3600)
        fail = [int(line.split()[1]) for line in res.stdout.splitlines() if line.startswith("FAILIDX")]
        if not fail:
            if res.returncode != 0:
                raise RuntimeError(f"driver failed in mode 1: {res.stdout[-400:]} {res.stderr[-400:]}")
            break
        i = fail[0]
        if i < start:
            raise RuntimeError(f"driver reported FAILIDX {i} before istart {start}")
        keep[i - 1] = False
        start = i + 1
    dropped = int((~keep).sum())
    out = {k: (np.asarray(v)[keep] if k in ("rho", "u", "xyz", "temperature") and v is not None else v)
           for k, v in kw.items()}
    return {**case, "kwargs": out, "dropped": dropped}, (None if tin is None else np.asarray(tin)[keep])


def _ours(case: dict, tin, threads: int, reps: int, reuse: bool = False) -> tuple[list, object]:
    """``reps`` timed compute() calls; ``reuse``: into output buffers made once (api.output_buffers),
    touched by the untimed first call."""
    kw = dict(case["kwargs"])
    if tin is not None:
        kw["temperature"] = tin
    res = pe.compute(case["ieos"], **kw, threads=threads)  # warm the kernels and tables
    if reuse:
        kw["out"] = api.output_buffers(list(res), np.asarray(kw["rho"]).size,
                                       diagnostics=res.iterations is not None)
        del res
        pe.compute(case["ieos"], **kw, threads=threads)  # the buffers' first touch, untimed
    times, res = [], None
    for _ in range(reps):
        t0 = time.perf_counter()
        res = pe.compute(case["ieos"], **kw, threads=threads)
        times.append(time.perf_counter() - t0)
    return times, res


def _floor(case: dict, reps: int) -> list:
    kw = case["kwargs"]
    rho = np.asarray(kw["rho"], dtype=np.float64)
    u = np.asarray(kw.get("u") if kw.get("u") is not None else rho, dtype=np.float64)
    p, cs, t = np.empty_like(rho), np.empty_like(rho), np.empty_like(rho)
    times = []
    for _ in range(reps):
        t0 = time.perf_counter()
        np.multiply(rho, u, out=p)
        np.sqrt(u, out=cs)
        np.multiply(u, 2.0, out=t)
        times.append(time.perf_counter() - t0)
    return times


def _worst(ours, ref) -> float:
    ok = np.isfinite(ref) & np.isfinite(ours) & (ref != 0)
    return float(np.max(np.abs(ours[ok] / ref[ok] - 1))) if ok.any() else float("nan")


def parse_sets_for(items) -> dict[int, int]:
    """``--sets-for`` ['20=1', ...] as {ieos: sets}; ValueError naming the item that is not IEOS=K, K >= 1."""
    out = {}
    for item in items:
        try:
            k, v = (int(x) for x in item.split("="))
        except ValueError:
            raise ValueError(f"--sets-for takes IEOS=K pairs (e.g. 20=1), not {item!r}") from None
        if v < 1:
            raise ValueError(f"--sets-for {item}: K is a number of sets, at least 1")
        out[k] = v
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--driver", default=os.environ.get("PHANTOM_EOS_DRIVER"))
    ap.add_argument("--n", type=int, nargs="+", default=[1_000_000])
    ap.add_argument("--sets", type=int, default=3, help="interleaved sets (each: Phantom, ours with 1 and 2 threads and out=, the numpy floor)")
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--sets-for", nargs="*", default=[], metavar="IEOS=K",
                    help="interleaved sets for these ieos instead of --sets (e.g. 20=1: Phantom's ieos 20 loop takes "
                         "most of a minute per pass at 1e7); the table's 'sets x repeats' column says what each row had")
    ap.add_argument("--ieos", type=int, nargs="*")
    ap.add_argument("--markdown", action="store_true")
    a = ap.parse_args()
    try:
        sets_for = parse_sets_for(a.sets_for)
    except ValueError as exc:
        ap.error(str(exc))
    memory.keep_block_memory()  # glibc keeps the blocks' memory, as in the command line (the library leaves it)
    if not a.driver or not Path(a.driver).is_file():  # exit 1: nothing to compare is not a table
        sys.exit("bench_vs_phantom: no Phantom driver given (--driver or $PHANTOM_EOS_DRIVER): build "
                 "../shared/phantom_driver with its build.sh outside the project; nothing to compare")
    load0 = os.getloadavg()[0]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        for n in a.n:
            for case0 in _cases(n, a.ieos):
                state_t = case0["kwargs"].get("temperature")  # a state temperature (ieos 21) goes in as tempi
                variants = [("cold", None if state_t is None else np.asarray(state_t, dtype=float))]
                if case0["ieos"] in (12, 20):
                    _, conv = _ours(case0, None, 1, 1)
                    variants.append(("warm", 1.01 * np.asarray(conv["temperature"])))
                for variant, tin in variants:
                    case = case0
                    if case0["ieos"] == 20:  # Phantom stops on some inputs: leave them out, as throughput.csv did
                        case, tin = _validated(a.driver, case0, tmp, tin)
                    infile, outfile, nml = tmp / "in.bin", tmp / "out.bin", tmp / "cfg.nml"
                    _write_input(infile, case["kwargs"], tin)
                    _namelist(nml, case, infile, outfile, a.reps)
                    ph, o1, o2, ob, fl = [], [], [], [], []
                    res = None
                    nsets = sets_for.get(case["ieos"], a.sets)
                    for _ in range(nsets):
                        ph += _phantom(a.driver, nml)
                        t1, res = _ours(case, tin, 1, a.reps)
                        o1 += t1
                        o2 += _ours(case, tin, 2, a.reps)[0]
                        ob += _ours(case, tin, 1, a.reps, reuse=True)[0]
                        fl += _floor(case, a.reps)
                    out = np.fromfile(outfile, dtype=np.float64).reshape(3, -1)
                    rho = np.asarray(case["kwargs"]["rho"], dtype=float)
                    err = max(_worst(np.asarray(res["pressure"]), out[0] * rho),
                              _worst(np.asarray(res["sound_speed"]), out[1]),
                              _worst(np.asarray(res["temperature"]), out[2]) if "temperature" in res else 0.0)
                    n_used = rho.size
                    ns = lambda ts: (1e9 * min(ts) / n_used, 1e9 * statistics.median(ts) / n_used)  # noqa: E731
                    label = case["label"] + (f" ({case['dropped']} Phantom-fatal dropped)" if case.get("dropped") else "")
                    rows.append((case["ieos"], label, variant, n_used, ns(ph), ns(o1), ns(o2), ns(ob), ns(fl), err,
                                 f"{nsets} x {a.reps}"))
    load1 = os.getloadavg()[0]
    head = (f"date {time.strftime('%Y-%m-%d %H:%M')}, {platform.machine()} {os.cpu_count()} cores, "
            f"load {load0:.2f} -> {load1:.2f}; interleaved sets x repeats per row in its last column (each set: Phantom's "
            f"repeats, then ours with 1 thread, 2 threads, out=, the numpy floor); ns/particle min/median")
    cols = ["ieos", "case", "", "N", "Phantom", "ours 1 thr", "ours 2 thr", "ours 1 thr out=", "numpy floor",
            "Phantom/ours(1)", "Phantom/ours(1, out=)", "worst rel diff", "sets x repeats"]
    if a.markdown:
        print(head + "\n")
        print("| " + " | ".join(cols) + " |")
        print("|" + "---|" * len(cols))
    else:
        print("# " + head)
        print("  ".join(f"{c:>12}" for c in cols))
    for ieos, label, variant, n, ph, o1, o2, ob, fl, err, sr in rows:
        cells = [str(ieos), label, variant, f"{n:.0e}", f"{ph[0]:.1f}/{ph[1]:.1f}", f"{o1[0]:.1f}/{o1[1]:.1f}",
                 f"{o2[0]:.1f}/{o2[1]:.1f}", f"{ob[0]:.1f}/{ob[1]:.1f}", f"{fl[0]:.2f}/{fl[1]:.2f}",
                 f"{ph[1] / o1[1]:.2f}x", f"{ph[1] / ob[1]:.2f}x", f"{err:.2g}", sr]
        print(("| " + " | ".join(cells) + " |") if a.markdown else "  ".join(f"{c:>12}" for c in cells))


if __name__ == "__main__":
    main()
