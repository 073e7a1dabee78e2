"""ieos 12: speed against solver tolerance (``eos_rtol``), for the compiled kernel (the program) and the
numpy oracle of the tests (tests/oracles/idealplusrad.py).

    python benchmarks/bench_idealplusrad.py [--n 1000000] [--repeat 3]

Per regime and tolerance: particles/s and ns/particle of phantomeos_cli.compute (one core), mean/max
Newton iterations, worst relative error of T and of P against a long-double solve of the same inputs
(benchmarks/cases_idealplusrad.py).  Phantom's loop on the same inputs: benchmarks/bench_vs_phantom.py.
"""
from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("NUMBA_NUM_THREADS", "1")
os.environ.setdefault("PHANTOM_EOS_THREADS", "1")  # compute() on one thread, as the table says

import numpy as np  # noqa: E402

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE.parent / "tests"))  # tests/oracles

from cases_idealplusrad import STAR, reference_solution, regime_inputs  # noqa: E402
from oracles.idealplusrad import idealplusrad_numpy  # noqa: E402

from phantomeos_cli import compute  # noqa: E402
from phantomeos_cli.eos import get_model  # noqa: E402
from phantomeos_cli.eos.registry import EOSState  # noqa: E402
from phantomeos_cli.params import resolve  # noqa: E402


def relerr(a, b):
    return float(np.max(np.abs(np.asarray(a) / np.asarray(b) - 1.0)))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1_000_000)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--rtol", type=float, nargs="+", default=[1e-6, 1e-9, 1e-12, 1e-15])
    ap.add_argument("--numpy-n", type=int, default=200_000, help="N for the (slow) numpy oracle rows")
    args = ap.parse_args(argv)
    rng = np.random.default_rng(2024)
    hdr = (f"{'regime':<12} {'impl':<7} {'rtol':>7} {'N':>8} {'Mpart/s':>8} {'ns/part':>8} "
           f"{'iter mean/max':>13} {'err T':>9} {'err P':>9}")
    print(hdr)
    print("-" * len(hdr))
    model = get_model(12)
    for regime in ("phantom", "gas", "transition", "radiation"):
        rho, u = regime_inputs(regime, args.n, rng)
        ref = reference_solution(rho, u, 0.6)
        for backend in ("kernel", "oracle"):
            n = args.n if backend == "kernel" else min(args.n, args.numpy_n)
            r, e = rho[:n], u[:n]
            for rtol in args.rtol:
                if backend == "kernel":
                    run = lambda: compute(12, r, u=e, units=STAR, params={"mu": 0.6, "eos_rtol": rtol})  # noqa: E731
                else:
                    p = resolve(model, overrides={"mu": 0.6, "eos_rtol": rtol})
                    st = EOSState(rho=r, u=e, units=STAR, quantities=frozenset())
                    run = lambda: idealplusrad_numpy(st, p)  # noqa: E731
                res = run()
                best = float("inf")
                for _ in range(args.repeat):
                    t0 = time.perf_counter()
                    res = run()
                    best = min(best, time.perf_counter() - t0)
                pres = res["pressure"] if "pressure" in res else res["ponrho"] * r
                it = np.asarray(res["iterations"] if isinstance(res, dict) and "iterations" in res
                                else res.iterations)
                print(f"{regime:<12} {backend:<7} {rtol:>7.0e} {n:>8} {n / best / 1e6:>8.2f} {best / n * 1e9:>8.1f} "
                      f"{it.mean():>7.2f}/{it.max():<5} {relerr(res['temperature'], ref['temperature'][:n]):>9.2e} "
                      f"{relerr(pres, ref['pressure'][:n]):>9.2e}")
                sys.stdout.flush()


if __name__ == "__main__":
    main()
