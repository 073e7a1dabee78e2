"""What a recompute imports: a fresh `phantom-eos recompute` of a small dump pays the interpreter, numba
and the kernels it calls, not the optional heavy packages (unyt with sympy cost ~1 s per process when the
history row's time unit was converted with unyt; matplotlib, dask and sarracen are for other commands)."""
import json
import subprocess
import sys
from pathlib import Path

SAMPLES = Path(__file__).resolve().parents[1] / "sample_dumps"

CHILD = r"""
import json, sys
from phantomeos_cli.cli import main
try:
    main(["recompute", sys.argv[1], "-o", sys.argv[2], "--quiet", "-j", "1", *sys.argv[3:]])
except SystemExit as e:
    assert not e.code, e.code
print(json.dumps(sorted(sys.modules)))
"""
#: never needed by a recompute of a native dump (plots, DataFrames, clusters, unit arrays)
HEAVY = {"unyt", "sympy", "matplotlib", "dask", "distributed", "astropy", "sarracen", "pandas"}


def child_modules(tmp_path, dump, out, *args):
    res = subprocess.run([sys.executable, "-c", CHILD, str(SAMPLES / dump), str(tmp_path / out), *args],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]
    assert (tmp_path / out).is_file()
    return set(json.loads(res.stdout.strip().splitlines()[-1]))


def family(module: str) -> str:
    return ".".join(module.split(".")[:3])


def test_recompute_imports_no_optional_heavy_package(tmp_path):
    for dump in ("star_00000", "disc_00000"):
        mods = {m.split(".")[0] for m in child_modules(tmp_path, dump, f"{dump}.eos.h5")}
        assert "numba" in mods and "h5py" in mods  # the test sees what was imported
        assert not mods & HEAVY, sorted(mods & HEAVY)


def _families_of_derived() -> set:
    """The families the derived-quantity modules import themselves (eos.derived.exact20 uses ieos 20's
    ionisation), which a recompute imports with them whatever the dump's ieos."""
    code = ("import sys, json, importlib, pkgutil, phantomeos_cli.eos.derived as d\n"
            "for m in pkgutil.iter_modules(d.__path__): importlib.import_module(d.__name__ + '.' + m.name)\n"
            "print(json.dumps(sorted(m for m in sys.modules if m.startswith('phantomeos_cli.eos.'))))")
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, check=True)
    from phantomeos_cli.eos.registry import NOT_FAMILIES

    return {family(m) for m in json.loads(res.stdout.strip().splitlines()[-1]) if m.split(".")[2] not in NOT_FAMILIES}


DERIVED_FAMILIES: set = set()


def test_recompute_loads_only_the_dumps_eos_family(tmp_path):
    """A recompute imports the family module of the dump's ieos and no other family (their modules
    define every other kernel); the registry still knows every ieos when asked (list-eos, errors)."""
    from phantomeos_cli.eos.registry import NOT_FAMILIES, all_models, get_model
    from phantomeos_cli.io.read import read_dump

    families = {family(m.func.__module__) for m in all_models().values()}
    assert len(families) > 10
    DERIVED_FAMILIES.update(_families_of_derived())
    assert DERIVED_FAMILIES, "the derived modules import ieos 20's family: the test below would see it"
    for dump in ("star_00000", "disc_00000"):
        ieos = int(read_dump(SAMPLES / dump).header["ieos"])
        own = family(get_model(ieos).func.__module__)
        mods = child_modules(tmp_path, dump, f"{dump}.eos.h5")
        loaded = {family(m) for m in mods if m.startswith("phantomeos_cli.eos.")
                  and m.split(".")[2] not in NOT_FAMILIES}
        assert loaded == {own}, (dump, sorted(loaded))
        # P, cs and T only: no derived quantity's module (their kernels) is imported, only the names
        derived = {m for m in mods if m.startswith("phantomeos_cli.eos.derived.")}
        assert derived <= {"phantomeos_cli.eos.derived.spec", "phantomeos_cli.eos.derived.kinematic_names"}, \
            (dump, sorted(derived))


def test_set_of_shared_parameters_loads_only_the_dumps_family(tmp_path):
    """--set ieos=12 and --set of a parameter the families share (mu) are checked without importing every
    family: the recompute imports ieos 12's family (and the derived modules' own) and no other; a family's
    own parameter (gamma0pwp, ieos 9's) is still checked against every family, which loads them all."""
    from phantomeos_cli.eos.registry import NOT_FAMILIES, get_model

    own = family(get_model(12).func.__module__)
    derived = DERIVED_FAMILIES or _families_of_derived()
    for args in (("--set", "ieos=12"), ("--set", "ieos=12", "--set", "mu=0.6", "--set", "X=0.7")):
        mods = child_modules(tmp_path, "star_00000", "s12.eos.h5", *args, "--force")
        loaded = {family(m) for m in mods if m.startswith("phantomeos_cli.eos.")
                  and m.split(".")[2] not in NOT_FAMILIES}
        assert own in loaded and loaded <= {own} | derived, (args, sorted(loaded))
    mods = child_modules(tmp_path, "star_00000", "s12.eos.h5", "--set", "ieos=12", "--set", "gamma0pwp=1.6",
                         "--force")
    assert family(get_model(9).func.__module__) in {family(m) for m in mods}  # the full check ran


def test_shared_parameter_names_are_every_familys_names_for_them():
    """The shortcut accepts only names the full check accepts: each shared spec is a parameter of some
    registered model, under every name it has, and an unknown name is still refused (exit 2, one line)."""
    from phantomeos_cli.eos.registry import all_models, shared_parameter_names
    from phantomeos_cli.eos.shared_params import SHARED
    from phantomeos_cli.params import known_parameters

    all_models()
    known = known_parameters()
    assert shared_parameter_names() <= set(known)
    for spec in SHARED:
        assert any(spec in m.parameters for m in all_models().values()), spec.name
    res = subprocess.run([sys.executable, "-m", "phantomeos_cli", "recompute", str(SAMPLES / "star_00000"),
                          "--set", "mu=1", "--set", "muu=2"], capture_output=True, text=True, timeout=300)
    assert res.returncode == 2 and "no EOS has a parameter 'muu'" in res.stderr, res.stderr
    assert len(res.stderr.strip().splitlines()) == 1, res.stderr


def test_native_copy_imports_no_h5py(tmp_path):
    """--format phantom writes a native copy: h5py (and every heavy optional package) stays unimported."""
    mods = {m.split(".")[0] for m in child_modules(tmp_path, "star_00000", "star_00000.eos", "--format", "phantom")}
    assert "numba" in mods and "phantomeos_cli" in mods
    assert not mods & (HEAVY | {"h5py"}), sorted(mods & (HEAVY | {"h5py"}))


def test_unknown_parameter_still_named_with_one_family_loaded():
    """Loading one family does not narrow what --set accepts: a parameter of another ieos is ignored (listed),
    a name no EOS knows is refused with a suggestion, in a fresh process (only ieos 2 imported before)."""
    code = r"""
import numpy as np
from phantomeos_cli import compute
from phantomeos_cli.errors import ParameterError
r = compute(2, np.ones(3), u=np.ones(3), params={"gamma": 5 / 3, "qfacdisc": 0.25})
assert r.params.ignored == ["qfacdisc"], r.params.ignored
try:
    compute(2, np.ones(3), u=np.ones(3), params={"gamma": 5 / 3, "qfacdsic": 0.25})
except ParameterError as e:
    assert "qfacdisc" in str(e), e
else:
    raise SystemExit("not refused")
"""
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]


#: what numba's context refresh imports (every lowering registry; scipy's BLAS for numba's np.dot check):
#: a process that only loads cached kernels needs none of it (eos/backend.py's _CacheLoad)
REFRESH_ONLY = {"scipy.linalg", "numba.np.arraymath", "numba.np.linalg", "numba.typed.typeddict"}
#: imported by nothing a cached recompute runs: numba's array module (imported when a loaded kernel's code
#: allocates or views an array), scipy and PyYAML (numba's import looks at them; eos/backend._import_numba)
NOT_ON_LOAD = {"numba.np.arrayobj", "scipy", "yaml"}


def test_recompute_from_the_cache_skips_numbas_registries(tmp_path):
    """A recompute whose kernels are in numba's cache (the first child compiles them if they are not)
    loads them without numba's context refresh: no scipy.linalg, no numba.np.arraymath; and the values
    are those of the compiling process, bit for bit."""
    import h5py
    import numpy as np

    for dump in ("star_00000", "disc_00000"):
        child_modules(tmp_path, dump, f"{dump}.warm.h5")  # compiles whatever is not cached yet
        mods = child_modules(tmp_path, dump, f"{dump}.loaded.h5")
        assert "numba.core.dispatcher" in mods  # the test sees numba's modules
        assert not mods & REFRESH_ONLY, (dump, sorted(mods & REFRESH_ONLY))
        assert not mods & NOT_ON_LOAD, (dump, sorted(mods & NOT_ON_LOAD))
        with h5py.File(tmp_path / f"{dump}.warm.h5") as a, h5py.File(tmp_path / f"{dump}.loaded.h5") as b:
            for q in ("pressure", "sound_speed", "temperature"):
                if q in a:
                    np.testing.assert_array_equal(a[q][()], b[q][()])


def test_compiling_after_a_cached_load_still_refreshes(tmp_path):
    """After kernels were loaded from the cache without the refresh, a function compiled in the same
    process gets numba's registries from its compiler (np.dot needs numba.np.linalg and scipy's BLAS)."""
    code = r"""
import sys
import numba, numpy as np
from phantomeos_cli.cli import main
try:
    main(["recompute", sys.argv[1], "-o", sys.argv[2], "--quiet", "-j", "1"])
except SystemExit as e:
    assert not e.code, e.code
assert "numba.np.linalg" not in sys.modules
f = numba.njit(lambda a, b: np.dot(a, b) + a.sum())
a = np.arange(4.0)
assert f(a, a) == 14.0 + 6.0, f(a, a)
print("ok")
"""
    child_modules(tmp_path, "star_00000", "warm.h5")
    res = subprocess.run([sys.executable, "-c", code, str(SAMPLES / "star_00000"), str(tmp_path / "o.h5")],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0 and res.stdout.strip().endswith("ok"), res.stderr[-2000:]


def test_the_program_freezes_the_collector_before_its_shutdown_a_caller_keeps_it(tmp_path):
    """main() as the program (argv None) ends with gc.freeze() (its shutdown skips the collections), its
    output written; main([...]) called by a program leaves that program's collector alone."""
    code = r"""
import gc, sys
from phantomeos_cli.cli import main
argv = ["recompute", sys.argv[1], "-o", sys.argv[2], "--quiet", "-j", "1", "--no-history"]
try:
    main(argv)
except SystemExit as e:
    assert not e.code, e.code
print(gc.get_freeze_count())
sys.argv = ["phantom-eos", *argv, "--force"]
try:
    main()
except SystemExit as e:
    assert not e.code, e.code
print(gc.get_freeze_count())
"""
    res = subprocess.run([sys.executable, "-c", code, str(SAMPLES / "star_00000"), str(tmp_path / "o.h5")],
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]
    called, program = map(int, res.stdout.split()[-2:])
    assert called == 0 and program > 0
    assert (tmp_path / "o.h5").is_file()


def test_numbas_import_skips_scipy_and_yaml_and_both_still_import_afterwards(tmp_path):
    """The package imports numba without scipy and PyYAML (numba only looks at them); a later
    ``import scipy.linalg`` and ``import yaml`` work; with a ``.numba_config.yaml`` in the current folder numba
    reads it (PyYAML is not blocked then), as it would without us."""
    code = r"""
import sys
from phantomeos_cli.eos import backend  # where the package imports numba
assert "numba" in sys.modules
print(int("scipy" in sys.modules), int("yaml" in sys.modules))
import numba.core.config as c
print(int(c.OPT))
import scipy.linalg, yaml
print("ok", scipy.linalg.__name__, yaml.__name__)
"""
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert res.returncode == 0, res.stderr[-2000:]
    first, opt, ok = res.stdout.strip().splitlines()[-3:]
    assert first == "0 0" and ok.startswith("ok")
    (tmp_path / ".numba_config.yaml").write_text("opt: '1'\n")  # a string: numba parses NUMBA_OPT from text
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert res.returncode == 0, res.stderr[-2000:]
    first, opt2, ok = res.stdout.strip().splitlines()[-3:]
    assert first.split()[1] == "1" and opt2 == "1" and opt != "1", (first, opt, opt2)


#: a child's recompute of argv[1] into argv[2], as the program (argv[3] "program": main() with argv None) or
#: called by another program (main([...]))
RUN_AS = r"""
from phantomeos_cli.cli import main
argv = ["recompute", sys.argv[1], "-o", sys.argv[2], "--quiet", "-j", "1", "--no-history"]
if sys.argv[3] == "program":
    sys.argv = ["phantom-eos", *argv]
    argv = None
try:
    main(argv)
except SystemExit as e:
    assert not e.code, e.code
"""

EXTENSIONS = r"""
import sys
import importlib.metadata as md
calls = []
real = md.entry_points
def spy(*a, **k):
    calls.append(1)
    return real(*a, **k)
md.entry_points = spy
""" + RUN_AS + r"""print(len(calls))
"""


def test_the_program_does_not_look_for_numba_extensions_a_caller_does(tmp_path):
    """The phantom-eos process (main() with argv None) skips numba's scan of installed packages for numba
    extensions; main([...]) called from another program leaves numba's behaviour alone (it scans once)."""
    child_modules(tmp_path, "star_00000", "warm.h5")
    counts = {}
    for how in ("program", "called"):
        res = subprocess.run([sys.executable, "-c", EXTENSIONS, str(SAMPLES / "star_00000"),
                              str(tmp_path / f"{how}.h5"), how], capture_output=True, text=True, timeout=300)
        assert res.returncode == 0, res.stderr[-2000:]
        assert (tmp_path / f"{how}.h5").is_file()
        counts[how] = int(res.stdout.split()[-1])
    assert counts == {"program": 0, "called": 1}, counts


#: kernels that still allocate arrays inside themselves (so loading them from the cache imports numba's array
#: module): the tabulated lookups of ieos 10 and 16, whose start-up reads their tables anyway
ALLOCATING_KERNELS = {("eos/mesa/kernels.py", "lookup_kernel"), ("eos/mesa/kernels.py", "lookup_column_kernel"),
                      ("eos/shen/kernels.py", "_kernel")}


def test_kernels_get_their_scratch_from_the_caller():
    """No compiled kernel makes or views an array inside itself (np.empty, .view, ...) but the listed ones:
    such a kernel, loaded from numba's cache, imports numba.np.arrayobj (with numpy.ma and numba's string
    support) in every process that uses it; block scratch is made by the Python caller instead."""
    import ast

    alloc = {"empty", "zeros", "ones", "full", "array", "arange", "empty_like", "zeros_like", "full_like",
             "concatenate", "linspace"}
    methods = {"copy", "view", "astype", "reshape", "ravel"}
    root = Path(__file__).resolve().parents[1] / "phantomeos_cli"
    found, kernels = set(), 0
    for f in sorted(root.rglob("*.py")):
        for node in ast.walk(ast.parse(f.read_text())):
            if not isinstance(node, ast.FunctionDef) or not any(ast.unparse(d).startswith("kernel")
                                                                   for d in node.decorator_list):
                continue
            kernels += 1
            for sub in ast.walk(node):
                if isinstance(sub, ast.Call) and isinstance(sub.func, ast.Attribute) and (
                        (isinstance(sub.func.value, ast.Name) and sub.func.value.id == "np" and sub.func.attr in alloc)
                        or sub.func.attr in methods):
                    found.add((f.relative_to(root).as_posix(), node.name))
    assert kernels > 50  # the scan sees the kernels
    assert found == ALLOCATING_KERNELS, sorted(found ^ ALLOCATING_KERNELS)


def test_the_programs_numba_import_defers_importlib_metadata_and_numba_experimental_a_callers_does_not(tmp_path):
    """In the program's own process (main() with argv None) numba is imported with importlib.metadata and
    numba.experimental lazy (eos/backend._LazyFinder): after a recompute their code has not run (no email
    package, no jitclass); at their first use they load, and a compilation (which installs jitclass's
    registries) works.  A library user's process (main([...]), or importing the package) gets both as numba
    imports them."""
    code = r"""
import sys
""" + RUN_AS + r"""import numba
print(int("email" in sys.modules), int("numba.experimental.jitclass" in sys.modules),
      int("importlib.metadata" in sys.modules))
f = numba.njit(lambda x: 2.0 * x + 1.0)  # a compilation: numba's context refresh
assert f(3.0) == 7.0
print(int("numba.experimental.jitclass" in sys.modules))
import importlib.metadata as md
from numba.experimental import jitclass
import numpy
assert md.version("numpy") == numpy.__version__, md.version("numpy")
print("ok", jitclass.__name__, int("email" in sys.modules))
"""
    child_modules(tmp_path, "star_00000", "warm.h5")  # compiles whatever is not cached yet
    seen = {}
    for how in ("program", "called"):
        res = subprocess.run([sys.executable, "-c", code, str(SAMPLES / "star_00000"), str(tmp_path / f"{how}.h5"),
                              how], capture_output=True, text=True, timeout=300, cwd=tmp_path)
        assert res.returncode == 0, res.stderr[-2000:]
        assert (tmp_path / f"{how}.h5").is_file()
        seen[how] = res.stdout.strip().splitlines()[-3:]
    assert seen["program"] == ["0 0 1", "1", "ok jitclass 1"], seen  # in sys.modules, run only when used
    assert seen["called"] == ["1 1 1", "1", "ok jitclass 1"], seen  # as numba imports them


GC_AT_NUMBA_IMPORT = r"""
import gc, sys
from phantomeos_cli import own_process
if sys.argv[1] == "program":
    own_process.claim()
if sys.argv[2] == "off":
    gc.disable()
seen = []
gc.callbacks.append(lambda phase, info: seen.append(phase) if phase == "start" and "numba" in sys.modules
                    and "numba.core.dispatcher" not in sys.modules else None)
before = gc.get_freeze_count()
from phantomeos_cli.eos import backend  # where the package imports numba
print(int(gc.isenabled()), int(before), int(gc.get_freeze_count() > before), len(seen))
"""


def test_the_programs_numba_import_runs_no_collection_and_freezes_what_it_built_a_callers_does_not():
    """In the program's own process numba is imported with the garbage collector off, and what exists after
    the import is frozen (gc.freeze), the collector then on again; a library user's process gets no freeze
    (it would keep the caller's own garbage cycles) and collections as usual; a collector the caller turned
    off stays off, and nothing is frozen then."""
    out = {}
    for how in ("program", "called"):
        for state in ("on", "off"):
            res = subprocess.run([sys.executable, "-c", GC_AT_NUMBA_IMPORT, how, state], capture_output=True,
                                 text=True, timeout=300)
            assert res.returncode == 0, res.stderr[-2000:]
            out[how, state] = tuple(map(int, res.stdout.split()[-4:]))
    enabled, before, frozen, collections = out["program", "on"]
    assert (enabled, before, frozen, collections) == (1, 0, 1, 0), out
    enabled, before, frozen, collections = out["called", "on"]
    assert (enabled, frozen) == (1, 0) and collections > 0, out  # the caller's import collects (the test sees it)
    assert out["program", "off"][:3] == (0, 0, 0) and out["called", "off"][:3] == (0, 0, 0), out
