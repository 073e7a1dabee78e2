"""numba's runtime started from its object code kept in the kernel cache folder (phantomeos_cli/eos/nrt_cache.py):
the first process compiles and saves it, later ones load it; a damaged file is compiled again; kernels that
allocate, and functions compiled afterwards, run on the loaded runtime."""
import subprocess
import sys
from pathlib import Path

SAMPLES = Path(__file__).resolve().parents[1] / "sample_dumps"

START = r"""
import sys
import numpy as np
import numba
from numba.core.registry import cpu_target
from numba.core.runtime import rtsys
from phantomeos_cli.eos.nrt_cache import start_runtime
calls = []
real = rtsys.initialize
rtsys.initialize = lambda ctx: (rtsys._init or calls.append(1), real(ctx))  # a start, not a no-op call
how = start_runtime(cpu_target.target_context, sys.argv[1])
again = start_runtime(cpu_target.target_context, sys.argv[1])
if sys.argv[2:] == ["alloc"]:  # functions that allocate inside numba (NRT's allocator, reference counts)
    f = numba.njit(lambda n: np.arange(n) * 2.0 + np.ones(n))
    a = f(5)
    assert a.tolist() == [1.0, 3.0, 5.0, 7.0, 9.0], a
    g = numba.njit(lambda x: [v * v for v in x])
    assert g(np.arange(3.0)) == [0.0, 1.0, 4.0]
    del a
print(how, again, len(calls))
"""


def _start(folder, *extra):
    res = subprocess.run([sys.executable, "-c", START, str(folder), *extra], capture_output=True, text=True,
                         timeout=300)
    assert res.returncode == 0, res.stderr[-2000:]
    return res.stdout.split()[-3:]


def test_first_process_compiles_and_saves_later_ones_load(tmp_path):
    folder = tmp_path / "cache"
    assert _start(folder) == ["compiled", "started", "0"]  # numba's rtsys.initialize is not called
    files = sorted(p.name for p in folder.iterdir())
    assert len(files) == 1 and files[0].startswith("nrt-") and files[0].endswith(".nbo"), files  # no temporary
    assert _start(folder, "alloc") == ["loaded", "started", "0"]


def test_a_damaged_file_is_compiled_again_and_replaced(tmp_path):
    folder = tmp_path / "cache"
    _start(folder)
    (path,) = folder.iterdir()
    good = path.read_bytes()
    path.write_bytes(good[: len(good) // 3])  # cut short
    assert _start(folder) == ["compiled", "started", "0"]
    assert path.read_bytes() == good
    path.write_bytes(b"\x80\x05garbage")
    assert _start(folder) == ["compiled", "started", "0"]


def test_no_folder_or_a_file_in_its_place_still_starts(tmp_path):
    blocker = tmp_path / "not_a_folder"
    blocker.write_text("x")
    assert _start(blocker) == ["compiled", "started", "0"]  # nothing could be saved: still started
    assert blocker.read_text() == "x"


RECOMPUTE = r"""
import sys
from numba.core.runtime import rtsys
calls = []
real = rtsys.initialize
rtsys.initialize = lambda ctx: (rtsys._init or calls.append(1), real(ctx))  # a start, not a no-op call
from phantomeos_cli.cli import main
sys.argv = ["phantom-eos", "recompute", sys.argv[1], "-o", sys.argv[2], "--quiet", "-j", "1", "--no-history",
            *sys.argv[3:]]
try:
    main()
except SystemExit as e:
    assert not e.code, e.code
print(len(calls))
"""


def test_a_recompute_from_the_cache_does_not_compile_the_runtime(tmp_path):
    """Two recomputes (the first may compile the kernels and the runtime's file): the second starts numba's
    runtime from the file, and writes the same values as the first, bit for bit (ieos 20, whose kernels
    allocate inside numba)."""
    import h5py
    import numpy as np

    for dump, extra in (("star_00000", ["--set", "ieos=20"]),):
        outs = []
        for k in range(2):
            out = tmp_path / f"{dump}{''.join(extra)}.{k}.h5"
            res = subprocess.run([sys.executable, "-c", RECOMPUTE, str(SAMPLES / dump), str(out), *extra],
                                 capture_output=True, text=True, timeout=600)
            assert res.returncode == 0, res.stderr[-2000:]
            outs.append((out, int(res.stdout.split()[-1])))
        assert outs[1][1] == 0, (dump, extra)
        with h5py.File(outs[0][0]) as a, h5py.File(outs[1][0]) as b:
            for q in ("pressure", "sound_speed", "temperature"):
                np.testing.assert_array_equal(a[q][()], b[q][()])
