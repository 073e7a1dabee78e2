"""``--format splash``: DUMP.cols beside the untouched native dump, by splash's reading rules (issue 22).

The rules come from splash's source (src/read_composition.F90, asciiutils.f90; docs/splash.md): one
header line, exactly one row per particle slot in file order (every MPI block, dead and accreted
slots included, sinks not), no trailing blank line.  With a splash that reads sidecars on PATH
($PHANTOM_EOS_SPLASH, ``splash4``, or ``splash`` if it is v4 or later), ``splash to ascii`` of the
dump is checked to show our columns with our values; skipped otherwise.
"""
import os
import re
import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

import phantomeos_cli as pe
from phantomeos_cli.errors import OutputError
from phantomeos_cli.io import write_splash
from phantomeos_cli.io.write_splash import MPI_WARNING, format_block, header_line
from phantomeos_cli.pipeline import recompute_to_file

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data"
SAMPLES = ROOT / "sample_dumps"
Q3 = ("pressure", "sound_speed", "temperature")


def _copy_case(case: str, tmp_path: Path) -> Path:
    src = (SAMPLES if "/" not in case else DATA) / case
    for f in src.parent.iterdir():
        if f.name.endswith(".in") or f.name == src.name:
            shutil.copy(f, tmp_path / f.name)
    return tmp_path / src.name


def _rows(path: Path) -> tuple[list, np.ndarray]:
    """(labels, values) read as splash reads the file: header lines are those that do not read as
    numbers; every later line is a row."""
    text = path.read_bytes().decode("ascii")
    lines = text.split("\n")
    assert lines[-1] == "", "the file ends with a newline"
    lines = lines[:-1]
    assert all(ln.strip() for ln in lines), "no blank line (splash counts one as a particle row)"
    head = lines[0].split()
    with pytest.raises(ValueError):
        float(head[0])  # the label line does not read as numbers
    return head, np.array([[float(v) for v in ln.split()] for ln in lines[1:]])


# ----------------------------------------------------------------------------- the formatting kernel
def test_kernel_matches_python_formatting_and_reads_back():
    """Every value reads back as Python's own '%.8e' of it (an independent formatter): 9 significant
    digits, correctly rounded, over the whole float64 range; NaN and infinities as Fortran reads them."""
    rng = np.random.default_rng(3)
    v = rng.standard_normal(20000) * 10.0 ** rng.integers(-320, 308, 20000)
    special = [0.0, -0.0, 1.0, -1.0, 9.9999999995, 9.99999999949, 1e-310, 5e-324, 1.7976931348623157e308,
               123456789.5, 1e100, 1e-100, np.nan, np.inf, -np.inf]
    v = np.concatenate([v, special]).reshape(-1, 1)
    text = format_block(v).decode("ascii")
    lines = text.split("\n")[:-1]
    assert len(lines) == v.shape[0] and len({len(ln) for ln in lines}) == 1  # fixed width
    got = np.array([float(s) for s in lines])
    ref = np.array([float(f"{x:.8e}") for x in v[:, 0]])
    finite = np.isfinite(ref)
    np.testing.assert_array_equal(got[finite], ref[finite])
    assert np.signbit(got[np.flatnonzero(v[:, 0] == 0)]).tolist() == [False, True]
    assert lines[-3].strip() == "NaN" and lines[-2].strip() == "Infinity" and lines[-1].strip() == "-Infinity"


def test_header_labels_are_single_words_with_units():
    labels = write_splash.column_labels(Q3, "cgs")
    assert labels == ["pressure[dyn/cm^2]", "sound_speed[cm/s]", "temperature[K]"]
    assert write_splash.column_labels(["pressure", "mu"], "code") == ["pressure[code]", "mu"]
    assert header_line(labels).decode().split() == labels


# ----------------------------------------------------------------------------- the file, by splash's rules
@pytest.mark.parametrize("case", ["disc_00000", "mpistar2_ieos2/star_00000", "mpidisc_ieos3/disc_00002",
                                  "subrecords_ieos2/star_00002"])
def test_one_row_per_particle_slot_with_our_values(case, tmp_path):
    dump = _copy_case(case, tmp_path)
    before = dump.read_bytes()
    s = recompute_to_file(dump, fmt="splash")
    assert s.out == dump.with_name(dump.name + ".cols")
    assert dump.read_bytes() == before  # the dump is untouched
    labels, rows = _rows(s.out)
    assert labels == ["pressure[code]", "sound_speed[code]", "temperature[K]"]
    dr = pe.recompute(dump)
    nslots = dr.dump.layout.n_particles  # every particle block of every MPI block; sinks not
    assert rows.shape == (nslots, 3)
    for j, q in enumerate(Q3):
        np.testing.assert_allclose(rows[dr.index - 1, j], dr.result[q], rtol=5e-9, atol=0, err_msg=q)
    rest = np.setdiff1d(np.arange(nslots), dr.index - 1)
    assert np.isnan(rows[rest]).all()
    assert s.out.stat().st_size == len(header_line(labels)) + nslots * (3 * 17 + 1)
    mpi = len(dr.dump.layout.mpi_blocks) > 1
    assert any("MPI blocks" in w for w in s.warnings) == mpi


def test_cgs_columns_are_the_h5_outputs_cgs_values(tmp_path):
    dump = _copy_case("disc_00000", tmp_path)
    s = recompute_to_file(dump, fmt="splash", system="cgs", chunk=700)  # several chunks, gaps between gas rows
    labels, rows = _rows(s.out)
    assert labels[0] == "pressure[dyn/cm^2]"
    cgs = pe.recompute(dump).with_units("cgs")
    idx = pe.recompute(dump).index - 1
    for j, q in enumerate(Q3):
        np.testing.assert_allclose(rows[idx, j], np.asarray(cgs[q].to_value()), rtol=5e-9, err_msg=q)


def test_cli_default_units_for_splash_are_cgs_and_quantities_select_columns(tmp_path):
    from click.testing import CliRunner

    from phantomeos_cli.cli.main import cli as main

    dump = _copy_case("disc_00000", tmp_path)
    r = CliRunner().invoke(main, ["recompute", str(dump), "--format", "splash", "-q", "temperature,pressure"])
    assert r.exit_code == 0, r.output
    labels, rows = _rows(dump.with_name("disc_00000.cols"))
    assert labels == ["temperature[K]", "pressure[dyn/cm^2]"]  # the order asked for
    r = CliRunner().invoke(main, ["recompute", str(dump), "--format", "splash", "--units", "code", "--force"])
    assert r.exit_code == 0, r.output
    assert _rows(dump.with_name("disc_00000.cols"))[0][0] == "pressure[code]"


SHARED_TWIN = ROOT.parent / "shared" / "dumps" / "disc_ieos3" / "disc_00000.h5"


@pytest.mark.skipif(not SHARED_TWIN.is_file(), reason="needs ../shared (a phantom2hdf5 twin)")
def test_an_hdf5_twin_is_refused_in_one_line(tmp_path):
    shutil.copy(SHARED_TWIN, tmp_path / SHARED_TWIN.name)
    shutil.copy(SHARED_TWIN.with_name("disc.in"), tmp_path / "disc.in")
    with pytest.raises(OutputError, match="native dump"):
        recompute_to_file(tmp_path / SHARED_TWIN.name, fmt="splash")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["disc.in", "disc_00000.h5"]


@pytest.mark.parametrize("exc", [KeyboardInterrupt, OSError(28, "No space left on device")])
def test_no_temporary_file_left_when_writing_stops(exc, tmp_path, monkeypatch):
    dump = _copy_case("disc_00000", tmp_path)
    before = sorted(p.name for p in tmp_path.iterdir())
    calls = {"n": 0}
    real = write_splash.format_block

    def failing(values, digits=write_splash.DIGITS):
        calls["n"] += 1
        if calls["n"] == 2:
            raise exc
        return real(values, digits)

    monkeypatch.setattr(write_splash, "format_block", failing)
    with pytest.raises((KeyboardInterrupt, OutputError)):
        recompute_to_file(dump, fmt="splash", chunk=500)
    assert calls["n"] == 2
    assert sorted(p.name for p in tmp_path.iterdir()) == before


# ----------------------------------------------------------------------------- real splash
def _version(exe: str) -> tuple:
    try:
        run = subprocess.run([exe, "--version"], capture_output=True, text=True, timeout=60)
    except (OSError, subprocess.SubprocessError):
        return ()
    m = re.search(r"\bv(\d+)\.(\d+)\.(\d+)", run.stdout + run.stderr)
    return tuple(int(g) for g in m.groups()) if m else ()


def sidecar_splash() -> str | None:
    """A splash that reads DUMP.cols (v4 or later): $PHANTOM_EOS_SPLASH, splash4, or splash."""
    for exe in (os.environ.get("PHANTOM_EOS_SPLASH"), shutil.which("splash4"), shutil.which("splash")):
        if exe and _version(exe) >= (4, 0, 0):
            return exe
    return None


SPLASH4 = sidecar_splash()
SPLASH_MPI_BUG = "Attempting to allocate already allocated variable 'iorig'"


def _splash_ascii(exe: str, dump: Path):
    run = subprocess.run([exe, "to", "ascii", "--codeunits", dump.name], cwd=dump.parent, capture_output=True,
                         text=True, timeout=300)
    return run, dump.with_name(dump.name + ".ascii")


def _ascii_table(path: Path) -> tuple[list, np.ndarray]:
    lines = path.read_text().splitlines()
    header = [ln for ln in lines if ln.startswith("#")][-1]
    names = [header[i:i + 24].strip() for i in range(2, len(header), 24)]  # splash's 24-character fields
    rows = [[float("nan") if v == "*" else float(v) for v in ln.split()] for ln in lines if not ln.startswith("#")]
    return names, np.array(rows)


@pytest.mark.skipif(SPLASH4 is None, reason="no splash v4 on PATH (set $PHANTOM_EOS_SPLASH or install splash4; "
                                            "docs/splash.md): DUMP.cols is not checked against real splash")
@pytest.mark.parametrize("case", ["mpidisc_ieos3/disc_00002", "subrecords_ieos2/star_00002",
                                  "mpistar2_ieos2/star_00000"])
def test_real_splash_shows_our_columns_with_our_values(case, tmp_path):
    dump = _copy_case(case, tmp_path)
    run, _ = _splash_ascii(SPLASH4, dump)
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
    names0, plain = _ascii_table(dump.with_name(dump.name + ".ascii"))
    s = recompute_to_file(dump, fmt="splash")
    run, out = _splash_ascii(SPLASH4, dump)
    dr = pe.recompute(dump)
    if len(dr.dump.layout.mpi_blocks) > 1 and SPLASH_MPI_BUG in run.stderr + run.stdout:
        # splash 4.0.0's bug (docs/splash.md): any sidecar beside a dump of several MPI blocks stops it;
        # our file follows splash's rules (test_one_row_per_particle_slot_with_our_values) and we warn
        assert run.returncode != 0 and any(MPI_WARNING.split("{")[0] in w or "MPI blocks" in w for w in s.warnings)
        pytest.xfail(f"splash {_version(SPLASH4)} stops on sidecars beside MPI dumps: {SPLASH_MPI_BUG}")
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
    assert f"got 3 extra columns from {dump.name}.cols" in run.stdout
    names, rows = _ascii_table(out)
    assert rows.shape[1] == plain.shape[1] + 3  # the dump's own columns, then ours
    assert names[-1] == names0[-1] == "itype"
    first = plain.shape[1] - 1  # splash puts ours after the dump's columns (its last ascii column is itype)
    n = dr.dump.layout.n_particles
    for j, q in enumerate(Q3):
        col = rows[:n, first + j]
        np.testing.assert_allclose(col[dr.index - 1], dr.result[q], rtol=5e-9, atol=0, err_msg=q)
    np.testing.assert_array_equal(rows[:n, :first], plain[:n, :first])  # the dump's own columns unchanged
    np.testing.assert_array_equal(rows[:n, -1], plain[:n, -1])


@pytest.mark.skipif(SPLASH4 is None, reason="no splash v4 on PATH: the csound label is not checked against splash")
def test_real_splash_labels_csound_of_a_phantom_copy_with_units(tmp_path):
    """--format phantom names the sound speed ``csound``, Phantom's tag: splash v4 shows it as
    "sound speed [cm/s]" and converts it to cm/s (with ``cs`` it showed code units, unlabelled)."""
    dump = _copy_case("subrecords_ieos2/star_00002", tmp_path)
    s = recompute_to_file(dump, fmt="phantom")
    run = subprocess.run([SPLASH4, "to", "ascii", s.out.name], cwd=tmp_path, capture_output=True, text=True,
                         timeout=300)
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
    names, rows = _ascii_table(s.out.with_name(s.out.name + ".ascii"))
    assert "sound speed [cm/s]" in names, [n for n in names if "sound" in n or "csound" in n]
    dr = pe.recompute(dump)
    col = rows[: dr.dump.n_rows, names.index("sound speed [cm/s]")]
    cgs = np.asarray(dr.with_units("cgs")["sound_speed"].to_value())
    np.testing.assert_allclose(col[dr.index - 1], cgs, rtol=1e-13)
