"""Benchmark cases for ieos 15 (Helmholtz) on a synthetic helm_data.tab (Phantom's 271x101 layout,
written once to a temporary folder from the analytic free energy of
phantomeos_cli.testing.helmholtz_tables).  Phantom has no ieos 15 timing (no tables were available).

Inputs: C/O 50/50, rho = 10^U(-2, 8) g/cm^3, T = 10^U(6, 9.5) K, cgs code units.  u is the *exact*
energy of the analytic model at T (radiation + ions + analytic electrons + Coulomb, evaluated here
independently of the package), so the errors reported are those of the whole chain against the
model: interpolation error + Phantom's stopping tolerance |dT| < 1e-4 T0.  "cold": T0 = T*U(0.7, 1.4);
"warm": T0 = T (as in a Phantom run, where the previous step's T is the guess).
compute() runs the numba kernel (phantomeos_cli/eos/helmholtz/kernels.py), the only path; the numpy
oracle in tests/oracles/helmholtz.py is bit-identical and ~5x slower.  Measured on 2 shared cores at
1e6 particles: ~0.8-1.3 M/s (cold/warm).
"""
from __future__ import annotations

import atexit
import shutil
import tempfile
from pathlib import Path

import numpy as np

from phantomeos_cli.testing.helmholtz_tables import AnalyticElectronGas, write_helm_table

PI, KB, NA, C, SIGMA, QE = 3.1415926536, 1.38066e-16, 6.0221408577e23, 2.997924e10, 5.67051e-5, 4.8032068e-10
ABAR = 1.0 / (0.5 / 12 + 0.5 / 16)
ZBAR = ABAR * (0.5 * 6 / 12 + 0.5 * 8 / 16)
MODEL = AnalyticElectronGas()
_DIR = None


def table_dir() -> Path:
    global _DIR
    if _DIR is None:
        _DIR = Path(tempfile.mkdtemp(prefix="helmbench"))
        atexit.register(shutil.rmtree, _DIR, True)
        write_helm_table(_DIR, MODEL)
    return _DIR


def exact_eos(rho, T, abar=ABAR, zbar=ZBAR):
    """(P, e) of the analytic model: a T^4/3 + ideal ions + analytic electrons + Yakovlev-Shalybkov
    Coulomb (dropped where P, e or s would be <= 0, as Phantom does)."""
    a = 4 * SIGMA / C
    prad = a * T ** 4 / 3
    erad = 3 * prad / rho
    n_ion = NA * rho / abar
    pion = n_ion * KB * T
    eion = 1.5 * pion / rho
    x = abar ** 2.5 / (rho * NA)
    s = 2 * PI * 1.660538921e-24 * KB / 6.6260755e-27 ** 2 * T
    sion = (pion / rho + eion) / T + KB * NA / abar * np.log(x * s ** 1.5)
    srad = (prad / rho + erad) / T
    ye = zbar / abar
    din = ye * rho
    q = MODEL.derivatives(din, T)
    pele = din * din * q["fd"]
    sele = -q["ft"] * ye
    eele = ye * q["f"] + T * sele
    gam = zbar ** 2 * QE ** 2 * (4 * PI * n_ion / 3) ** (1 / 3) / (KB * T)
    strong = gam >= 1
    g4 = gam ** 0.25
    y = NA / abar * KB
    e_s = y * T * (-0.898004 * gam + 0.96786 * g4 + 0.220703 / g4 - 0.86097)
    s_s = -y * (3 * 0.96786 * g4 - 5 * 0.220703 / g4 - 0.86097 * (np.log(gam) - 1) - 2.5269)
    zw = 0.288675 * gam ** 1.5 - 0.29561 * gam ** 1.9885 / 3
    p_w = -pion * zw
    s_w = -y * (0.288675 * gam ** 1.5 - 0.29561 * (1.9885 - 1) / 1.9885 * gam ** 1.9885)
    pcoul = np.where(strong, rho * e_s / 3, p_w)
    ecoul = np.where(strong, e_s, 3 * p_w / rho)
    scoul = np.where(strong, s_s, s_w)
    drop = ((prad + pion + pele + pcoul <= 0) | (erad + eion + eele + ecoul <= 0)
            | (srad + sion + sele + scoul <= 0))
    pcoul = np.where(drop, 0.0, pcoul)
    ecoul = np.where(drop, 0.0, ecoul)
    return prad + pion + pele + pcoul, erad + eion + eele + ecoul


def cases(n, rng):
    rho = 10 ** rng.uniform(-2, 8, n)
    T = 10 ** rng.uniform(6, 9.5, n)
    p_exact, u = exact_eos(rho, T)
    d = table_dir()
    ref = {"temperature": T, "pressure": p_exact}
    return [
        dict(label="ieos 15 Helmholtz, synthetic table, cold (T0 = T*U(0.7,1.4))", ieos=15,
             kwargs=dict(rho=rho, u=u, temperature=T * rng.uniform(0.7, 1.4, n), tables=d), reference=ref),
        dict(label="ieos 15 Helmholtz, synthetic table, warm (T0 = T)", ieos=15,
             kwargs=dict(rho=rho, u=u, temperature=T.copy(), tables=d), reference=ref),
    ]
