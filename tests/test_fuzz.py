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


# ================================================================== text inputs (issue 21)
# Seeded generators (no extra dependency) over the --select grammar, the .in reader, the run-history
# CSV reader and the CLI's options.  Each case must end in a result or one PhantomEOSError line (a
# click usage error on the command line), never another exception; the CLI cases also leave inputs
# unchanged and no temporary file.  Size: $PHANTOM_EOS_FUZZ_TEXT_CASES per target (default 150; the CLI
# target runs a tenth of that, at least 8), seed from --fuzz-seed.

def _text_cases(config, target: str) -> tuple[int, random.Random]:
    import os

    total, seed = fuzz_settings(config)
    n = int(os.environ.get("PHANTOM_EOS_FUZZ_TEXT_CASES", "150"))
    if target == "cli":
        n = max(8, n // 10)
    return n, random.Random(f"{seed}-{target}")


def _one_line_error(exc: Exception) -> None:
    from phantomeos_cli.errors import PhantomEOSError

    assert isinstance(exc, PhantomEOSError), repr(exc)
    msg = str(exc)
    assert "\n" not in msg and len(msg) < 2000, msg[:300]


_SEL_ATOMS = ["x", "y", "z", "h", "u", "R", "r", "m", "rho", "index", "r_sink1", "R_sink1", "r_sink0", "r_sink99",
              "itype", "nosuch", "1", "0", "-1", "2.5", "1e3", "1e-300", "1e400", "10 au", "2rsun", "3 pc", ".5",
              "5.", "2**64", "10**400", "1" * 400, "1_000", "0x10", "1j", "'a'", "True", "None", "_unit(1,'au')",
              "\u0661", "nan", "inf"]
_SEL_OPS = ["+", "-", "*", "/", "**", "%", "<", "<=", ">", ">=", "==", "!=", " and ", " or ", "&", "|", "=", "//",
            "^", ",", ":", " in ", "."]
_SEL_FUNCS = ["abs", "sqrt", "log10", "log", "exp", "min", "max", "open", "eval", "__import__", "_in_range"]


def _random_selection(rng: random.Random, depth: int = 0) -> str:
    k = rng.random()
    if depth > 6 or k < 0.3:
        return rng.choice(_SEL_ATOMS)
    if k < 0.55:
        return f"{_random_selection(rng, depth + 1)} {rng.choice(_SEL_OPS)} {_random_selection(rng, depth + 1)}"
    if k < 0.65:
        return rng.choice(["-", "+", "~", "not ", "--", "not not "]) * rng.choice((1, 1, 2, 50)) + \
            _random_selection(rng, depth + 1)
    if k < 0.8:
        nargs = rng.choice((0, 1, 1, 2, 3, 5))
        return f"{rng.choice(_SEL_FUNCS)}({', '.join(_random_selection(rng, depth + 1) for _ in range(nargs))})"
    if k < 0.88:
        return f"({_random_selection(rng, depth + 1)})"
    if k < 0.93:
        return f"{rng.choice(_SEL_ATOMS)} in {rng.choice(_SEL_ATOMS)}:{rng.choice(_SEL_ATOMS)}"
    if k < 0.97:  # long chains and deep nesting
        n = rng.choice((50, 500, 3000))
        return rng.choice(["(" * n + "x" + ")" * n, " + ".join(["1au"] * n), "2" + "**2" * n, "-" * n + "x"])
    s = list(_random_selection(rng, depth + 1))  # a mangled one
    for _ in range(rng.randrange(1, 4)):
        if s:
            s[rng.randrange(len(s))] = rng.choice("()[]{}:;,.'\"\\\0\n\t=<>!@#$")
    return "".join(s)


_OK_ATOMS = ["x", "y", "z", "h", "u", "R", "r", "m", "rho", "index", "r_sink1", "R_sink1", "itype", "1", "0.5",
             "1e3", "2**64", "10**400", "1e-300", "2 au", "3"]


def _valid_arith(rng: random.Random, depth: int = 0) -> str:
    k = rng.random()
    if depth > 4 or k < 0.4:
        return rng.choice(_OK_ATOMS)
    if k < 0.7:
        return f"{_valid_arith(rng, depth + 1)} {rng.choice(['+', '-', '*', '/', '**', '%'])} {_valid_arith(rng, depth + 1)}"
    if k < 0.8:
        return f"-{_valid_arith(rng, depth + 1)}"
    if k < 0.9:
        f = rng.choice(["abs", "sqrt", "log10", "log", "exp", "min", "max"])
        nargs = 1 if f not in ("min", "max") else rng.choice((2, 3, 4))
        return f"{f}({', '.join(_valid_arith(rng, depth + 1) for _ in range(nargs))})"
    return f"({_valid_arith(rng, depth + 1)})"


def _valid_selection(rng: random.Random) -> str:
    parts = []
    for _ in range(rng.choice((1, 1, 2, 3))):
        if rng.random() < 0.2:
            parts.append(f"{rng.choice(_OK_ATOMS)} in {rng.choice(['0', '-1', '1'])}:{rng.choice(['2', '10', '1e9'])}")
        else:
            ops = rng.sample(["<", "<=", ">", ">=", "==", "!="], rng.choice((1, 1, 2)))
            parts.append(" ".join(x for op in ops for x in (_valid_arith(rng), op)) + " " + _valid_arith(rng))
        if rng.random() < 0.2:
            parts[-1] = "not " + parts[-1]
    return rng.choice([" and ", " or "]).join(parts)


def test_fuzz_selection_grammar(request):
    from phantomeos_cli.errors import PhantomEOSError
    from phantomeos_cli.selection import parse

    n, rng = _text_cases(request.config, "select")
    counts = OUTCOMES.setdefault(("text", "select"), Counter())
    cols = {c: np.linspace(-3.0, 3.0, 16) for c in ("x", "y", "z", "u", "vx")}
    cols["h"] = np.full(16, 0.5, dtype=np.float32)
    cols["itype"] = np.ones(16, dtype=np.int8)
    keep = {k: v.copy() for k, v in cols.items()}
    sinks = np.array([[0.5, 0.0, 0.0, 1.0]])
    for i in range(n):
        expr = _valid_selection(rng) if rng.random() < 0.5 else _random_selection(rng)
        try:
            sel = parse(expr)
        except PhantomEOSError as exc:
            _one_line_error(exc)
            counts["parse error"] += 1
            continue
        except Exception as exc:  # noqa: BLE001 - the point of the test
            raise AssertionError(f"case {i}: parse({expr[:200]!r}) raised {exc!r}") from None
        try:
            sel.check(set(cols), 1, "fuzz", udist=1.496e13)
            m = sel.mask(cols, np.arange(1, 17), sinks=sinks, massoftype=np.array([1e-3]), udist=1.496e13, hfact=1.2)
            assert m.dtype == bool and m.shape == (16,)
            counts["kept " + ("none" if not m.any() else "all" if m.all() else "some")] += 1
        except PhantomEOSError as exc:
            _one_line_error(exc)
            counts["error"] += 1
        except Exception as exc:  # noqa: BLE001
            raise AssertionError(f"case {i}: mask of {expr[:200]!r} raised {exc!r}") from None
        for k in cols:
            np.testing.assert_array_equal(cols[k], keep[k], err_msg=f"case {i}: {expr[:100]!r} wrote into {k}")


def _random_infile(rng: random.Random) -> str:
    lines = []
    for _ in range(rng.randrange(0, 12)):
        key = rng.choice(["mu", "gmw", "X", "Z", "ieos", "gamma", "irecomb", "eos_rtol", "", " ", "mu mu", "MU",
                          "x" * 300, "\u00b5", "logfile"])
        val = rng.choice(["0.6", "-0.6", "0", "1.2d0", "12D-1", "1.5+3", "1_000", "\u0661.\u0662", "0x10", "nan",
                          "Inf", "1e400", "abc", "'quoted'", "\"0.7\"", "T", ".true.", "", "0.7 0.8", "2.", ".5",
                          "1e-16", "1e-3", "5"])
        form = rng.random()
        if form < 0.7:
            lines.append(f"  {key} = {val}   ! a comment")
        elif form < 0.8:
            lines.append(f"# section {val}")
        elif form < 0.9:
            lines.append(f"{key}{val}")  # no '='
        else:
            lines.append(rng.choice(["", "!", "= 1", "\0\0", "a" * rng.choice((10, 100_000)), "k = 'x ! y'"]))
    return "\n".join(lines) + rng.choice(["", "\n", "\r\n"])


def test_fuzz_infile_reader_and_parameters():
    import os

    from phantomeos_cli.eos import get_model
    from phantomeos_cli.errors import PhantomEOSError
    from phantomeos_cli.io.infile import parse_infile_text
    from phantomeos_cli.params import resolve
    n = int(os.environ.get("PHANTOM_EOS_FUZZ_TEXT_CASES", "150"))
    rng = random.Random(f"{os.environ.get('PHANTOM_EOS_FUZZ_SEED', '11')}-infile")
    counts = OUTCOMES.setdefault(("text", "infile"), Counter())
    models = [get_model(i) for i in (2, 12, 20, 25)]
    for i in range(n):
        text = _random_infile(rng)
        try:
            inf = parse_infile_text(text, "fuzz.in")
        except PhantomEOSError as exc:
            _one_line_error(exc)
            counts["read error"] += 1
            continue
        except Exception as exc:  # noqa: BLE001
            raise AssertionError(f"case {i}: parse_infile_text raised {exc!r}") from None
        model = rng.choice(models)
        try:
            p = resolve(model, infile=inf, header={"gamma": 5 / 3, "RK2": 0.0}, infile_name="fuzz.in")
        except PhantomEOSError as exc:
            _one_line_error(exc)
            counts["parameter error"] += 1
            continue
        except Exception as exc:  # noqa: BLE001
            raise AssertionError(f"case {i}: resolve raised {exc!r} for {inf!r}") from None
        for spec in model.parameters:  # every value accepted from the .in is finite and in range
            v = p.values[spec.name]
            if p.sources[spec.name] == ".in" and isinstance(v, float):
                assert np.isfinite(v) and (spec.minimum is None or v >= spec.minimum) and \
                    (spec.maximum is None or v <= spec.maximum), (spec.name, v)
        if "mu" in p.values:
            assert p.values["mu"] > 0
        counts["resolved"] += 1


def test_fuzz_history_csv_reader(tmp_path):
    import os

    from phantomeos_cli.errors import PhantomEOSError
    from phantomeos_cli.history import HISTORY_COLUMNS, read_history, write_history

    n = int(os.environ.get("PHANTOM_EOS_FUZZ_TEXT_CASES", "150"))
    rng = random.Random(f"{os.environ.get('PHANTOM_EOS_FUZZ_SEED', '11')}-history")
    counts = OUTCOMES.setdefault(("text", "history csv"), Counter())
    good = tmp_path / "good.csv"
    write_history(good, [{c: None for c in HISTORY_COLUMNS} | {"dump": f"=d_{i:05d}", "time_code": 0.1 * i,
                                                              "ieos": 2, "n": 10, "T_min": 1.0, "T_median": 2.0}
                         for i in range(4)])
    raw = good.read_bytes()
    for i in range(n):
        b = bytearray(raw)
        k = rng.random()
        if k < 0.3:
            for _ in range(rng.choice((1, 2, 8))):
                b[rng.randrange(len(b))] = rng.randrange(256)
        elif k < 0.5:
            del b[rng.randrange(len(b)):]
        elif k < 0.7:
            pos = rng.randrange(len(b))
            b[pos:pos] = rng.choice([b",", b"\n", b"\"", b"abc", b"\0", b"1e999", b"nan", b",,,,\n", b"\xff\xfe"])
        elif k < 0.85:
            b = bytearray(rng.choice([b"", b"\n", b"dump\n", b"a,b\n1,2\n", bytes(rng.randrange(256)
                                                                              for _ in range(300))]))
        else:
            lines = raw.split(b"\n")
            rng.shuffle(lines)
            b = bytearray(b"\n".join(lines))
        p = tmp_path / f"case{i}.csv"
        p.write_bytes(bytes(b))
        try:
            rows = read_history(p)
            assert rows and all(isinstance(r["n"], int) and isinstance(r["ieos"], int) for r in rows)
            counts["read"] += 1
        except PhantomEOSError as exc:
            _one_line_error(exc)
            assert p.name in str(exc)
            counts["error"] += 1
        except Exception as exc:  # noqa: BLE001
            raise AssertionError(f"case {i}: read_history raised {exc!r} on {bytes(b)[:200]!r}") from None
        p.unlink()


_CLI_VALUES = {
    "--select": lambda r: _random_selection(r),
    "--box": lambda r: ",".join(r.choice(["0", "-1", "1e300", "-1e999", "10au", "x", "", "nan", "5"])
                                for _ in range(r.choice((2, 4, 4, 6, 7)))),
    "--set": lambda r: r.choice(["mu", "gamma", "X", "bogus", "ieos", "", "polyk"]) + r.choice(["=", "", "=="]) +
    r.choice(["0.6", "-1", "nan", "1_0", "abc", "99", "2", ""]),
    "--chunk": lambda r: r.choice(["1", "0", "-5", "1e3", "abc", "7", str(2 ** 70)]),
    "--threads": lambda r: r.choice(["1", "0", "2", "x", "99999"]),
    "--tmin": lambda r: r.choice(["1", "nan", "inf", "-1", "abc"]),
    "--tmax": lambda r: r.choice(["1e9", "nan", "-inf", "0"]),
    "--jump-factor": lambda r: r.choice(["2", "1", "0.5", "nan", "inf"]),
    "--centre": lambda r: r.choice(["0,0,0", "sink1", "com", "1e308,0,0", "a,b,c", "sink0", "nan,0,0"]),
    "--kind": lambda r: r.choice(["profile", "hist", "phase", "map", "history", "pie"]),
    "-j": lambda r: r.choice(["1", "0", "3"]),
}
_CLI_COMMANDS = {"recompute": ["--select", "--box", "--set", "--chunk", "--threads", "-j"],
                 "info": ["--set"],
                 "check": ["--select", "--box", "--set", "--tmin", "--tmax", "--jump-factor"],
                 "plot": ["--select", "--box", "--set", "--centre", "--kind"]}


def test_fuzz_cli_options(tmp_path, request):
    n, rng = _text_cases(request.config, "cli")
    counts = OUTCOMES.setdefault(("text", "cli options"), Counter())
    src = tmp_path / "src"
    src.mkdir()
    for name in ("disc_00000", "disc.in"):
        shutil.copy(SAMPLES / name, src / name)
    before = {p.name: _sha(p.read_bytes()) for p in src.iterdir()}
    for i in range(n):
        cmd = rng.choice(list(_CLI_COMMANDS))
        args = [cmd, str(src / "disc_00000")]
        for opt in rng.sample(_CLI_COMMANDS[cmd], rng.randrange(1, len(_CLI_COMMANDS[cmd]) + 1)):
            args += [opt, _CLI_VALUES[opt](rng)]
        work = tmp_path / f"case{i}"
        work.mkdir()
        if cmd in ("recompute", "plot"):
            args += ["-o", str(work / ("o.png" if cmd == "plot" else "o.eos.h5"))]
        if cmd == "plot":
            args += ["--size", "200x160", "--dpi", "40"]
        res = _invoke(args)
        assert res.exit_code in (0, 1, 2, 3), (args, res.exit_code, res.output[-500:])
        if res.exit_code == 2:
            assert len([ln for ln in res.output.splitlines() if ln.startswith("Error:")]) == 1, (args, res.output)
        counts[f"{cmd} exit {res.exit_code}"] += 1
        assert {p.name: _sha(p.read_bytes()) for p in src.iterdir()} == before, f"case {i}: an input changed"
        assert not [p for d in (work, src) for p in d.iterdir() if p.name.endswith(".tmp")], f"case {i}: .tmp left"
        shutil.rmtree(work)
