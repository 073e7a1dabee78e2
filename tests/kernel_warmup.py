"""Compile the kernels the test suite calls, once per test run, before the first test.

On a fresh clone numba's cache (``__pycache__`` beside the sources, or ``$NUMBA_CACHE_DIR``) is empty, and
each kernel used to be compiled by whichever test happened to call it first (a 2-particle test took 40 s),
one core at a time, and again by every subprocess a test started before the cache held it.
tests/conftest.py runs this script at the start of a session (``python tests/kernel_warmup.py --jobs 2``):
its tasks run in ``--jobs`` processes, so both cores compile, and write the cache; the tests, and the
processes they start, then load the kernels from it.  With a warm cache the script only loads them (a few
seconds).

The tasks come from the registry, not from a hand list, so that a new EOS is warmed by being registered:

* ``ieos:N`` for every ieos: :func:`phantomeos_cli.compute` on a few float64 particles with every input
  the model declares (u, xyz, sinks, temperature; small synthetic tables in Phantom's formats where it
  reads tables, from :mod:`phantomeos_cli.testing`), and, for models registered ``from_h``, the dump's
  path too (:func:`phantomeos_cli.api.evaluate` on a state holding float32 h, int8 itype, massoftype
  and separate x, y, z columns, as the pipeline hands a chunk over);
* ``variants:N`` for every closed form: the other argument types its kernel is called with (mu and
  gamma per particle; float64 h and int64 itype on the from-h path);
* ``dump:NAME`` for every sample dump in sample_dumps/: ``recompute_to_file`` (the pipeline, its
  statistics and writers).

``--report FILE`` writes JSON: per task its seconds and error (None when it ran), and per compiled kernel
(``module.name``) the signatures the processes hold; tests/test_kernel_warmup.py checks that no task
failed and that every kernel defined with :func:`phantomeos_cli.eos.backend.kernel` (except those inlined
into their callers) was compiled, so a kernel module the warm-up does not reach fails that test.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
import traceback
from concurrent.futures import ProcessPoolExecutor
from multiprocessing import get_context
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "sample_dumps"
N = 16  # particles per call: the cost is the compilation, not the call
#: header values for the parameters Phantom's dumps carry (the ones without a default: polyk from RK2, gamma)
HEADER = {"gamma": 5 / 3, "RK2": 1.5e-3, "qfacdisc": 0.25, "polyk2": 0.0, "isink": 1, "cs_min": 0.0}
UNITS = {"udist": 1.496e13, "umass": 1.9891e33, "utime": 5.0227e6}


def sample_dumps() -> list[str]:
    return sorted(p.name for p in SAMPLES.iterdir() if p.is_file() and p.name.rsplit("_", 1)[-1].isdigit())


def tasks() -> list[str]:
    """Every task, the costly ones (iterative and tabulated EOS) first so that two processes end together."""
    from phantomeos_cli.eos.registry import all_models

    models = all_models()
    order = sorted(models, key=lambda i: (not models[i].needs_tables, not models[i].iterative, i))
    return ([f"ieos:{i}" for i in order] + [f"variants:{i}" for i in variant_ieos()]
            + [f"dump:{d}" for d in sample_dumps()])


def write_tables(folder: Path) -> Path:
    """Small synthetic tables of every tabulated family (the writers' defaults) into ``folder``."""
    from phantomeos_cli.testing import helmholtz_tables, lombardi_tables, mesa_tables, shen_tables

    helmholtz_tables.write_helm_table(folder)
    mesa_tables.write_uniform_tables(folder)
    shen_tables.write_shen_table(folder)
    lombardi_tables.write_lombardi_table(folder)
    return folder


def _inputs(model, n: int, tables: Path, rng) -> dict:
    kw: dict = {"tables": tables} if model.needs_tables else {}
    inputs = model.needs | model.optional
    if "u" in inputs:
        kw["u"] = rng.uniform(1e-3, 1e-2, n)
    if "xyz" in inputs:
        kw["xyz"] = rng.normal(size=(n, 3)) * 10
    if "sinks" in inputs:
        kw["sinks"] = [[0.5, 0, 0, 1.0], [-1, 0, 0, 0.5]]
    if "temperature" in inputs:
        kw["temperature"] = rng.uniform(10, 1e4, n)
    return kw


def _warm_ieos(ieos: int, tables: Path) -> None:
    import numpy as np

    import phantomeos_cli as pe
    from phantomeos_cli.api import evaluate, normalise_quantities
    from phantomeos_cli.eos.registry import get_model
    from phantomeos_cli.eos.tables import run_directories

    model = get_model(ieos)
    rng = np.random.default_rng(ieos)
    rho = 10.0 ** rng.uniform(-4, -2, N)
    kw = _inputs(model, N, tables, rng)
    # a parameter without a default that no header key gives: a value inside its allowed range
    params = {s.name: (s.minimum if s.minimum is not None and s.minimum > 0 else 0.5) for s in model.parameters
              if s.default is None and s.header_key not in HEADER}
    with np.errstate(all="ignore"):
        res = pe.compute(ieos, rho, header=HEADER, units=UNITS, params=params, **kw)
    _warm_derived(model, rho, params, kw)
    if not model.from_h:
        return
    qs = normalise_quantities(model, None)
    state = _h_state(rho, kw, qs, np.float32, np.int8)
    if model.needs_tables:
        state.extra["tables"] = tables
    with np.errstate(all="ignore"), run_directories([tables]):
        evaluate(model, state, res.params, qs)


def _warm_variants(ieos: int) -> None:
    """The other argument types an EOS's kernel is called with (tests/test_closed_form_kernels.py,
    test_faults3.py, and users): mu, gamma, X, Z per particle (compute() with arrays), and a closed form's
    from-h path with float64 h and int64 itype, or with per-particle parameters (numba compiles a
    signature per argument type)."""
    import numpy as np

    import phantomeos_cli as pe
    from phantomeos_cli.api import evaluate, normalise_quantities
    from phantomeos_cli.eos.registry import get_model

    model = get_model(ieos)
    rng = np.random.default_rng(ieos)
    rho = 10.0 ** rng.uniform(-4, -2, N)
    kw = _inputs(model, N, Path("."), rng)
    kw.pop("tables", None)
    params = {s.name: (s.minimum if s.minimum is not None and s.minimum > 0 else 0.5) for s in model.parameters
              if s.default is None and s.header_key not in HEADER}
    per = dict(params)
    names = set(model.param_names())
    if "mu" in names:
        per["mu"] = rng.uniform(0.5, 2.5, N)
    if "gamma" in names:
        per["gamma"] = rng.choice([5 / 3, 1.4, 1.0], N)
    if "X" in names and "Z" in names:
        per["X"] = rng.uniform(0.6, 0.75, N)
        per["Z"] = rng.uniform(0.0, 0.03, N)
    variants = []
    with np.errstate(all="ignore"):
        plain = pe.compute(ieos, rho, header=HEADER, units=UNITS, params=params, **kw)
        variants.append((np.float64, np.int64, plain.params))
        if per != params:
            res = pe.compute(ieos, rho, header=HEADER, units=UNITS, params=per, **kw)
            variants.append((np.float32, np.int8, res.params))
    if not model.from_h or model.iterative:
        return
    qs = normalise_quantities(model, None)
    for hdtype, idtype, resolved in variants:
        with np.errstate(all="ignore"):
            evaluate(model, _h_state(rho, kw, qs, hdtype, idtype), resolved, qs)


def _h_state(rho, kw: dict, qs, hdtype, idtype):
    """The state the pipeline hands a from-h model: h (``hdtype``) giving ``rho`` through massoftype 1e-3,
    itype 1 (``idtype``), and the inputs of ``kw`` as separate contiguous columns."""
    import numpy as np

    from phantomeos_cli.eos.registry import EOSState
    from phantomeos_cli.units import Units

    state = EOSState(rho=None, units=Units.from_mapping(UNITS), quantities=frozenset(qs),
                     h=(1.2 * np.cbrt(1e-3 / rho)).astype(hdtype), itype=np.ones(rho.shape[0], dtype=idtype),
                     massoftype=np.array([1e-3]), hfact=1.2)
    if "u" in kw:
        state.u = kw["u"]
    if "xyz" in kw:
        state.x, state.y, state.z = (np.ascontiguousarray(kw["xyz"][:, k]) for k in range(3))
    if "sinks" in kw:
        state.sinks = np.asarray(kw["sinks"], dtype=np.float64)
    if "temperature" in kw:
        state.temperature = kw["temperature"]
    return state


#: the EOS whose other argument types the default tier calls (per-particle mu and gamma, float64 h and
#: int64 itype: tests/test_closed_form_kernels.py for 1 and 2; per-particle mu of 12 in test_faults3.py);
#: the other closed forms' are slow-tier tests, which compile their own (about 7 s of CPU each)
VARIANT_IEOS = (1, 2, 12)


def variant_ieos() -> list[int]:
    """The EOS of :data:`VARIANT_IEOS` that are registered (a variants:N task each)."""
    from phantomeos_cli.eos.registry import all_models

    return [i for i in VARIANT_IEOS if i in all_models()]


def _warm_derived(model, rho, params: dict, kw: dict) -> None:
    """The derived quantities (quantities.QUANTITIES, source 'derived') that compute() gives for this
    EOS, from the table: those a dump's kinematics pre-pass needs (mach, h_over_r, toomre_q) are warmed
    by the sample dumps' task below."""
    import numpy as np

    import phantomeos_cli as pe
    from phantomeos_cli.eos.derived.kinematic_names import KINEMATIC
    from phantomeos_cli.eos.derived.spec import provided
    from phantomeos_cli.errors import MissingInputError, ParameterError

    for q in provided(model):
        if q in KINEMATIC:
            continue  # from a dump only: _warm_kinematics
        try:
            with np.errstate(all="ignore"):
                pe.compute(model.ieos, rho, header=HEADER, units=UNITS, params=params, quantities=[q], **kw)
        except (ParameterError, MissingInputError):
            pass  # needs a dump (velocities, annuli about the centre) or a composition this call lacks


def _warm_dump(name: str, tmp: Path) -> None:
    from phantomeos_cli.pipeline import recompute_to_file

    recompute_to_file(SAMPLES / name, tmp / f"{name}.eos.h5")
    _warm_kinematics()


def _warm_kinematics() -> None:
    """mach, h_over_r, toomre_q's kernels (eos/derived/kinematics.py), with the argument types its
    pre-pass and evaluate() pass: the sample dumps hold no velocities, so no recompute reaches them."""
    import math

    import numpy as np

    from phantomeos_cli.eos.derived import kinematics as k

    rng = np.random.default_rng(3)
    x, y, z, vx, vy, vz, m = (np.ascontiguousarray(rng.normal(size=N)) for _ in range(7))
    acc = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, math.inf, 0.0, 0.0])
    k._moments(x, y, z, vx, vy, vz, m, 0.0, 0.0, 0.0, acc)
    nb = 8
    mass, mr, mv = (np.zeros(nb) for _ in range(3))
    count = np.zeros(nb, dtype=np.int64)
    k._annuli(x, y, vx, vy, m, 0.0, 0.0, 0.0, 0.0, -3.0, 0.5, nb, mass, mr, mv, count)
    ctx = k.Context(centre=(0.0, 0.0, 0.0), centre_label="origin", vcom=(0.0, 0.0, 0.0), disc=True, lnr0=-3.0,
                    dlnr=0.5, omega=np.ones(nb), kappa=np.ones(nb), sigma=np.ones(nb), G=1.0)
    k.evaluate(("mach", "h_over_r", "toomre_q"), ctx, np.stack([x, y, z], axis=1), np.stack([vx, vy, vz], axis=1),
               np.abs(m) + 1.0)


_TABLES: list = []


def _tables(tmp: Path) -> Path:
    """This process's synthetic tables, written the first time a task asks (beside its task folders)."""
    if not _TABLES:
        _TABLES.append(write_tables(Path(tempfile.mkdtemp(prefix="tables-", dir=tmp.parent))))
    return _TABLES[0]


def run_task(task: str, tmp: str) -> tuple[str, float, str | None, dict]:
    """Run one task; (task, seconds, error or None, {kernel: signatures this process holds})."""
    from phantomeos_cli.eos.backend import compiled_kernels

    t0 = time.perf_counter()
    err = None
    try:
        kind, what = task.split(":", 1)
        if kind == "ieos":
            _warm_ieos(int(what), _tables(Path(tmp)))
        elif kind == "variants":
            _warm_variants(int(what))
        else:
            _warm_dump(what, Path(tmp))
    except Exception:  # noqa: BLE001 - reported, and tests/test_kernel_warmup.py fails on it
        err = traceback.format_exc(limit=4)
    held = {f"{d.py_func.__module__}.{d.py_func.__name__}": len(d.signatures) for d in compiled_kernels()}
    return task, time.perf_counter() - t0, err, held


def _init_worker() -> None:
    os.environ.setdefault("PHANTOM_EOS_THREADS", "1")  # compile, do not split the few particles over threads


def warm(jobs: int = 2, only: list[str] | None = None) -> dict:
    """Run the tasks in ``jobs`` processes; the report (see the module docstring)."""
    from phantomeos_cli.eos.backend import compiled_kernels
    from phantomeos_cli.eos.registry import load_all

    todo = only or tasks()
    report: dict = {"tasks": {}, "kernels": {}, "inline": []}
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="phantom-eos-warmup-") as tmp:
        # a folder per task for its outputs
        dirs = [Path(tmp) / f"p{k}" for k in range(len(todo))]
        for d in dirs:
            d.mkdir()
        if jobs <= 1:
            results = [run_task(t, str(d)) for t, d in zip(todo, dirs)]
        else:
            with ProcessPoolExecutor(jobs, mp_context=get_context("spawn"), initializer=_init_worker) as pool:
                results = list(pool.map(run_task, todo, [str(d) for d in dirs]))
    for task, secs, err, held in results:
        report["tasks"][task] = {"seconds": round(secs, 3), "error": err}
        for k, v in held.items():
            report["kernels"][k] = max(report["kernels"].get(k, 0), v)
    load_all()
    report["inline"] = sorted(f"{d.py_func.__module__}.{d.py_func.__name__}" for d in compiled_kernels()
                              if d.targetoptions.get("inline") == "always")
    report["seconds"] = round(time.perf_counter() - t0, 3)
    return report


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--report", type=Path, default=None, help="write the JSON report here")
    ap.add_argument("tasks", nargs="*", help="only these tasks (ieos:N, dump:NAME); default every task")
    a = ap.parse_args(argv)
    sys.path.insert(0, str(ROOT))
    report = warm(a.jobs, a.tasks or None)
    if a.report:
        a.report.write_text(json.dumps(report, indent=1))
    failed = [t for t, r in report["tasks"].items() if r["error"]]
    for t in failed:
        print(f"kernel warm-up: {t} failed:\n{report['tasks'][t]['error']}", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
