"""libm's exp by kind of argument, as the kernels call it (numba, no fastmath); prints a table.

    python benchmarks/bench_libm_exp.py [--n 1000000] [--reps 9] [--markdown]

What ``phantomeos_cli.eos.tillotson._exp`` is for: an argument whose exp underflows to zero takes libm's
error-reporting path, slower than an ordinary argument; passed as -inf it returns the same +0 at once.  Rows:
ordinary arguments (-50 .. 0), underflowing ones (-1e6 .. -800) called as they are and through ``_exp``, and
an even random mix of the two (branches in libm that the processor cannot predict), as they are and through
``_exp``.  A loop that skips the call with a branch is timed too: the compiler vectorises it into calls on
every lane and a mask, so it costs what the plain call costs.  Every variant is checked to give the plain
call's bits.  ns per call, min and median of ``--reps`` calls over ``--n`` arguments, one thread.
"""
from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))
import numba  # noqa: E402
from report import print_table  # noqa: E402

from phantomeos_cli.eos.tillotson import EXP_ZERO, _exp  # noqa: E402


@numba.njit(nogil=True, error_model="numpy")
def plain(x, o):
    for i in range(x.shape[0]):
        o[i] = np.exp(x[i])


@numba.njit(nogil=True, error_model="numpy")
def through_exp(x, o):
    for i in range(x.shape[0]):
        o[i] = _exp(x[i])


@numba.njit(nogil=True, error_model="numpy")
def branch(x, o):
    for i in range(x.shape[0]):
        xi = x[i]
        o[i] = 0.0 if xi < EXP_ZERO else np.exp(xi)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=1_000_000)
    ap.add_argument("--reps", type=int, default=9)
    ap.add_argument("--markdown", action="store_true")
    a = ap.parse_args()
    load0 = os.getloadavg()[0]
    rng = np.random.default_rng(0)
    n = a.n
    cases = {"ordinary (-50 .. 0)": rng.uniform(-50.0, 0.0, n),
             "underflowing (-1e6 .. -800)": -(10 ** rng.uniform(np.log10(800.0), 6.0, n)),
             "half and half, random": np.where(rng.random(n) < 0.5, rng.uniform(-50.0, 0.0, n), -1e4)}
    o, ref = np.empty(n), np.empty(n)
    lines = []
    for label, x in cases.items():
        plain(x, ref)
        for name, fn in (("np.exp", plain), ("tillotson._exp", through_exp), ("branch around np.exp", branch)):
            fn(x, o)
            assert np.array_equal(o.view(np.uint64), ref.view(np.uint64)), (label, name)
            ts = []
            for _ in range(a.reps):
                t0 = time.perf_counter()
                fn(x, o)
                ts.append(time.perf_counter() - t0)
            lines.append([label, name, f"{1e9 * min(ts) / n:.2f}", f"{1e9 * statistics.median(ts) / n:.2f}", "yes"])
    load1 = os.getloadavg()[0]
    head = (f"date {time.strftime('%Y-%m-%d %H:%M')}, {platform.machine()} {os.cpu_count()} cores, load {load0:.2f} "
            f"-> {load1:.2f}; numba {numba.__version__}; {n} arguments, {a.reps} calls per row, one row after another")
    print_table(head, ["arguments", "call", "ns/call min", "ns/call median", "same bits as np.exp"], lines, a.markdown)


if __name__ == "__main__":
    main()
