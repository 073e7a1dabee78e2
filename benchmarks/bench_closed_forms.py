"""Closed-form EOS: ns/particle of the fused compiled kernels against the numpy code they replaced and a
numpy memory floor.

    python benchmarks/bench_closed_forms.py                    # N = 1e6 and 1e7, every closed form
    python benchmarks/bench_closed_forms.py --n 1000000 --ieos 2 3 --rounds 7

Per ieos (inputs: the first case of that ieos in benchmarks/cases_closed_forms.py, cases_barotropic.py,
cases_hiir.py, cases_tillotson.py) and N, the columns are ``min/median`` ns per particle over
``--rounds`` rounds, every method timed once per round, rounds interleaved (the machine is shared):

* ``compute 1t`` / ``compute 2t``: :func:`phantomeos_cli.compute` with rho given, threads=1 / 2 (two
  threads split the particles in two ranges and concatenate the results);
* ``fused 1t`` / ``fused 2t``: :func:`phantomeos_cli.api.evaluate` on an EOSState holding the dump's
  float32 h (itype None, massoftype, hfact) and x/y/z columns, as Plan.evaluate hands a chunk over;
  2t: the state cut in two halves evaluated on the thread pool, as the pipeline runs chunks (no merge);
* ``numpy``: the numpy code the kernels replaced (tests/oracles/closed_forms.py with numpy's ufuncs)
  through compute(), one thread;
* ``floor``: numpy passes that read the same inputs once and write the same outputs once into
  preallocated arrays (e.g. ieos 2: P = rho*u; cs = sqrt(u); T = 2u): the memory traffic alone.

No Phantom column: figures of Phantom timed in another session are not compared with;
benchmarks/bench_vs_phantom.py times Phantom's own loop in the same run (docs/benchmarks.md).

``cat /proc/loadavg`` is printed before and after each N.
"""
from __future__ import annotations

import argparse
import importlib.util
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numpy as np  # noqa: E402

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE.parent / "tests"))  # tests/oracles

from phantomeos_cli import compute, parallel  # noqa: E402
from phantomeos_cli.api import evaluate, normalise_quantities, params_slice, state_slice  # noqa: E402
from phantomeos_cli.eos import get_model  # noqa: E402
from phantomeos_cli.eos.registry import EOSState  # noqa: E402
from phantomeos_cli.params import resolve  # noqa: E402
from phantomeos_cli.units import Units  # noqa: E402

CLOSED_FORMS = (1, 2, 3, 4, 5, 6, 7, 8, 9, 11, 13, 14, 21, 22, 23, 25)
CASE_FILES = ("cases_closed_forms", "cases_barotropic", "cases_hiir", "cases_tillotson")
METHODS = ("compute 1t", "compute 2t", "fused 1t", "fused 2t", "numpy", "floor")
HFACT = 1.2


def load_cases(n: int, rng) -> dict:
    """{ieos: case}: the first case of each closed-form ieos in the case files."""
    out = {}
    for name in CASE_FILES:
        spec = importlib.util.spec_from_file_location(name, HERE / f"{name}.py")
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        for case in mod.cases(n, rng):
            if case["ieos"] in CLOSED_FORMS:
                out.setdefault(case["ieos"], case)
    return dict(sorted(out.items()))


class Bench:
    """Everything one ieos needs for every method, built once."""

    def __init__(self, case: dict):
        self.ieos = case["ieos"]
        self.kw = dict(case["kwargs"])
        self.rho = np.ascontiguousarray(self.kw.pop("rho"), dtype=np.float64)
        self.n = self.rho.shape[0]
        self.model = get_model(self.ieos)
        # the case's quantities (ieos 8, 9: P, cs, T as Phantom returns them), else all the model yields
        self.qs = normalise_quantities(self.model, self.kw.get("quantities"))
        self.params = resolve(self.model, overrides=self.kw.get("params") or {})
        units = self.kw.get("units")
        self.units = units if isinstance(units, Units) else Units.from_mapping(units)
        # the dump's view: float32 h giving (about) the same densities, positions as separate columns
        mass = float(np.median(self.rho))
        self.h = (HFACT * np.cbrt(mass / self.rho)).astype(np.float32)
        self.mot = np.array([mass])
        self.inputs = [self.rho] + [np.asarray(self.kw[k], dtype=np.float64) for k in ("u", "temperature")
                                    if self.kw.get(k) is not None]
        self.xyz = None
        if self.kw.get("xyz") is not None:
            self.xyz = np.ascontiguousarray(self.kw["xyz"], dtype=np.float64)
            self.cols = [np.ascontiguousarray(self.xyz[:, k]) for k in range(3)]
            self.inputs += self.cols
        self.outputs = [np.empty(self.n) for _ in self.qs]

    def state_h(self) -> EOSState:
        st = EOSState(rho=None, units=self.units, quantities=frozenset(self.qs), h=self.h, itype=None,
                      massoftype=self.mot, hfact=HFACT)
        st.u = self.kw.get("u")
        st.temperature = self.kw.get("temperature")
        st.sinks = None if self.kw.get("sinks") is None else np.atleast_2d(np.asarray(self.kw["sinks"], float))
        if self.xyz is not None:
            st.x, st.y, st.z = self.cols
        return st

    def runner(self, method: str):
        if method.startswith("compute"):
            threads = int(method.split()[1][0])
            return lambda: compute(self.ieos, self.rho, **self.kw, threads=threads)
        if method.startswith("fused"):
            state = self.state_h()
            if method.endswith("1t"):
                return lambda: evaluate(self.model, state, self.params, self.qs)
            ranges = parallel.split_range(self.n, 2)
            parts = [(state_slice(state, a, b), params_slice(self.params, self.n, a, b)) for a, b in ranges]
            return lambda: parallel.map_ordered(lambda sp: evaluate(self.model, sp[0], sp[1], self.qs), parts, 2)
        if method == "numpy":
            from oracles import closed_forms, model_replaced
            from oracles.zerotemp import zerotemp_cgs_numpy

            func = closed_forms.ORACLES.get(self.ieos)
            if func is None:  # ieos 25: the numpy statement of tests/oracles/zerotemp.py
                func = _zerotemp_numpy(zerotemp_cgs_numpy)

            def run():
                with closed_forms.numpy_math(), model_replaced(self.ieos, func):
                    return compute(self.ieos, self.rho, **self.kw, threads=1)
            return run
        if method == "floor":
            return self.floor
        raise ValueError(method)

    def floor(self):
        """Read every input once, write every output once (numpy, preallocated outputs)."""
        ins, outs = self.inputs, self.outputs
        k = len(outs)
        groups = [ins[j::k] for j in range(k)]  # inputs shared out over the outputs
        for o, g in zip(outs, groups):
            if len(g) == 0:
                o.fill(1.0)  # more outputs than inputs: write-only
            elif len(g) == 1:
                np.multiply(g[0], 2.0, out=o)
            else:
                np.multiply(g[0], g[1], out=o)
                for extra in g[2:]:
                    np.add(o, extra, out=o)


def _zerotemp_numpy(zerotemp_cgs_numpy):
    from phantomeos_cli.eos import zerotemp as zt

    def func(state, p):
        u = state.units
        mu_e = zt.mu_e_from([p[s[0]] for s in zt.SPECIES])
        pres, cs = zerotemp_cgs_numpy(state.rho * u.unit_density, mu_e)
        with np.errstate(all="ignore"):
            return {"ponrho": (pres / u.unit_pressure) / state.rho, "sound_speed": cs / u.unit_velocity,
                    "temperature": np.zeros(state.rho.shape[0])}
    return func


def loadavg() -> str:
    try:
        return Path("/proc/loadavg").read_text().split(" ", 3)[:3].__str__()
    except OSError:
        return "?"


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=float, nargs="+", default=[1e6, 1e7])
    ap.add_argument("--ieos", type=int, nargs="*", default=None)
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--methods", nargs="*", default=list(METHODS), choices=METHODS)
    args = ap.parse_args(argv)
    rng = np.random.default_rng(12345)
    for n in (int(x) for x in args.n):
        cases = load_cases(n, rng)
        print(f"\nN = {n:.0e}   loadavg before: {loadavg()}")
        hdr = f"{'ieos':>4} " + " ".join(f"{m:>13}" for m in args.methods)
        print(hdr + "\n" + "-" * len(hdr))
        for ieos, case in cases.items():
            if args.ieos and ieos not in args.ieos:
                continue
            b = Bench(case)
            runs = {m: b.runner(m) for m in args.methods}
            for run in runs.values():  # warm-up: compilation (cached after the first process), pool start
                run()
            times = {m: [] for m in runs}
            for _ in range(args.rounds):
                for m, run in runs.items():
                    t0 = time.perf_counter()
                    run()
                    times[m].append((time.perf_counter() - t0) / b.n * 1e9)
            cells = [f"{min(t):6.1f}/{np.median(t):<6.1f}" for t in times.values()]
            print(f"{ieos:>4} " + " ".join(f"{c:>13}" for c in cells))
            sys.stdout.flush()
            del b, runs
        print(f"loadavg after: {loadavg()}")
    print("\nns/particle, min/median over rounds.  Against Phantom's own loop, timed in the same run: "
          "benchmarks/bench_vs_phantom.py.")


if __name__ == "__main__":
    main()
