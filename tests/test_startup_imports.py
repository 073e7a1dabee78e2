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
    main(["recompute", sys.argv[1], "-o", sys.argv[2], "--quiet", "-j", "1"])
except SystemExit as e:
    assert not e.code, e.code
print(json.dumps(sorted(m.split(".")[0] for m in sys.modules)))
"""


def test_recompute_imports_no_optional_heavy_package(tmp_path):
    for dump in ("star_00000", "disc_00000"):
        res = subprocess.run([sys.executable, "-c", CHILD, str(SAMPLES / dump), str(tmp_path / f"{dump}.eos.h5")],
                             capture_output=True, text=True, timeout=300)
        assert res.returncode == 0, res.stderr[-2000:]
        mods = set(json.loads(res.stdout.strip().splitlines()[-1]))
        assert "numba" in mods and "h5py" in mods  # the test sees what was imported
        assert not mods & {"unyt", "sympy", "matplotlib", "dask", "distributed", "astropy"}, \
            sorted(mods & {"unyt", "sympy", "matplotlib", "dask", "distributed", "astropy"})
        assert (tmp_path / f"{dump}.eos.h5").is_file()
