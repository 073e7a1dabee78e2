"""ieos 10 (MESA tables): interpolation error against the analytic model as the synthetic grid is refined.

    python benchmarks/bench_mesa.py [--n 200000] [--refine 1 2 4 8 16]

For each refinement r of the default grid (dlogE = 0.2/r, dlogV = 0.5/r; ideal gas + radiation,
mu = 0.6) the table prints the worst |error| of log10 P and log10 T at random points strictly inside
the table (Phantom's cubic branch) and in the outermost E cell (bilinear branch), the leading-order
bounds of tests/test_mesa.py, the observed order between successive refinements (3 and 2 expected),
and the throughput.  A log-log plot goes to benchmarks/results/mesa_refinement.png.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE))

from cases_mesa import MU, table_dir  # noqa: E402

from phantomeos_cli import compute  # noqa: E402
from phantomeos_cli.testing import mesa_tables as mt  # noqa: E402


def f(le, lv, col):
    return mt.model(mt.rho_from_logs(lv, le), 10.0 ** le, MU)[col]


def deriv_max(col, axis, order, s=0.01):
    LE, LV = np.meshgrid(np.linspace(12, 16, 161), np.linspace(0, 14, 281), indexing="ij")
    g = (lambda k: f(LE + k * s, LV, col)) if axis == 0 else (lambda k: f(LE, LV + k * s, col))
    if order == 2:
        d = (g(1) - 2 * g(0) + g(-1)) / s ** 2
    else:
        d = (g(2) - 2 * g(1) + 2 * g(-1) - g(-2)) / (2 * s ** 3)
    return float(np.max(np.abs(d)))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=200_000)
    ap.add_argument("--refine", type=int, nargs="+", default=[1, 2, 4, 8, 16])
    args = ap.parse_args(argv)
    rng = np.random.default_rng(7)
    c3 = np.sqrt(3) / 108
    M3 = {c: (deriv_max(c, 0, 3), deriv_max(c, 1, 3)) for c in ("logP", "logT")}
    M2 = {c: (deriv_max(c, 0, 2), deriv_max(c, 1, 2)) for c in ("logP", "logT")}
    rows = []
    hdr = (f"{'refine':>6} {'dlogE':>7} {'dlogV':>7} {'cubic logP':>11} {'bound':>9} {'cubic logT':>11} {'bound':>9} "
           f"{'order':>5} {'bilin logP':>11} {'bound':>9} {'order':>5} {'Mpart/s':>8}")
    print(hdr)
    print("-" * len(hdr))
    for r in args.refine:
        d = table_dir(r)
        logE, logV = mt.default_grid(r)
        hE, hV = logE[1] - logE[0], logV[1] - logV[0]
        le = rng.uniform(logE[1], logE[-2], args.n)
        lv = rng.uniform(logV[1], logV[-2], args.n)
        rho, u = mt.rho_from_logs(lv, le), 10.0 ** le
        compute(10, rho[:10], u=u[:10], tables=str(d))  # load the table
        t0 = time.perf_counter()
        res = compute(10, rho, u=u, tables=str(d))
        dt = time.perf_counter() - t0
        eP = float(np.max(np.abs(np.log10(res["pressure"]) - f(le, lv, "logP"))))
        eT = float(np.max(np.abs(np.log10(res["temperature"]) - f(le, lv, "logT"))))
        bP = 1.25 * c3 * hE ** 3 * M3["logP"][0] + c3 * hV ** 3 * M3["logP"][1]
        bT = 1.25 * c3 * hE ** 3 * M3["logT"][0] + c3 * hV ** 3 * M3["logT"][1]
        m = max(2000, args.n // 10)
        le2 = rng.uniform(logE[0], logE[1], m)
        lv2 = rng.uniform(logV[1], logV[-2], m)
        res2 = compute(10, mt.rho_from_logs(lv2, le2), u=10.0 ** le2, tables=str(d))
        eB = float(np.max(np.abs(np.log10(res2["pressure"]) - f(le2, lv2, "logP"))))
        bB = hE ** 2 / 8 * M2["logP"][0] + hV ** 2 / 8 * M2["logP"][1]
        rows.append((r, hE, hV, eP, eT, eB))
        oc = f"{np.log2(rows[-2][3] / eP):5.2f}" if len(rows) > 1 else "    -"
        ob = f"{np.log2(rows[-2][5] / eB):5.2f}" if len(rows) > 1 else "    -"
        print(f"{r:>6} {hE:>7.4f} {hV:>7.4f} {eP:>11.3e} {bP:>9.2e} {eT:>11.3e} {bT:>9.2e} {oc} "
              f"{eB:>11.3e} {bB:>9.2e} {ob} {args.n / dt / 1e6:>8.2f}")
    print("errors are |log10 interpolated - log10 analytic|; relative error of P, T = ln(10) x that")
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib not installed: no plot")
        return
    a = np.array(rows)
    fig, ax = plt.subplots(figsize=(6, 4.5))
    ax.loglog(a[:, 1], a[:, 3], "o-", label="interior (cubic), log10 P")
    ax.loglog(a[:, 1], a[:, 4], "s-", label="interior (cubic), log10 T")
    ax.loglog(a[:, 1], a[:, 5], "^-", label="outer cell (bilinear), log10 P")
    ax.loglog(a[:, 1], a[0, 3] * (a[:, 1] / a[0, 1]) ** 3, "k:", label="h^3")
    ax.loglog(a[:, 1], a[0, 5] * (a[:, 1] / a[0, 1]) ** 2, "k--", label="h^2")
    ax.set_xlabel("dlogE (dlogV = 2.5 dlogE)")
    ax.set_ylabel("max |error| in log10")
    ax.set_title("ieos 10 on synthetic MESA tables (ideal gas + radiation)")
    ax.legend(fontsize=8)
    out = HERE / "results" / "mesa_refinement.png"
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(out, dpi=120)
    print(f"plot: {out}")


if __name__ == "__main__":
    main()
