"""Helmholtz EOS (ieos 15): interpolation error against the analytic model as the grid is refined.

    python benchmarks/bench_helmholtz.py [--n 20000]

Tables are built in memory from the analytic free energy of phantomeos_cli.testing.helmholtz_tables
on Phantom's grid (log10 T = 3..13, log10 ye*rho = -12..15) at sizes from 55x21 (0.5 dex) to
1081x401 (0.025 dex); 271x101 (0.1 dex) is Phantom's standard table.  Points: random off-grid
(rho, T) with rho = 10^U(-2, 8) g/cm^3, T = 10^U(6, 9.5) K (C/O 50/50).  Errors are relative to the
model: the electron free energy f, pressure P_e = din^2 f_d, entropy -ye f_t, f_tt (c_v), the
bicubic dpdf, the total pressure at given (rho, T), and T recovered from the exact u (Newton to
1e-12 so that the interpolation, not Phantom's 1e-4 stopping rule, sets the error).  A log-log plot
of the median errors goes to benchmarks/results/helmholtz_interp_error.png.

The interpolants f, P_e, s_e, f_tt, dpdf are those of the numpy oracle (tests/oracles/helmholtz.py,
bit-identical to the kernel, which does not return them separately); P_tot, its timing and T(u) come
from the compiled kernels the program runs.
"""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE.parent / "tests"))  # the numpy oracle's interpolation layer
sys.path.insert(0, str(HERE))

from cases_helmholtz import ABAR, MODEL, ZBAR, exact_eos  # noqa: E402
from oracles import helmholtz as hi  # noqa: E402

from phantomeos_cli.eos.helmholtz.kernels import pres_sound  # noqa: E402
from phantomeos_cli.eos.helmholtz.model import solve_temperature  # noqa: E402

SHAPES = ((55, 21), (136, 51), (271, 101), (541, 201), (1081, 401))


def rel(a, b):
    return np.abs(a / b - 1.0)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=20000)
    ap.add_argument("--no-plot", action="store_true")
    args = ap.parse_args(argv)
    rng = np.random.default_rng(42)
    n = args.n
    rho = 10 ** rng.uniform(-2, 8, n)
    T = 10 ** rng.uniform(6, 9.5, n)
    ye = ZBAR / ABAR
    din = ye * rho
    q = MODEL.derivatives(din, T)
    p_exact, u_exact = exact_eos(rho, T)
    cols = ("f", "P_e", "s_e", "f_tt", "dpdf", "P_tot", "T(u)")
    rows = []
    print(f"# {n} random points; relative error vs the analytic model: median / max")
    print(f"{'grid':>10} {'dex':>6} " + " ".join(f"{c:>19}" for c in cols) + f" {'ms/1e5 P(rho,T)':>16}")
    for shape in SHAPES:
        tab = MODEL.table(shape)
        fe = hi.free_energy(tab, T, din)
        dp = hi.cubic(tab, ("dpdf", "dpdfd", "dpdft", "dpdfdt"), T, din)
        pres_sound(tab, T[:10], rho[:10], ABAR, ZBAR)  # packs the table's cells (once per table)
        t0 = time.perf_counter()
        r = pres_sound(tab, T, rho, ABAR, ZBAR)
        dt = (time.perf_counter() - t0) / n * 1e5 * 1e3
        sol = solve_temperature(tab, rho, u_exact, T, ABAR, ZBAR, maxiter=50, tol=1e-12)
        errs = {
            "f": rel(fe["free"], q["f"]),
            "P_e": rel(din * din * fe["df_d"], din * din * q["fd"]),
            "s_e": rel(fe["df_t"], q["ft"]),
            "f_tt": rel(fe["df_tt"], q["ftt"]),
            "dpdf": rel(dp, q["dpdf"]),
            "P_tot": rel(r["pres"], p_exact),
            "T(u)": rel(sol["temperature"], T),
        }
        dex = (15.0 - -12.0) / (shape[0] - 1)
        rows.append((dex, {k: (np.median(v), np.max(v)) for k, v in errs.items()}))
        cells = " ".join(f"{np.median(errs[c]):8.2e}/{np.max(errs[c]):8.2e}  " for c in cols)
        print(f"{shape[0]:>4}x{shape[1]:<5} {dex:6.3f} {cells} {dt:16.1f}")
    # observed orders between successive grids (median errors)
    print("# observed order log2(err_coarse/err_fine) of the median errors:")
    for (h0, e0), (h1, e1) in zip(rows[:-1], rows[1:]):
        orders = " ".join(f"{c}={np.log(e0[c][0] / e1[c][0]) / np.log(h0 / h1):5.2f}" for c in cols)
        print(f"#   {h0:.3f} -> {h1:.3f} dex: {orders}")
    if not args.no_plot:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        out = HERE / "results"
        out.mkdir(exist_ok=True)
        fig, ax = plt.subplots(figsize=(6.5, 4.5))
        h = np.array([r[0] for r in rows])
        for c in cols:
            ax.loglog(h, [r[1][c][0] for r in rows], "o-", label=c)
        ax.loglog(h, 1e-9 * (h / 0.1) ** 6, "k:", label="h^6")
        ax.loglog(h, 1e-6 * (h / 0.1) ** 4, "k--", label="h^4")
        ax.axvline(0.1, color="grey", lw=0.8)
        ax.set_xlabel("grid spacing [dex] (Phantom's table: 0.1)")
        ax.set_ylabel("median relative error vs analytic model")
        ax.set_title("ieos 15 Helmholtz: interpolation error")
        ax.legend(fontsize=7, ncol=2)
        fig.tight_layout()
        path = out / "helmholtz_interp_error.png"
        fig.savefig(path, dpi=120)
        print(f"# plot: {path}")


if __name__ == "__main__":
    main()
