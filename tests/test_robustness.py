"""Bad input gets a one-line error naming the file, the problem and the fix, a non-zero exit and no
traceback; inputs are never modified; empty inputs work.

Each test stands for a class of bug found by fuzzing copies of sample_dumps/ (truncations at every
record boundary, corrupted record markers and header counts, odd headers and identifiers, broken
HDF5 twins, bad .in files, CLI options, API arguments).  The native files here are written by a
small independent writer of Phantom's record layout (:func:`write_native`), not by the code under
test.
"""
from __future__ import annotations

import hashlib
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from phantomeos_cli.cli import cli
from phantomeos_cli.eos.registry import unsupported_ieos

SAMPLES = Path(__file__).resolve().parents[1] / "sample_dumps"


# -- helpers -------------------------------------------------------------------------------------
def _sha(path) -> str:
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def run_cli(args, inputs=(), ok=False):
    """Invoke the CLI; assert no traceback and unchanged inputs; unless ``ok``, assert a non-zero exit
    with exactly one 'Error:' line.  Returns the click result."""
    before = {str(p): _sha(p) for p in inputs}
    res = CliRunner().invoke(cli, [str(a) for a in args])
    assert res.exception is None or isinstance(res.exception, SystemExit), (
        f"traceback for {args}: {res.exception!r}")
    assert "Traceback" not in res.output
    assert {p: _sha(p) for p in before} == before, "an input was modified"
    if ok:
        assert res.exit_code == 0, res.output
    else:
        assert res.exit_code != 0, res.output
        errors = [ln for ln in res.output.splitlines() if ln.startswith("Error:")]
        assert len(errors) == 1, res.output
    return res


def error_line(res) -> str:
    return next(ln for ln in res.output.splitlines() if ln.startswith("Error:"))


def _rec(payload: bytes) -> bytes:
    marker = np.array([len(payload)], "<i4").tobytes()
    return marker + payload + marker


def write_native(path, header: dict, particles: dict, sinks: dict | None = None,
                 fileid: bytes | str = "FT:Phantom:robustness test (hydro)") -> Path:
    """A little-endian Phantom dump (4-byte int, 8-byte real), written from the format description:
    capture pattern, file identifier, 8 typed header sections, the block count, block headers and
    tagged arrays.  Header values: python ints -> default int, floats -> default real; lists repeat a tag."""
    out = bytearray()
    out += _rec(np.array([60769], "<i4").tobytes() + np.array([60878.0], "<f8").tobytes()
                + np.array([60878, 1, 690706], "<i4").tobytes())
    fid = fileid.encode("latin-1") if isinstance(fileid, str) else fileid
    out += _rec(fid.ljust(100)[:100])
    ints, reals = [], []
    for k, v in header.items():
        for x in (v if isinstance(v, (list, tuple)) else [v]):
            (ints if isinstance(x, (int, np.integer)) else reals).append((k, x))
    for slot in range(8):
        items = ints if slot == 0 else reals if slot == 5 else []
        out += _rec(np.array([len(items)], "<i4").tobytes())
        if items:
            out += _rec(b"".join(k.ljust(16).encode() for k, _ in items))
            out += _rec(np.array([x for _, x in items], "<i4" if slot == 0 else "<f8").tobytes())
    slots = {np.dtype("i1"): 1, np.dtype("i2"): 2, np.dtype("i4"): 3, np.dtype("i8"): 4,
             np.dtype("f4"): 6, np.dtype("f8"): 7}
    blocks = [particles, sinks or {}]
    out += _rec(np.array([len(blocks)], "<i4").tobytes())
    for b in blocks:
        n = len(next(iter(b.values()))) if b else 0
        nums = np.zeros(8, "<i4")
        for a in b.values():
            nums[slots[np.asarray(a).dtype]] += 1
        out += _rec(np.array([n], "<i8").tobytes() + nums.tobytes())
    for b in blocks:
        for slot in range(8):
            for k, a in b.items():
                if slots[np.asarray(a).dtype] == slot:
                    out += _rec(k.ljust(16).encode()) + _rec(np.ascontiguousarray(a).tobytes())
    Path(path).write_bytes(bytes(out))
    return Path(path)


def header(n=40, **kw) -> dict:
    h = {"nparttot": n, "ntypes": 8, "npartoftype": [n] + [0] * 7, "ieos": 2, "nblocks": 1, "time": 0.0,
         "gamma": 5 / 3, "RK2": 0.0, "hfact": 1.2, "massoftype": [1e-3] + [0.0] * 7,
         "udist": 1.496e13, "umass": 1.9891e33, "utime": 5.0227e6}
    h.update(kw)
    return h


def gas(n=40, seed=0, u=True, h=None, itype=None) -> dict:
    rng = np.random.default_rng(seed)
    p = {"x": rng.normal(size=n), "y": rng.normal(size=n), "z": rng.normal(size=n)}
    if u:
        p["u"] = rng.uniform(1, 2, n)
    p["h"] = (rng.uniform(0.1, 0.2, n) if h is None else np.full(n, h)).astype(np.float32)
    if itype is not None:
        p["itype"] = np.full(n, itype, np.int8)
    return p


@pytest.fixture
def run_dir(tmp_path):
    for f in ("star_00000", "star.in", "disc_00000", "disc.in", "cbdisc_00000", "cbdisc.in"):
        shutil.copy(SAMPLES / f, tmp_path / f)
    return tmp_path


# -- native dumps --------------------------------------------------------------------------------
def _record_offsets(raw: bytes) -> list:
    off, out = 0, []
    while off + 4 <= len(raw):
        n = int.from_bytes(raw[off:off + 4], "little")
        out.append((off, n))
        off += 8 + n
    return out


def test_truncated_native_dump_at_record_boundaries_and_mid_record(tmp_path):
    raw = (SAMPLES / "cbdisc_00000").read_bytes()
    recs = _record_offsets(raw)
    cuts = set()
    for off, n in recs:
        cuts |= {off, off + 2, off + 4, off + 4 + n // 2, off + 4 + n}
    cuts = sorted(c for c in cuts if 0 < c < len(raw))
    cuts = cuts[:: max(1, len(cuts) // 60)]  # bounded, deterministic
    p = tmp_path / "cut_00000"
    from phantomeos_cli.errors import DumpReadError
    from phantomeos_cli.io.read import read_dump

    for cut in cuts:
        p.write_bytes(raw[:cut])
        with pytest.raises(DumpReadError) as exc:
            read_dump(p).column("h")
        assert str(p) in str(exc.value) and "\n" not in str(exc.value), cut
    run_cli(["recompute", p, "--infile", tmp_path / "none.in"], [p])  # and once through the CLI


def test_corrupt_header_count_does_not_exhaust_memory(tmp_path):
    """A corrupt header count (or records read out of step) used to become a list of ~2e9 tags
    (minutes, then out of memory); now the record lengths are checked first."""
    raw = bytearray((SAMPLES / "disc_00000").read_bytes())
    recs = _record_offsets(bytes(raw))
    off, _ = recs[2]  # the count of default-int header values
    raw[off + 4:off + 8] = (0).to_bytes(4, "little")
    p = tmp_path / "hdr_00000"
    p.write_bytes(bytes(raw))
    res = run_cli(["recompute", p], [p])
    assert str(p) in error_line(res) and "corrupt" in error_line(res)


@pytest.mark.parametrize("name,hdr,match", [
    ("udist0", header(udist=0.0), "udist = 0.0 is not a positive"),      # was ZeroDivisionError
    ("utime0", header(utime=0.0), "utime = 0.0 is not a positive"),
    ("udistneg", header(udist=-1.0), "udist = -1.0"),
    ("hfact0", header(hfact=0.0), "hfact = 0.0"),                          # was silently rho = 0
    ("hfactnan", header(hfact=float("nan")), "hfact = nan"),
    ("mass0", header(massoftype=[0.0] * 8), "massoftype is 0 for particle type(s) 1"),  # was P = 0
    ("nomass", {k: v for k, v in header().items() if k != "massoftype"}, "no massoftype"),  # was P = 0
    ("nohfact", {k: v for k, v in header().items() if k != "hfact"}, "no 'hfact'"),
])
def test_unusable_header_values_are_one_line_errors(tmp_path, name, hdr, match):
    p = write_native(tmp_path / f"{name}_00000", hdr, gas())
    for cmd in ("recompute", "check", "plot"):
        res = CliRunner().invoke(cli, [cmd, str(p), "--infile", str(SAMPLES / "star.in"), "-o" if cmd != "check" else "--brief",
                                       *( [str(tmp_path / "o.png" if cmd == "plot" else tmp_path / "o.h5")] if cmd != "check" else [])])
        assert res.exit_code != 0 and "Traceback" not in res.output, (cmd, res.output)
        assert not isinstance(res.exception, Exception) or isinstance(res.exception, SystemExit), res.exception
        assert match in res.output and str(p) in res.output, (cmd, res.output)


def test_corrupt_ntypes_is_bounded_by_the_massoftype_values(tmp_path):
    """ntypes = 2**31-1 used to build a 2e9-entry massoftype list (tens of seconds, then out of memory)."""
    p = write_native(tmp_path / "nt_00000", header(ntypes=2 ** 31 - 1), gas())
    from phantomeos_cli.io.read import read_dump

    assert read_dump(p).massoftype().size == 8


def test_missing_units_warn_as_phantom_assumes_cgs(tmp_path):
    hdr = {k: v for k, v in header().items() if k != "udist"}
    p = write_native(tmp_path / "nou_00000", hdr, gas())
    res = run_cli(["recompute", p, "--infile", SAMPLES / "star.in", "-o", tmp_path / "o.h5"], [p], ok=True)
    assert "header has no udist" in res.output


def test_sink_block_without_positions_or_mass(tmp_path):
    """A sink block lacking m (or y, z) was a KeyError traceback in info and for ieos 6/13/14."""
    p = write_native(tmp_path / "snk_00000", header(ieos=13), gas(),
                     sinks={"x": np.zeros(1), "y": np.zeros(1), "z": np.zeros(1)})
    for cmd in ("info", "recompute"):
        res = run_cli([cmd, p, "--infile", SAMPLES / "disc.in", "--set", "ieos=13"], [p])
        assert "sink block has no m" in error_line(res) and str(p) in error_line(res)


# -- outputs never replace a run's files -----------------------------------------------------------
def test_output_never_replaces_the_in_file_or_another_dump(run_dir):
    """``-o star.in`` used to overwrite the run's .in file with HDF5 (and -o another dump, that dump)."""
    star, disc = run_dir / "star_00000", run_dir / "disc_00000"
    inputs = [star, disc, run_dir / "star.in", run_dir / "disc.in"]
    for target, what in ((run_dir / "star.in", ".in"), (run_dir / "disc.in", ".in"), (disc, "Phantom dump")):
        for fmt in ("h5", "phantom"):
            res = run_cli(["recompute", star, "-o", target, "--format", fmt], inputs)
            assert "refusing to overwrite" in error_line(res) and what in error_line(res)
    res = run_cli(["plot", star, "-o", run_dir / "star.in"], inputs)  # plots: .png only
    # our own outputs may be replaced (a re-run)
    for fmt in ("h5", "phantom"):
        run_cli(["recompute", star, "--format", fmt], inputs, ok=True)
        run_cli(["recompute", star, "--format", fmt], inputs, ok=True)


def test_output_never_replaces_an_hdf5_dump(tmp_path):
    import h5py

    twin = tmp_path / "twin_00000.h5"
    with h5py.File(twin, "w") as f:
        f.create_group("header")
        f.create_group("particles")
    star = tmp_path / "star_00000"
    shutil.copy(SAMPLES / "star_00000", star)
    res = run_cli(["recompute", star, "--infile", SAMPLES / "star.in", "-o", twin], [star, twin])
    assert "HDF5 Phantom dump" in error_line(res)


# -- ieos and parameter values ---------------------------------------------------------------------
@pytest.mark.parametrize("value", ["3.5", "inf", "1e400", "nan", "1e300", "abc", ""])
def test_non_integer_ieos_is_refused_in_in_file_and_set(run_dir, value):
    """ieos = 3.5 was silently ieos 3; inf / 1e400 were OverflowError tracebacks."""
    star = run_dir / "star_00000"
    bad_in = run_dir / "bad.in"
    bad_in.write_text(f"ieos = {value}\nmu = 0.6\n")
    res = run_cli(["recompute", star, "--infile", bad_in], [star, bad_in])
    assert "not an integer" in error_line(res) and str(bad_in) in error_line(res)
    if value:
        res = run_cli(["recompute", star, "--set", f"ieos={value}"], [star])
        assert "not an integer" in error_line(res)


@pytest.mark.parametrize("ieos", [str(unsupported_ieos()), "0", "-1"])
def test_unknown_ieos_names_the_dump(run_dir, ieos):
    star = run_dir / "star_00000"
    (run_dir / "star.in").write_text(f"ieos = {ieos}\n")
    res = run_cli(["recompute", star], [star])
    assert "not a supported equation of state" in error_line(res) and str(star) in error_line(res)


@pytest.mark.parametrize("where,text", [("set", "mu=nan"), ("set", "mu=inf"), ("in", "mu = NaN"), ("in", "mu = inf"),
                                        ("in", "mu = " + "9" * 400)])
def test_non_finite_parameter_values_are_refused(run_dir, where, text):
    """mu = inf / NaN gave inf/NaN temperatures for every particle with exit 0."""
    star = run_dir / "star_00000"
    if where == "set":
        res = run_cli(["recompute", star, "--set", text], [star])
    else:
        (run_dir / "star.in").write_text("ieos = 2\n" + text + "\n")
        res = run_cli(["recompute", star], [star])
    assert "not a finite number" in error_line(res)


def test_integer_parameters_refuse_fractions_and_infinity(run_dir):
    """--set isink=1.5 was truncated to 1; --set isink=inf was an OverflowError traceback."""
    disc = run_dir / "cbdisc_00000"
    for v in ("1.5", "inf"):
        res = run_cli(["recompute", disc, "--set", "ieos=6", "--set", f"isink={v}"], [disc])
        assert "not a valid int" in error_line(res)


def test_parameter_errors_name_the_dump(tmp_path):
    """A missing required parameter (no gamma in the header) did not say which dump."""
    hdr = {k: v for k, v in header().items() if k != "gamma"}
    p = write_native(tmp_path / "nog_00000", hdr, gas())
    res = run_cli(["recompute", p, "--infile", SAMPLES / "star.in"], [p])
    assert str(p) in error_line(res) and "needs parameter gamma" in error_line(res)


# -- Python API --------------------------------------------------------------------------------------
UNITS = {"udist": 1.496e13, "umass": 1.9891e33, "utime": 5.0227e6}
HDR = {"gamma": 5 / 3, "RK2": 1.5e-3, "qfacdisc": 0.25, "polyk2": 0.0, "isink": 1, "cs_min": 0.0}


@pytest.fixture(scope="module")
def synthetic_tables(tmp_path_factory):
    from phantomeos_cli.testing import helmholtz_tables, lombardi_tables, mesa_tables, shen_tables

    d = tmp_path_factory.mktemp("tables")
    helmholtz_tables.write_helm_table(d)
    mesa_tables.write_uniform_tables(d)
    shen_tables.write_shen_table(d)
    lombardi_tables.write_lombardi_table(d)
    return d


def _api_inputs(model, n, tables, rng=None):
    rng = rng or np.random.default_rng(3)
    kw = {"tables": tables}
    inputs = model.needs | model.optional
    if "u" in inputs:
        kw["u"] = rng.uniform(1e-3, 1e-2, n)
    if "xyz" in inputs:
        kw["xyz"] = rng.normal(size=(n, 3)) * 10
    if "sinks" in inputs:
        kw["sinks"] = np.array([[0.5, 0, 0, 1.0], [-1, 0, 0, 0.5]])
    if "temperature" in model.needs:
        kw["temperature"] = rng.uniform(10, 1e4, n)
    return kw


def _all_ieos():
    from phantomeos_cli.eos import supported

    return supported()


@pytest.mark.parametrize("ieos", _all_ieos())
def test_zero_particles_give_empty_arrays_for_every_ieos(ieos, synthetic_tables):
    """N = 0 must work (ieos 20 raised IndexError building its guess table)."""
    import phantomeos_cli as pe
    from phantomeos_cli.eos import get_model

    model = get_model(ieos)
    res = pe.compute(ieos, np.zeros(0), header=HDR, units=UNITS, **_api_inputs(model, 0, synthetic_tables))
    assert set(res) and all(np.shape(v) == (0,) for v in res.values()), {k: np.shape(v) for k, v in res.items()}
    assert res.flags == {}
    for diag in (res.iterations, res.converged):
        assert diag is None or np.shape(diag) == (0,)


@pytest.mark.parametrize("ieos", _all_ieos())
def test_bad_api_arguments_are_phantom_eos_errors(ieos, synthetic_tables):
    """2-D rho was accepted (P came back (N, N)) or crashed inside the model; text/None rho, a
    non-mapping params, wrong-length per-particle parameters and 3-D sinks raised numpy/numba errors
    or were accepted.  Integer dtypes and lists give the float64 result."""
    import phantomeos_cli as pe
    from phantomeos_cli.eos import get_model
    from phantomeos_cli.errors import PhantomEOSError

    model = get_model(ieos)
    kw = _api_inputs(model, 5, synthetic_tables)
    rho = np.array([1e-12, 1e-11, 1e-10, 1e-9, 1e-8]) if ieos not in (10, 15, 16, 23, 25) else np.linspace(0.1, 1, 5)
    bad = [dict(rho=rho.reshape(5, 1)), dict(rho=np.vstack([rho, rho])), dict(rho=["a"] * 5), dict(rho=None),
           dict(params=5)]
    if "mu" in model.param_names():
        bad += [dict(params={"mu": np.ones(3)}), dict(params={"mu": float("nan")}), dict(params={"mu": "abc"})]
    if "sinks" in kw:
        bad += [dict(sinks=np.zeros((2, 4, 1))), dict(sinks=[[1.0, 2.0]])]
    if "u" in kw:
        bad += [dict(u=np.ones(3)), dict(u=["x"] * 5)]
    for change in bad:
        args = {"rho": rho, **kw, **change}
        r = args.pop("rho")
        with pytest.raises(PhantomEOSError):
            pe.compute(ieos, r, header=HDR, units=UNITS, **args)
    ref = pe.compute(ieos, np.ones(5), header=HDR, units=UNITS, **{**kw, **({"u": np.ones(5)} if "u" in kw else {})})
    alt = pe.compute(ieos, [1, 1, 1, 1, 1], header=HDR, units=UNITS,
                     **{**kw, **({"u": np.ones(5, dtype=np.int32)} if "u" in kw else {})})
    for q in ref:
        assert alt[q].dtype == np.float64
        np.testing.assert_array_equal(alt[q], ref[q])


# -- HDF5 twins ------------------------------------------------------------------------------------
def _h5_star(path, n=30, mutate=None):
    import h5py

    rng = np.random.default_rng(5)
    with h5py.File(path, "w") as f:
        hg = f.create_group("header")
        for k, v in header(n).items():
            hg[k] = np.asarray(v)
        pg = f.create_group("particles")
        pg["xyz"] = rng.normal(size=(n, 3))
        pg["h"] = rng.uniform(0.1, 0.2, n).astype(np.float32)
        pg["u"] = rng.uniform(1, 2, n)
        f.create_group("sinks")
        if mutate:
            mutate(f)
    return path


def _replace(group, name, value):
    del group[name]
    group[name] = value


@pytest.mark.parametrize("name,mutate,match", [
    ("hstr", lambda f: _replace(f["particles"], "h", np.array([b"a"] * 30)), "particles/h holds"),
    ("hgrp", lambda f: (f["particles"].__delitem__("h"), f["particles"].create_group("h")), "must be datasets"),
    ("ushort", lambda f: _replace(f["particles"], "u", np.ones(25)), "particles/u has shape (25,)"),  # was ignored
    ("ustr", lambda f: _replace(f["particles"], "u", np.array([b"a"] * 30)), "particles/u holds"),
    ("itypeshort", lambda f: f["particles"].create_dataset("itype", data=np.ones(3, np.int8)), "particles/itype"),
    ("hfactstr", lambda f: _replace(f["header"], "hfact", b"abc"), "hfact = 'abc' is not a number"),
    ("motstr", lambda f: _replace(f["header"], "massoftype", b"abc"), "massoftype"),
    ("ieosstr", lambda f: _replace(f["header"], "ieos", b"two"), "ieos = 'two' is not an integer"),
    ("ieosfrac", lambda f: _replace(f["header"], "ieos", 2.5), "ieos = 2.5 is not an integer"),
    ("udist0", lambda f: _replace(f["header"], "udist", 0.0), "udist = 0.0"),
    ("sinkxyz", lambda f: f["sinks"].create_dataset("xyz", data=np.zeros((2, 2))), "sinks/xyz has shape"),
])
def test_broken_hdf5_twins_are_one_line_errors(tmp_path, name, mutate, match):
    """Each of these was a traceback (ValueError, AttributeError, UFuncNoLoopError, ZeroDivisionError,
    broadcast error) or, for a u of the wrong length, silently evaluated without u."""
    p = _h5_star(tmp_path / f"{name}_00000.h5", mutate=mutate)
    for cmd in ("recompute", "check"):
        res = CliRunner().invoke(cli, [cmd, str(p), "--infile", str(SAMPLES / "star.in")])
        assert res.exit_code != 0 and (res.exception is None or isinstance(res.exception, SystemExit)), res.output
        assert match in res.output and str(p) in res.output, res.output
    _h5_star(tmp_path / "good_00000.h5")
    run_cli(["recompute", tmp_path / "good_00000.h5", "--infile", SAMPLES / "star.in"], ok=True)


def test_truncated_hdf5_twin(tmp_path):
    good = _h5_star(tmp_path / "good_00000.h5")
    raw = good.read_bytes()
    for frac in (0.05, 0.5, 0.95):
        p = tmp_path / f"t{int(frac * 100)}_00000.h5"
        p.write_bytes(raw[: int(len(raw) * frac)])
        res = run_cli(["recompute", p, "--infile", SAMPLES / "star.in"], [p])
        assert str(p) in error_line(res)


# -- CLI options -------------------------------------------------------------------------------------
def test_path_options_of_the_wrong_kind_are_one_line_errors(run_dir):
    """--tables FILE and --infile DIR printed click's usage block (4 lines, exit 2)."""
    star = run_dir / "star_00000"
    for cmd in ("recompute", "check", "plot", "info"):
        res = run_cli([cmd, star, "--tables", run_dir / "star.in"], [star])
        assert len(res.output.strip().splitlines()) == 1 and "--tables" in res.output
        res = run_cli([cmd, star, "--infile", run_dir], [star])
        assert len(res.output.strip().splitlines()) == 1 and "--infile" in res.output


def test_info_prints_only_the_error_for_bad_input(run_dir):
    """info printed half its report (dump, units, columns...) before failing on ieos or a parameter."""
    star = run_dir / "star_00000"
    for args in (["--set", f"ieos={unsupported_ieos()}"], ["--set", "mu=abc"]):
        res = run_cli(["info", star, *args], [star])
        assert len(res.output.strip().splitlines()) == 1 and str(star) in res.output
    # a name no EOS has is a usage error of the option, before any dump is read (issue 21 item 27)
    res = run_cli(["info", star, "--set", "bogus=1"], [star])
    assert res.exit_code == 2 and len(res.output.strip().splitlines()) == 1 and "--set bogus" in res.output


def test_folders_without_dumps_or_with_text_named_like_dumps(tmp_path):
    empty = tmp_path / "empty"
    empty.mkdir()
    res = run_cli(["recompute", empty])
    assert "no Phantom dumps" in error_line(res)
    odd = tmp_path / "odd"
    odd.mkdir()
    (odd / "notes_00001.txt").write_text("hello")
    (odd / "x_00001").write_text("plain text\n" * 5)
    res = run_cli(["recompute", odd], [odd / "x_00001"])
    assert "x_00001" in error_line(res) and "not a Phantom dump" in error_line(res)
    res = CliRunner().invoke(cli, ["check", str(odd)])
    assert res.exit_code == 1 and "x_00001: ERROR" in res.output and res.exception is None or isinstance(res.exception, SystemExit)


def test_real_process_stderr_is_one_line(run_dir):
    """The installed command, as a user runs it: one line on stderr, exit 1, nothing else."""
    exe = shutil.which("phantom-eos")
    base = [exe] if exe else [sys.executable, "-m", "phantomeos_cli.cli"]
    star = run_dir / "star_00000"
    trunc = run_dir / "trunc_00000"
    trunc.write_bytes(star.read_bytes()[:5000])
    before = _sha(run_dir / "star.in")
    for args in (["recompute", str(trunc)], ["recompute", str(star), "-o", str(run_dir / "star.in")],
                 ["recompute", str(star), "--set", "ieos=inf"], ["info", str(star), "--tables", str(run_dir / "star.in")]):
        proc = subprocess.run(base + args, capture_output=True, text=True, timeout=60)
        assert proc.returncode == 1, (args, proc.stderr)
        assert proc.stderr.count("\n") == 1 and proc.stderr.startswith("Error: "), proc.stderr
        assert "Traceback" not in proc.stderr + proc.stdout
    assert _sha(run_dir / "star.in") == before


def test_full_dump_without_u_of_a_u_storing_run_warns(tmp_path):
    """An HDF5 twin or dump missing u in a run that stored u was silently evaluated as a polytrope."""
    import h5py

    p = _h5_star(tmp_path / "nou_00000.h5", mutate=lambda f: f["particles"].__delitem__("u"))
    inf = tmp_path / "nou.in"
    inf.write_text("ieos = 2\nmu = 0.6\nipdv_heating = 1\nishock_heating = 1\n")
    res = run_cli(["recompute", p, "--infile", inf], [p, inf], ok=True)
    assert "holds no u although the run stored it" in res.output
    with h5py.File(p, "r") as f:
        assert "u" not in f["particles"]


def test_units_whose_derived_factors_underflow(tmp_path):
    """A corrupt udist of 5e-324 is positive, but udist^3 = 0: ZeroDivisionError when writing."""
    p = write_native(tmp_path / "tiny_00000", header(udist=5e-324), gas())
    res = run_cli(["recompute", p, "--infile", SAMPLES / "star.in", "-o", tmp_path / "o.h5"], [p])
    assert "give no finite density" in error_line(res)
