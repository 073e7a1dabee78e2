"""ieos 20: speed against solver tolerance (eos_rtol, a phantom-eos option), the kernel (the program)
and the numpy oracle of the tests (tests/oracles/gasradrec.py, put in the registry here).

python benchmarks/bench_gasradrec.py [--n 100000] [--repeat 5] [--solvers kernel oracle]
               [--rtol 1e-6 1e-9 1e-12 1e-14]
Prints, for cold (own guess) and warm (temp_in = converged T) starts, particles/s and ns/particle
(median over --repeat runs of compute(); wall clock and, in brackets, this process's CPU time, which
is less sensitive to other jobs on a shared machine), the
iterations mean/max and the worst relative error in T against a bisection reference.  Also the
one-off cost of the cold-start guess table (built once per composition and process; it is not in
the timings, which follow a warm-up call)."""
from __future__ import annotations

import argparse
import contextlib
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))  # tests/oracles
from cases_gasradrec import STAR, _inputs, refine_reference  # noqa: E402
from oracles import gasradrec as oracle  # noqa: E402
from oracles import model_replaced  # noqa: E402

from phantomeos_cli import compute  # noqa: E402
from phantomeos_cli.eos.gasradrec import ionization as ion  # noqa: E402
from phantomeos_cli.eos.gasradrec import model as G  # noqa: E402


def implementation(solver):
    """Context in which compute(20, ...) runs 'kernel' (the program) or 'oracle' (numpy)."""
    if solver == "kernel":
        return contextlib.nullcontext()
    if solver == "oracle":
        return model_replaced(20, oracle.gasradrec_numpy)
    raise SystemExit(f"--solvers: 'kernel' or 'oracle', not {solver!r}")


def timed(fn, repeat):
    wall, cpu = [], []
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        res = fn()
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return float(np.median(wall)), float(np.median(cpu)), res


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=100_000)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--solvers", nargs="+", default=["kernel", "oracle"])
    ap.add_argument("--rtol", type=float, nargs="+", default=[1e-6, 1e-9, 1e-12, 1e-14],
                    help="eos_rtol values (its range: 1e-14 to 1e-3; the default list ends at the tightest)")
    a = ap.parse_args(argv)
    rng = np.random.default_rng(2024)
    rho, u, d, uc = _inputs(a.n, rng)
    base = {"X": 0.7, "Z": 0.02, "mu": 0.6}
    T0 = compute(20, rho, u=u, units=STAR, params={**base, "eos_rtol": 1e-14})["temperature"]
    Tref = refine_reference(d, uc * d, T0, 0.7, 0.28, ion.eion_for(0))
    print(f"N = {a.n}, median of {a.repeat}; load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores")
    for solver in a.solvers:
        build = G.guess_table if solver == "kernel" else oracle.guess_table_numpy
        G._TABLES.clear()
        oracle._TABLES.clear()
        t = time.perf_counter()
        build(np.array(0.7), np.array(0.28), ion.eion_for(0))
        print(f"{solver}: guess table built in {1e3 * (time.perf_counter() - t):.1f} ms (once per composition)")
    print(f"{'solver':<6} {'start':<5} {'rtol':>7} {'Mpart/s':>8} {'ns/part (cpu)':>14} "
          f"{'iter mean/max':>13} {'worst T err':>11}")
    for solver in a.solvers:
        for rtol in a.rtol:
            for start in ("cold", "warm"):
                p = {**base, "eos_rtol": rtol}
                kw = dict(u=u, units=STAR, params=p, temperature=None if start == "cold" else T0)
                with implementation(solver):
                    compute(20, rho[:10], u=u[:10], units=STAR, params=p)
                    wall, cpu, r = timed(lambda: compute(20, rho, **kw), a.repeat)
                ns, ns_cpu = wall / a.n * 1e9, cpu / a.n * 1e9
                err = np.nanmax(np.abs(r["temperature"] / Tref - 1))
                print(f"{solver:<6} {start:<5} {rtol:>7.0e} {a.n / wall / 1e6:>8.3f} {ns:>6.0f} ({ns_cpu:>5.0f}) "
                      f"{r.iterations.mean():>8.2f}/{r.iterations.max():<4} {err:>11.2e}")
                sys.stdout.flush()


if __name__ == "__main__":
    main()
