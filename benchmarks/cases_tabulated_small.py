"""Benchmark cases for the tabulated ieos 16 (Shen NL3) and 24 (Stamatellos/Lombardi) on synthetic
tables in Phantom's formats (the real tables are not available here).

* ieos 16: a full-size 328 x 109 x 53 table (Phantom's dims, 106 MB, memory-mapped) of the analytic
  polytrope-plus-ideal-gas model; n_B = 10^U(-4, 0) fm^-3, T = 10^U(0, 1.7) MeV (cgs units; the u
  column carries T in K).  Reference: the analytic pressure (the error is the table's interpolation
  error, not round-off).
* ieos 24: a 100 x 200 table (real eos_lom.dat-like range) of the power-law gas; rho = 10^U(-22,-2)
  g/cm^3, T = 10^U(1, 3.5) K, u from the model.  Reference: the analytic T and P = kB rho T/(mu mH).
Tables are written once to benchmarks/results/tables (gitignored).  Phantom has no timing for either.
"""
from __future__ import annotations

from pathlib import Path

from phantomeos_cli.constants import kb_on_mh
from phantomeos_cli.eos.shen import model as shen
from phantomeos_cli.testing.lombardi_tables import PowerLawGas, write_lombardi_table
from phantomeos_cli.testing.shen_tables import PolytropePlusIdeal, write_shen_table

TABLES = Path(__file__).resolve().parent / "results" / "tables"


def shen_dir() -> Path:
    d = TABLES / "shen_full"
    if not (d / shen.FILENAME).is_file():
        write_shen_table(d, nr=shen.NR, nt=shen.NT, ny=shen.NY)
    return d


def lombardi_dir() -> Path:
    d = TABLES / "lombardi_100x200"
    if not (d / "eos_lom.dat").is_file():
        write_lombardi_table(d, nx=100, ny=200)
    return d


def cases(n, rng):
    out = []
    m16 = PolytropePlusIdeal()
    nb = 10 ** rng.uniform(-4.0, 0.0, n)
    T_MeV = 10 ** rng.uniform(0.0, 1.7, n)
    out.append({"label": "ieos16 Shen NL3 synthetic 328x109x53 (n_B 1e-4..1 fm^-3, T 1..50 MeV)", "ieos": 16,
                "kwargs": {"rho": nb * shen.AMU_FM3, "u": T_MeV * shen.MEVTOK, "tables": str(shen_dir())},
                "reference": {"pressure": m16.pressure(nb, T_MeV) * shen.MEV_FM3}})
    m24 = PowerLawGas()
    rho = 10 ** rng.uniform(-22.0, -2.0, n)
    T = 10 ** rng.uniform(1.0, 3.5, n)
    u = m24.energy(rho, T)
    out.append({"label": "ieos24 Lombardi synthetic 100x200 (rho 1e-22..1e-2, T 10..3000 K)", "ieos": 24,
                "kwargs": {"rho": rho, "u": u, "tables": str(lombardi_dir())},
                "reference": {"temperature": T, "pressure": kb_on_mh * rho * T / m24.mu(rho)}})
    return out
