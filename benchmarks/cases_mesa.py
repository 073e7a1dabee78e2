"""Benchmark cases for ieos 10 (MESA tables) on synthetic tables in Phantom's format.

Phantom is not timed on ieos 10 (its tables are not in the repository; see
../shared/reference/README.md).  The tables tabulate ideal gas +
radiation with mu = 0.6 for every (X, Z) (phantomeos_cli.testing.mesa_tables) on the default grid
refined 2x (dlogE = 0.1, dlogV = 0.25); the reference answer is that analytic model at the same
(rho, u), so "worst err" is the table interpolation error (~1e-4 relative; see bench_mesa.py for
its convergence).  Tables are written once to benchmarks/results/mesa_synthetic/ (gitignored).
"""
from __future__ import annotations

from pathlib import Path

from phantomeos_cli.testing import mesa_tables as mt

MU = 0.6
REFINE = 2
_DIR = Path(__file__).resolve().parent / "results" / "mesa_synthetic"


def table_dir(refine: int = REFINE, mu: float = MU) -> Path:
    d = _DIR / f"refine{refine}_mu{mu}"
    if not (d / mt.phantom_filenames()[-1]).exists():
        logE, logV = mt.default_grid(refine)
        mt.write_uniform_tables(d, logE, logV, mu=mu)
    return d


def cases(n, rng):
    d = table_dir()
    logE, logV = mt.default_grid(REFINE)
    out = []
    # strictly interior (Phantom's cubic branch)
    le = rng.uniform(logE[1], logE[-2], n)
    lv = rng.uniform(logV[1], logV[-2], n)
    rho, u = mt.rho_from_logs(lv, le), 10.0 ** le
    m = mt.model(rho, u, MU)
    out.append({"label": f"MESA synthetic, interior (cubic), N={n}", "ieos": 10,
                "kwargs": {"rho": rho, "u": u, "tables": str(d)},
                "reference": {"pressure": m["P"], "temperature": m["T"], "gamma": m["Gamma1"]}})
    # the whole table plus a 5% margin on each side: cubic, outer-cell bilinear and extrapolation
    wE, wV = logE[-1] - logE[0], logV[-1] - logV[0]
    le = rng.uniform(logE[0] - 0.05 * wE, logE[-1] + 0.05 * wE, n)
    lv = rng.uniform(logV[0] - 0.05 * wV, logV[-1] + 0.05 * wV, n)
    rho, u = mt.rho_from_logs(lv, le), 10.0 ** le
    out.append({"label": f"MESA synthetic, table+5% margins, N={n}", "ieos": 10,
                "kwargs": {"rho": rho, "u": u, "tables": str(d)}})
    return out
