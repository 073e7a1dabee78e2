"""ieos 20: speed against solver tolerance (eos_rtol, a phantom-eos option), numba and numpy.

python benchmarks/bench_gasradrec.py [--n 100000]
Prints particles/s, ns/particle, iterations mean/max and the worst relative error in T against a
bisection reference, for cold (own guess) and warm (temp_in = converged T) starts."""
from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from cases_gasradrec import PHANTOM_NS, STAR, _inputs, refine_reference  # noqa: E402

from phantomeos_cli import compute  # noqa: E402
from phantomeos_cli.eos import _ionization as ion  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=100_000)
    ap.add_argument("--solvers", nargs="+", default=["numba", "numpy"])
    a = ap.parse_args(argv)
    rng = np.random.default_rng(2024)
    rho, u, d, uc = _inputs(a.n, rng)
    base = {"X": 0.7, "Z": 0.02, "mu": 0.6}
    T0 = compute(20, rho, u=u, units=STAR, params={**base, "eos_rtol": 1e-14})["temperature"]
    Tref = refine_reference(d, uc * d, T0, 0.7, 0.28, ion.eion_for(0))
    print(f"{'solver':<6} {'start':<5} {'rtol':>7} {'Mpart/s':>8} {'ns/part':>8} {'Phantom ns':>10} {'speedup':>7} "
          f"{'iter mean/max':>13} {'worst T err':>11}")
    for solver in a.solvers:
        for rtol in (1e-6, 1e-8, 1e-10, 1e-12, 1e-13, 1e-14, 1e-15):
            for start in ("cold", "warm"):
                p = {**base, "eos_rtol": rtol, "eos_solver": solver}
                kw = dict(u=u, units=STAR, params=p, temperature=None if start == "cold" else T0)
                compute(20, rho[:10], u=u[:10], units=STAR, params=p)
                t = time.perf_counter()
                r = compute(20, rho, **kw)
                dt = time.perf_counter() - t
                ns = dt / a.n * 1e9
                err = np.nanmax(np.abs(r["temperature"] / Tref - 1))
                print(f"{solver:<6} {start:<5} {rtol:>7.0e} {a.n / dt / 1e6:>8.3f} {ns:>8.0f} {PHANTOM_NS[start]:>10.0f} "
                      f"{PHANTOM_NS[start] / ns:>6.1f}x {r.iterations.mean():>8.2f}/{r.iterations.max():<4} {err:>11.2e}")
                sys.stdout.flush()


if __name__ == "__main__":
    main()
