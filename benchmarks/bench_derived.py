"""Cost of each derived quantity over P, T, cs alone (phantomeos_cli.compute, one thread).

    python benchmarks/bench_derived.py [--n 1000000 10000000] [--repeat 3] [--markdown]

Per EOS (ieos 2, 12, 20) and quantity: the best of ``--repeat`` wall times of compute() asked for P, T, cs
and for P, T, cs plus that quantity, the extra ns/particle and the ratio.  The derived quantities run as
one more compiled pass over the EOS's outputs (no second EOS solve: entropy of ieos 12 and 20 is taken at
the EOS's own T, not re-solved from P; ieos 10's is one more lookup of the MESA tables, synthetic ones
written to a temporary folder here, inputs inside the table).  mach, h_over_r and toomre_q need a dump (velocities, annuli) and
kappa_bar/kappa_part the Lombardi table: not measured here.  Numbers are only meaningful on a quiet machine.
"""
from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("NUMBA_NUM_THREADS", "1")
os.environ.setdefault("PHANTOM_EOS_THREADS", "1")

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from phantomeos_cli import compute  # noqa: E402
from phantomeos_cli.units import Units  # noqa: E402

BASE = ["pressure", "temperature", "sound_speed"]
CASES = {2: (["entropy", "x_HII"], {"gamma": 5 / 3, "mu": 0.6}),
         10: (["entropy", "x_HII", "beta_rad"], {"X": 0.7, "Z": 0.02}),
         12: (["entropy", "x_HII", "beta_rad"], {"mu": 0.6}),
         20: (["entropy", "x_H2", "x_HII", "e_rec", "beta_rad", "sound_speed_exact"], {"X": 0.7, "Z": 0.02})}


def inputs_mesa(n, rng, units):
    """(rho, u) code units inside the synthetic MESA table (logE 12.2..15.8, logV 0.5..13.5)."""
    loge = rng.uniform(12.2, 15.8, n)
    rho = 10 ** (rng.uniform(0.5, 13.5, n) + 0.7 * loge - 20.0)
    return rho / units.unit_density, 10 ** loge / units.unit_ergg


def inputs(n, rng, units):
    rho = 10 ** rng.uniform(-12, -2, n)
    T = 10 ** rng.uniform(3.3, 6, n)
    u = 1.5 * 8.31446261815324e7 * T / 0.6 + 7.5646e-15 * T ** 4 / rho
    return rho / units.unit_density, u / units.unit_ergg


def best(f, repeat):
    f()  # warm: compile or load the kernels
    t = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        f()
        t.append(time.perf_counter() - t0)
    return min(t)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, nargs="+", default=[1_000_000, 10_000_000])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--markdown", action="store_true")
    args = ap.parse_args(argv)
    units = Units.from_dist_mass_G1(6.9595e10, 1.9891e33)
    rng = np.random.default_rng(20)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        from phantomeos_cli.testing.mesa_tables import write_synthetic_tables

        write_synthetic_tables(tmp)
        for n in args.n:
            for ieos, (extra, params) in CASES.items():
                rho, u = (inputs_mesa if ieos == 10 else inputs)(n, rng, units)
                kw = dict(u=u, units=units, params=params, tables=tmp if ieos == 10 else None)
                t0 = best(lambda: compute(ieos, rho, quantities=BASE, **kw), args.repeat)
                for q in extra:
                    t1 = best(lambda: compute(ieos, rho, quantities=BASE + [q], **kw), args.repeat)
                    rows.append((n, ieos, q, t0 / n * 1e9, (t1 - t0) / n * 1e9, t1 / t0))
    if args.markdown:
        print("| N | ieos | quantity | P, T, cs [ns/particle] | extra [ns/particle] | ratio |")
        print("|---|---|---|---|---|---|")
        for r in rows:
            print(f"| {r[0]:.0e} | {r[1]} | `{r[2]}` | {r[3]:.1f} | {r[4]:.1f} | {r[5]:.2f} |")
    else:
        print(f"{'N':>9} {'ieos':>4} {'quantity':<17} {'base ns':>8} {'extra ns':>9} {'ratio':>6}")
        for r in rows:
            print(f"{r[0]:>9.0e} {r[1]:>4} {r[2]:<17} {r[3]:>8.1f} {r[4]:>9.1f} {r[5]:>6.2f}")


if __name__ == "__main__":
    main()
