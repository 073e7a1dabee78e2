"""ieos 16 and 24: interpolation error against the analytic model as the synthetic grid is refined,
and throughput at the finest grid; then the numpy oracle (tests/oracles, not on the run-time path)
vs the compiled kernel on the benchmark cases' tables (full-size Shen 328x109x53, Lombardi 100x200),
with a bit-identity check.  Prints
tables and saves a log-log plot to benchmarks/results/.

    python benchmarks/bench_tabulated_small.py [--n 100000] [--kernel-n 1000000]
"""
from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from phantomeos_cli import compute
from phantomeos_cli.eos import tables
from phantomeos_cli.eos.shen import model as shen
from phantomeos_cli.testing.lombardi_tables import PowerLawGas, write_lombardi_table
from phantomeos_cli.testing.shen_tables import PolytropePlusIdeal, write_shen_table

RESULTS = Path(__file__).resolve().parent / "results"


def shen_levels(tmp, rng, n):
    m = PolytropePlusIdeal()
    nb = 10 ** rng.uniform(-4.0, 0.0, n)
    T = 10 ** rng.uniform(0.0, 1.7, n)
    rows = []
    for nr, nt in ((34, 28), (67, 55), (133, 109), (265, 217)):
        d = Path(tmp) / f"shen{nr}"
        write_shen_table(d, nr=nr, nt=nt, ny=6)
        tables.clear_cache()
        compute(16, nb[:10] * shen.AMU_FM3, u=T[:10] * shen.MEVTOK, tables=str(d))  # load
        t0 = time.perf_counter()
        r = compute(16, nb * shen.AMU_FM3, u=T * shen.MEVTOK, tables=str(d))
        dt = time.perf_counter() - t0
        err = np.abs(r["pressure"] / (m.pressure(nb, T) * shen.MEV_FM3) - 1)
        rows.append((f"{nr}x{nt}x6", 8.175 / (nr - 1), float(np.median(err)), float(err.max()), n / dt))
    return rows


def lombardi_levels(tmp, rng, n):
    m = PowerLawGas()
    rho = 10 ** rng.uniform(-22.0, -2.0, n)
    T = 10 ** rng.uniform(1.0, 3.5, n)
    u = m.energy(rho, T)
    rows = []
    for nx, ny in ((25, 31), (49, 61), (97, 121), (193, 241)):
        d = Path(tmp) / f"lom{nx}"
        write_lombardi_table(d, nx=nx, ny=ny)
        tables.clear_cache()
        compute(24, rho[:10], u=u[:10], tables=str(d))
        t0 = time.perf_counter()
        r = compute(24, rho, u=u, tables=str(d))
        dt = time.perf_counter() - t0
        err = np.abs(r["temperature"] / T - 1)
        rows.append((f"{nx}x{ny}", 24.0 / (nx - 1), float(np.median(err)), float(err.max()), n / dt))
    return rows


def kernel_speeds(n, rng):
    """particles/s of the numpy oracle (tests/oracles) and the kernel (one warm call each, then timed)."""
    import sys
    here = Path(__file__).resolve().parent
    sys.path.insert(0, str(here))
    sys.path.insert(0, str(here.parent / "tests"))
    import cases_tabulated_small as C
    from oracles import shen as shen_oracle
    from oracles import stamatellos as stamatellos_oracle

    from phantomeos_cli.eos.stamatellos import model as stamatellos

    rows = []
    for case in C.cases(n, rng):
        kw = case["kwargs"]
        ieos = case["ieos"]
        if ieos == 16:
            tab = shen.get_table(kw["tables"])
            rho_cgs, T = kw["rho"], kw["u"]  # cgs units: u carries T [K]
            impls = {"numpy": lambda: shen_oracle.eos_shen_nl3(tab, rho_cgs, T)[:2],
                     "kernel": lambda: shen.eos_shen_nl3(tab, rho_cgs, T)[:2]}
        else:
            tab = stamatellos.get_table(tables_dir=kw["tables"])

            def pick(r):
                return r["T"], r["mu"]
            impls = {"numpy": lambda: pick(stamatellos_oracle.getopac_opdep(tab, kw["u"], kw["rho"])),
                     "kernel": lambda: pick(stamatellos.getopac_opdep(tab, kw["u"], kw["rho"]))}
        out = {}
        for name, run in impls.items():
            run()
            t0 = time.perf_counter()
            out[name] = run()
            out[name + "_ps"] = n / (time.perf_counter() - t0)
        same = all(np.array_equal(x, y, equal_nan=True) for x, y in zip(out["numpy"], out["kernel"]))
        t0 = time.perf_counter()
        compute(ieos, **kw)
        full = n / (time.perf_counter() - t0)
        rows.append((case["label"][:46], out["numpy_ps"], out["kernel_ps"], full, same))
    return rows


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=100000)
    ap.add_argument("--kernel-n", type=int, default=1000000)
    a = ap.parse_args()
    rng = np.random.default_rng(42)
    print(f"numpy oracle (tests/oracles) vs the kernel, n = {a.kernel_n} (particles/s; compute() = the whole model)")
    print(f"{'case':>46} {'oracle':>10} {'kernel':>10} {'compute()':>10} {'identical':>9}")
    for label, p_np, p_nb, p_all, same in kernel_speeds(a.kernel_n, rng):
        print(f"{label:>46} {p_np:10.3e} {p_nb:10.3e} {p_all:10.3e} {str(same):>9}")
    rng = np.random.default_rng(42)
    with tempfile.TemporaryDirectory() as tmp:
        res = {"ieos16 P (Shen, cubic)": shen_levels(tmp, rng, a.n),
               "ieos24 T (Lombardi, linear)": lombardi_levels(tmp, rng, a.n)}
    for name, rows in res.items():
        print(f"\n{name}: relative error vs analytic model, n = {a.n}")
        print(f"{'grid':>14} {'dlog10 rho':>11} {'median':>10} {'max':>10} {'order':>6} {'particles/s':>12}")
        prev = None
        for g, h, med, mx, ps in rows:
            order = "" if prev is None else f"{np.log(prev[1] / mx) / np.log(prev[0] / h):.2f}"
            print(f"{g:>14} {h:11.4f} {med:10.3e} {mx:10.3e} {order:>6} {ps:12.3e}")
            prev = (h, mx)
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(figsize=(5, 4))
        for name, rows in res.items():
            h = [r[1] for r in rows]
            ax.loglog(h, [r[3] for r in rows], "o-", label=name + " max")
            ax.loglog(h, [r[2] for r in rows], "s--", label=name + " median")
        ax.set_xlabel("table spacing in log10 rho [dex]")
        ax.set_ylabel("relative error vs analytic model")
        ax.legend(fontsize=7)
        RESULTS.mkdir(parents=True, exist_ok=True)
        out = RESULTS / "tabulated_small_refinement.png"
        fig.tight_layout()
        fig.savefig(out, dpi=120)
        print(f"\nplot: {out}")
    except ImportError:
        print("matplotlib not available: no plot")


if __name__ == "__main__":
    main()
