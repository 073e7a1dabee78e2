"""Speed against error, per EOS: particles per second, solver iterations and worst error side by side.

    python benchmarks/bench_eos.py                      # N = 1e5 and 1e6, every case
    python benchmarks/bench_eos.py --n 100000 --ieos 12 20

Cases come from ``benchmarks/cases_*.py`` (each defines ``cases(n, rng) -> list[dict]``, see
docs/DEVELOPING.md).  Timing: best of ``--repeat`` calls of :func:`phantomeos_cli.compute` on one
core (set OMP/BLAS threads to 1).  "err" is the worst relative error of any returned quantity
against the case's reference answer (an independent formula, or a high-precision solve).
No Phantom column: figures of Phantom timed in another session are not compared with (they were
taken under other loads); benchmarks/bench_vs_phantom.py times Phantom's loop in the same run.

A case that fails (a case file that does not load, ``cases()`` raising, ``compute`` raising) is reported
on stderr and the other cases go on; the script then exits 1, naming every failed case, so that
benchmarks/make_perf_docs.py refuses to write the table.  ``--cases-dir`` reads the ``cases_*.py`` of
another folder (the tests use it).
"""
from __future__ import annotations

import argparse
import importlib.util
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("NUMBA_NUM_THREADS", "1")
os.environ.setdefault("PHANTOM_EOS_THREADS", "1")  # compute() on one thread, as the table says

import numpy as np  # noqa: E402

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

import phantomeos_cli as pe  # noqa: E402
from phantomeos_cli import memory  # noqa: E402


def load_case_modules(folder: Path = HERE, failures: list | None = None):
    mods = []
    for path in sorted(Path(folder).glob("cases_*.py")):
        spec = importlib.util.spec_from_file_location(path.stem, path)
        mod = importlib.util.module_from_spec(spec)
        try:
            spec.loader.exec_module(mod)
        except Exception as exc:  # a broken case file should not stop the others, but fails the run
            print(f"# {path.name} failed to load: {type(exc).__name__}: {exc}", file=sys.stderr)
            if failures is not None:
                failures.append(path.name)
            continue
        mods.append(mod)
    return mods


def worst_error(res, reference) -> float:
    if not reference:
        return float("nan")
    worst = 0.0
    for q, ref in reference.items():
        ours = res[q] if q in res else res.extra.get(q)
        if ours is None:
            continue
        ref = np.asarray(ref, dtype=float)
        ok = np.isfinite(ref) & (ref != 0)
        if not ok.any():
            continue
        with np.errstate(invalid="ignore", divide="ignore"):
            e = np.abs(np.asarray(ours)[ok] / ref[ok] - 1.0)
        worst = max(worst, float(np.nanmax(np.where(np.isnan(e), np.inf, e))))
    return worst


def time_case(case, repeat: int):
    kw = dict(case["kwargs"])
    ieos = case["ieos"]
    res = pe.compute(ieos, **kw)  # warm-up (numba compilation, table loading, caches)
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        res = pe.compute(ieos, **kw)
        best = min(best, time.perf_counter() - t0)
    return best, res


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, nargs="+", default=[100_000, 1_000_000])
    ap.add_argument("--ieos", type=int, nargs="*", default=None)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--cases-dir", type=Path, default=HERE, help="folder of the cases_*.py files (default: benchmarks/)")
    args = ap.parse_args(argv)
    memory.keep_block_memory()  # glibc keeps the blocks' memory, as in the command line (the library leaves it)
    rng = np.random.default_rng(12345)
    failures: list[str] = []
    mods = load_case_modules(args.cases_dir, failures)
    hdr = f"{'case':<44} {'ieos':>4} {'N':>8} {'Mpart/s':>8} {'ns/part':>8} {'iter mean/max':>13} {'worst err':>10}"
    print(hdr)
    print("-" * len(hdr))
    for n in args.n:
        for mod in mods:
            try:
                cases = mod.cases(n, rng)
            except Exception as exc:
                print(f"# {mod.__name__}: cases() failed: {type(exc).__name__}: {exc}", file=sys.stderr)
                failures.append(f"{mod.__name__}.cases(n={n})")
                continue
            for case in cases:
                if args.ieos and case["ieos"] not in args.ieos:
                    continue
                try:
                    dt, res = time_case(case, args.repeat)
                except Exception as exc:
                    print(f"# {case['label']}: {type(exc).__name__}: {exc}", file=sys.stderr)
                    failures.append(f"{case['label']} (N={n})")
                    continue
                npart = len(np.atleast_1d(case["kwargs"]["rho"]))
                ns = dt / npart * 1e9
                its = "-"
                if res.iterations is not None:
                    it = np.asarray(res.iterations)
                    its = f"{it.mean():.2f}/{it.max()}"
                err = worst_error(res, case.get("reference"))
                print(f"{case['label'][:44]:<44} {case['ieos']:>4} {npart:>8} {npart / dt / 1e6:>8.2f} {ns:>8.1f} "
                      f"{its:>13} {err:>10.2e}")
                sys.stdout.flush()
    if failures:
        sys.exit(f"bench_eos: {len(failures)} case(s) failed: {'; '.join(failures)}")


if __name__ == "__main__":
    main()
