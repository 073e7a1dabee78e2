"""Helpers of the fault and fuzz tests (tests/test_faults.py, tests/test_fuzz.py): real processes of
the installed entry point, input hashes, HDF5 twins, and a tmpfs of a given size (root only)."""
from __future__ import annotations

import contextlib
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "sample_dumps"
SHARED = ROOT.parent / "shared" / "dumps"
#: the console script as a user runs it, in a fresh interpreter (exit codes, signals, segfaults are real)
EXE = [sys.executable, "-c", "import sys; from phantomeos_cli.cli import main; sys.exit(main())"]


def patched_exe(code: str) -> list:
    """EXE with ``code`` run first in the child (to simulate a fault inside the real process)."""
    return [sys.executable, "-c", f"import sys\n{code}\nfrom phantomeos_cli.cli import main\nsys.exit(main())"]


def run(args, *, exe=None, timeout=120, **kw) -> subprocess.CompletedProcess:
    return subprocess.run((exe or EXE) + [str(a) for a in args], capture_output=True, text=True, timeout=timeout,
                          **kw)


def sha(path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def assert_clean_failure(proc, *names, code=1):
    """Exit ``code``, exactly one line on stderr starting 'Error:' and naming each of ``names``, no traceback."""
    assert proc.returncode == code, (proc.returncode, proc.stdout, proc.stderr)
    assert "Traceback" not in proc.stderr + proc.stdout, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("Error: "), proc.stderr
    for n in names:
        assert str(n) in lines[0], (n, lines[0])
    return lines[0]


def copy_samples(dst: Path, *names) -> Path:
    dst.mkdir(parents=True, exist_ok=True)
    for n in names:
        shutil.copy(SAMPLES / n, dst / n)
        os.chmod(dst / n, 0o644)
    return dst


def h5_twin(native: Path, target: Path, *, compression=None) -> Path:
    """An HDF5 twin of a native dump in phantom2hdf5's current layout (optionally gzip-compressed h)."""
    import h5py

    from phantomeos_cli.io.read import read_dump

    d = read_dump(native)
    hdr = {k: v for k, v in d.header.items() if k in ("ieos", "gamma", "RK2", "time", "qfacdisc", "cs_min")}
    with h5py.File(target, "w") as f:
        g = f.create_group("header")
        n = d.n
        g["nparttot"] = np.int32(n)
        g["nparttot_i8"] = np.int64(n)
        g["ntypes"] = np.int32(8)
        g["npartoftype"] = np.array([n] + [0] * 7, dtype=np.int32)
        g["npartoftype_i8"] = np.array([n] + [0] * 7, dtype=np.int64)
        g["massoftype"] = d.massoftype()
        g["hfact"] = float(d.header["hfact"])
        for k in ("udist", "umass", "utime"):
            g[k] = float(d.header[k])
        for k, v in hdr.items():
            g[k] = v
        p = f.create_group("particles")
        p["xyz"] = np.column_stack([d.column(c) for c in "xyz"])
        p.create_dataset("h", data=np.asarray(d.column("h"), dtype=np.float32), compression=compression,
                         chunks=(max(1, d.n // 4),) if compression else None)
        if d.has("u"):
            p["u"] = d.column("u")
        f.create_group("sinks")
    return Path(target)


def shared_or_skip(rel: str) -> Path:
    p = SHARED / rel
    if not p.is_file():
        from phantom_reference import needs_shared

        pytest.skip(needs_shared(f"../shared/dumps/{rel}"))
    return p


@contextlib.contextmanager
def tmpfs(size: str):
    """A tmpfs of ``size`` (e.g. '200k') mounted on a fresh folder; skips unless root may mount."""
    if os.geteuid() != 0 or not shutil.which("mount"):
        pytest.skip("needs root to mount a tmpfs")
    where = Path(tempfile.mkdtemp(prefix="phantom-eos-tmpfs-"))
    r = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(where)], capture_output=True)
    if r.returncode != 0:
        where.rmdir()
        pytest.skip(f"cannot mount a tmpfs here ({r.stderr.decode().strip()})")
    try:
        yield where
    finally:
        subprocess.run(["umount", "-l", str(where)], capture_output=True)
        try:
            where.rmdir()
        except OSError:
            pass


def fill(folder: Path) -> None:
    """Fill the file system of ``folder`` to 100%."""
    fd = os.open(folder / "filler", os.O_WRONLY | os.O_CREAT, 0o644)
    try:
        while os.write(fd, b"\0" * 4096) > 0:
            pass
    except OSError:
        pass
    finally:
        os.close(fd)
