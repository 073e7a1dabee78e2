"""Seeded fuzzing of the readers, the pipeline and the writers (issue 11): random byte flips (in the
file's structure: headers, record markers, HDF5 object headers and B-trees; and anywhere),
truncations and appended bytes, over native dumps and HDF5 twins, through ``recompute`` (both output
formats), ``info`` and ``check``.

Every case must end with no traceback, no 'internal error', no temporary file, the input (and its
.in) byte for byte unchanged, and for recompute either one clean error line naming the dump or a
complete output.  Outcomes are counted per class (printed at the end of the run):

* ``error``: a one-line error naming the file;
* ``same``: the output equals the unmutated dump's bit for bit (the change hit bytes no value
  comes from); ``same, warned`` when the run also warned (appended bytes);
* ``flagged``: the output differs and the run said so (a warning or flagged particles);
* ``changed``: the output differs and nothing said so: a flipped byte inside a particle array is
  another valid number; Phantom's format has no checksum, so this cannot be detected (see
  docs/robustness.md).

Size: the default run tries ``--fuzz-cases N`` / $PHANTOM_EOS_FUZZ_CASES mutated dumps (default 64, spread
over the 2 formats x 4 classes); the slow tier (``test_fuzz_long``, marked ``slow``: ``pytest --slow`` or
``pytest -m slow``) ``--fuzz-slow-cases N`` / $PHANTOM_EOS_FUZZ_SLOW_CASES more (default 400) from other
seeds.  Seed ``--fuzz-seed`` / $PHANTOM_EOS_FUZZ_SEED.
"""
from __future__ import annotations

import hashlib
import random
import shutil
from collections import Counter
from pathlib import Path

import h5py
import numpy as np
import pytest
from click.testing import CliRunner
from conftest import fuzz_settings, fuzz_slow_cases
from fault_tools import SAMPLES, SHARED, h5_twin

from phantomeos_cli.cli import cli
from phantomeos_cli.io.read import read_dump

#: (format, class) -> Counter of outcomes, filled as the tests run
OUTCOMES: dict = {}
CLASSES = ("flip-structure", "flip-anywhere", "truncate", "append")
FORMATS = ("native", "hdf5")


def summary_lines() -> list:
    lines = []
    total = Counter()
    for (fmt, cls), c in sorted(OUTCOMES.items()):
        total.update(c)
        lines.append(f"{fmt:6} {cls:15} " + ", ".join(f"{k} {v}" for k, v in sorted(c.items())))
    lines.append("all    " + " " * 16 + ", ".join(f"{k} {v}" for k, v in sorted(total.items())))
    return lines


def _sha(b: bytes) -> str:
    return hashlib.sha256(b).hexdigest()


# ------------------------------------------------------------------ the inputs and their structure
def _native_structure(raw: bytes) -> list:
    """Offsets of the bytes that are structure, not values: every record marker, and the capture
    pattern, file identifier, header tags and values and block headers (records before the first
    particle array's data)."""
    offs = []
    off = 0
    while off + 4 <= len(raw):
        n = abs(int.from_bytes(raw[off:off + 4], "little", signed=True))
        offs += list(range(off, off + 4)) + list(range(off + 4 + n, min(off + 8 + n, len(raw))))
        off += 8 + n
    return sorted(set(offs))


def _header_end(path: Path) -> int:
    from phantomeos_cli.io.native import scan

    lay = scan(path)
    return min(r.offset for b in lay.mpi_blocks for k in b.kinds for r in k.arrays)


def _hdf5_structure(path: Path) -> list:
    """Offsets outside every dataset's raw data: the superblock, object headers, B-trees, heaps."""
    size = path.stat().st_size
    data = []
    with h5py.File(path, "r") as f:
        def visit(name, obj):
            if isinstance(obj, h5py.Dataset):
                if obj.chunks:
                    for i in range(obj.id.get_num_chunks()):
                        ci = obj.id.get_chunk_info(i)
                        data.append((ci.byte_offset, ci.byte_offset + ci.size))
                else:
                    off = obj.id.get_offset()
                    if off is not None:
                        data.append((off, off + obj.id.get_storage_size()))
        f.visititems(visit)
    mask = np.ones(size, bool)
    for a, b in data:
        mask[a:b] = False
    return np.flatnonzero(mask).tolist()


def _inputs(tmp: Path) -> dict:
    """{format: [(path, its .in, structure offsets)]}: copies of the samples and HDF5 twins (the
    real phantom2hdf5 twin too when ../shared is there)."""
    src = tmp / "src"
    src.mkdir()
    out = {"native": [], "hdf5": []}
    for name in ("star_00000", "disc_00000"):
        p = src / name
        shutil.copy(SAMPLES / name, p)
        prefix = name.split("_")[0]
        shutil.copy(SAMPLES / f"{prefix}.in", src / f"{prefix}.in")
        raw = p.read_bytes()
        head = _header_end(p)
        structure = sorted(set(_native_structure(raw)) | set(range(head)))
        out["native"].append((p, src / f"{prefix}.in", structure))
        twin = h5_twin(p, src / f"h5{prefix}_00000.h5", compression="gzip" if prefix == "star" else None)
        shutil.copy(SAMPLES / f"{prefix}.in", src / f"h5{prefix}.in")
        out["hdf5"].append((twin, src / f"h5{prefix}.in", _hdf5_structure(twin)))
    real = SHARED / "disc_ieos3" / "disc_00000.h5"
    if real.is_file():
        shutil.copy(real, src / "real_00000.h5")
        shutil.copy(real.parent / "disc.in", src / "real.in")
        p = src / "real_00000.h5"
        p.chmod(0o644)
        out["hdf5"].append((p, src / "real.in", _hdf5_structure(p)))
    return out


@pytest.fixture(scope="module")
def fuzz_inputs(tmp_path_factory):
    return _inputs(tmp_path_factory.mktemp("fuzz"))


def _mutate(raw: bytes, cls: str, structure: list, rng: random.Random) -> bytes:
    b = bytearray(raw)
    if cls == "flip-structure":
        for _ in range(rng.choice((1, 1, 1, 2, 4))):
            pos = rng.choice(structure)
            b[pos] = rng.choice((0, 0xFF, b[pos] ^ (1 << rng.randrange(8)), rng.randrange(256)))
    elif cls == "flip-anywhere":
        for _ in range(rng.choice((1, 1, 2, 8))):
            pos = rng.randrange(len(b))
            b[pos] = rng.choice((0, 0xFF, b[pos] ^ (1 << rng.randrange(8)), rng.randrange(256)))
    elif cls == "truncate":
        cut = rng.choice((rng.randrange(len(b)), rng.randrange(len(b)), rng.choice(structure)))
        del b[cut:]
    else:
        n = rng.choice((1, 3, 8, 100, 4096, 65536))
        tail = rng.choice((bytes(rng.randrange(256) for _ in range(min(n, 4096))) * (n // 4096 or 1),
                           b"\0" * n, raw[-n:] if n < len(raw) else raw))
        b += tail
    return bytes(b)


def _datasets(path: Path) -> dict:
    with h5py.File(path, "r") as f:
        return {k: f[k][()] for k in f if isinstance(f[k], h5py.Dataset)}  # not the SWIFT groups


def _copy_columns(path: Path) -> dict:
    """The EOS arrays a --format phantom copy added, as the native reader returns them."""
    d = read_dump(path)
    return {t: np.asarray(d.column(t)) for t in ("pressure", "csound", "temperature", "pressure_eos",
                                                  "temperature_eos") if d.has(t)}


def _same(a: dict, b: dict) -> bool:
    return a.keys() == b.keys() and all(np.array_equal(a[k], b[k], equal_nan=True) for k in a)


def _outcome(same: bool, said: bool) -> str:
    if same:
        return "same, warned" if said else "same"
    return "flagged" if said else "changed"


def _invoke(args: list):
    res = CliRunner().invoke(cli, [str(a) for a in args])
    assert res.exception is None or isinstance(res.exception, SystemExit), (args, repr(res.exception))
    assert "Traceback" not in res.output and "internal error" not in res.output, (args, res.output)
    return res


# ------------------------------------------------------------------ the test
def _cases(config, fmt: str, cls: str, long: bool = False) -> tuple[int, int]:
    total, seed = fuzz_settings(config)
    if long:  # the slow tier: more cases, from seeds the default run does not use
        total, seed = fuzz_slow_cases(config), seed + 500
    per = max(1, total // (len(FORMATS) * len(CLASSES)))
    return per, seed * 1000 + FORMATS.index(fmt) * 10 + CLASSES.index(cls)


@pytest.mark.parametrize("cls", CLASSES)
@pytest.mark.parametrize("fmt", FORMATS)
def test_fuzz(fmt, cls, fuzz_inputs, tmp_path, request):
    _fuzz(fmt, cls, fuzz_inputs, tmp_path, *_cases(request.config, fmt, cls))


@pytest.mark.slow
@pytest.mark.parametrize("cls", CLASSES)
@pytest.mark.parametrize("fmt", FORMATS)
def test_fuzz_long(fmt, cls, fuzz_inputs, tmp_path, request):
    """The slow tier: the same checks on more mutated dumps (``--fuzz-slow-cases``)."""
    _fuzz(fmt, cls, fuzz_inputs, tmp_path, *_cases(request.config, fmt, cls, long=True))


def _fuzz(fmt, cls, fuzz_inputs, tmp_path, n: int, seed: int) -> None:
    rng = random.Random(seed)
    counts = OUTCOMES.setdefault((fmt, cls), Counter())
    baselines, baselines_copy = {}, {}
    for i in range(n):
        src, infile, structure = fuzz_inputs[fmt][i % len(fuzz_inputs[fmt])]
        raw = src.read_bytes()
        if src not in baselines:
            out = tmp_path / f"base_{src.name}.eos.h5"
            _invoke(["recompute", src, "--infile", infile, "-o", out, "--force"])
            baselines[src] = _datasets(out)
        work = tmp_path / f"case{i}"
        work.mkdir()
        dump = work / src.name
        mutated = _mutate(raw, cls, structure, rng)
        dump.write_bytes(mutated)
        inf = work / infile.name
        inf.write_bytes(infile.read_bytes())
        before = (_sha(mutated), _sha(inf.read_bytes()))
        phantom = fmt == "native" and rng.random() < 0.3
        out = work / ("o.eos" if phantom else "o.eos.h5")
        args = ["recompute", dump, "--infile", inf, "-o", out] + (["--format", "phantom"] if phantom else [])
        res = _invoke(args)
        if res.exit_code:
            errors = [ln for ln in res.output.splitlines() if ln.startswith("Error:")]
            assert len(errors) == 1 and dump.name in errors[0], (i, res.output)
            assert not out.exists()
            outcome = "error"
        else:
            said = "warning" in res.output
            if phantom:
                got = _copy_columns(out)
                assert got and all(v.shape == (read_dump(dump).n,) for v in got.values())
                if src not in baselines_copy:
                    base = tmp_path / f"base_{src.name}.eos"
                    _invoke(["recompute", src, "--infile", infile, "-o", base, "--format", "phantom", "--force"])
                    baselines_copy[src] = _copy_columns(base)
                outcome = _outcome(_same(got, baselines_copy[src]), said)
            else:
                got = _datasets(out)
                assert got["pressure"].shape == got["index"].shape
                outcome = _outcome(_same(got, baselines[src]), said)
        counts[outcome] += 1
        for cmd in ("info", "check"):
            r = _invoke([cmd, dump, "--infile", inf])
            if cmd == "info" and r.exit_code:
                assert len([ln for ln in r.output.splitlines() if ln.startswith("Error:")]) == 1, r.output
        assert (_sha(dump.read_bytes()), _sha(inf.read_bytes())) == before, f"case {i}: an input was modified"
        assert not [p for p in work.iterdir() if p.name.endswith(".tmp")], f"case {i}: a temporary file is left"
        shutil.rmtree(work)
