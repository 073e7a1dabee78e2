"""Issue 21 ("faults, round three"), the items left after tests/test_faults3.py: a ``--format phantom``
copy and its record as one pair under SIGKILL (6), SIGINT under ``-j 2`` (7), EOS tables in the
up-to-date record (14), signals during a long kernel (20).  Real processes: the kills and signals
are real.  docs/robustness.md says what each guarantees."""
from __future__ import annotations

import os
import shutil
import signal
import subprocess
import time
from pathlib import Path

import pytest
from fault_tools import EXE, SAMPLES, patched_exe, run

# ------------------------------------------------------------------ 6. --format phantom: copy + record
#: in the child: SIGKILL the process itself just before (or just after) the os.replace whose target
#: ends with KILL_TARGET: the moments between the copy's rename and its record's
KILL_AT_REPLACE = '''
import os, signal
_real = os.replace
_target, _when = os.environ["KILL_TARGET"], os.environ["KILL_WHEN"]
def _replace(src, dst, *a, **kw):
    hit = str(dst).endswith(_target)
    if hit and _when == "before":
        os.kill(os.getpid(), signal.SIGKILL)
    out = _real(src, dst, *a, **kw)
    if hit and _when == "after":
        os.kill(os.getpid(), signal.SIGKILL)
    return out
os.replace = _replace
'''


def _star(folder: Path) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    for n in ("star_00000", "star.in"):
        shutil.copy(SAMPLES / n, folder / n)
    return folder / "star_00000"


# the copy killed before its rename and the record killed after its own in the default tier; the other two
# orders (the same code paths, 6 s of CPU each: a killed process and three recomputes) in the slow tier
@pytest.mark.parametrize("target,when", [(".eos", "before"),
                                         pytest.param(".eos", "after", marks=pytest.mark.slow),
                                         pytest.param(".eos.json", "before", marks=pytest.mark.slow),
                                         (".eos.json", "after")])
def test_item06_a_kill_between_copy_and_record_never_gives_a_stale_up_to_date(tmp_path, target, when):
    """Run A (--select 'x > 0') writes the copy and its record; run B (another selection) is SIGKILLed
    just before or after the rename of its copy or of its record; a rerun of A must not call the
    copy up to date unless the copy holds A's values (B's copy with A's record was 'up to date')."""
    a_sel, b_sel = "x > 0", "x < 0"
    ref = _star(tmp_path / "ref")
    assert run(["recompute", ref, "--format", "phantom", "--select", a_sel]).returncode == 0
    want = (tmp_path / "ref" / "star_00000.eos").read_bytes()
    dump = _star(tmp_path / "run")
    copy = tmp_path / "run" / "star_00000.eos"
    assert run(["recompute", dump, "--format", "phantom", "--select", a_sel]).returncode == 0
    assert copy.read_bytes() == want
    env = dict(os.environ, KILL_TARGET=f"star_00000{target}", KILL_WHEN=when)
    killed = run(["recompute", dump, "--format", "phantom", "--select", b_sel], exe=patched_exe(KILL_AT_REPLACE),
                 env=env)
    assert killed.returncode == -signal.SIGKILL, (killed.returncode, killed.stderr)
    again = run(["recompute", dump, "--format", "phantom", "--select", a_sel])
    assert again.returncode == 0, again.stderr
    skipped = "up to date" in again.stdout + again.stderr
    assert copy.read_bytes() == want, (target, when, "skipped" if skipped else "recomputed", again.stdout)
    # (killed before its copy's rename, B has already removed A's record: A's copy is then recomputed)
    # and B, rerun, is recomputed (its record was never whole) and then up to date
    assert "up to date" not in run(["recompute", dump, "--format", "phantom", "--select", b_sel]).stdout
    assert "up to date" in run(["recompute", dump, "--format", "phantom", "--select", b_sel]).stdout


def test_item06_a_copy_of_another_size_than_its_record_is_not_up_to_date(tmp_path):
    dump = _star(tmp_path / "run")
    copy = tmp_path / "run" / "star_00000.eos"
    assert run(["recompute", dump, "--format", "phantom"]).returncode == 0
    assert "up to date" in run(["recompute", dump, "--format", "phantom"]).stdout
    with open(copy, "r+b") as fh:
        fh.truncate(copy.stat().st_size - 8)
    again = run(["recompute", dump, "--format", "phantom"])
    assert again.returncode == 0 and "up to date" not in again.stdout, again.stdout
    assert "up to date" in run(["recompute", dump, "--format", "phantom"]).stdout


# ------------------------------------------------------------------ 7. SIGINT under -j 2
def _outputs(out: Path) -> set:
    return {p.name[: -len(".eos.h5")] for p in out.glob("*.eos.h5")}


@pytest.mark.parametrize("after", [0.0, 0.1])
def test_item07_sigint_under_j2_counts_and_csv_agree_with_the_outputs(tmp_path, after):
    """Ctrl-C (SIGINT to the process group) during `-j 2`: it said '16 done' while 17 complete
    outputs existed and the CSV had 16 rows (a dump finished in a worker but not yet taken was
    dropped, and a worker killed after its rename), and printed 'resource_tracker: 5 leaked semaphore
    objects'.  Now every finished dump is taken before the run stops."""
    import re

    from phantomeos_cli.history import read_history

    run_dir = tmp_path / "run"
    run_dir.mkdir()
    shutil.copy(SAMPLES / "star.in", run_dir / "star.in")
    for i in range(16):
        shutil.copy(SAMPLES / "star_00000", run_dir / f"star_{i:05d}")
    out = tmp_path / "out"
    proc = subprocess.Popen(EXE + ["recompute", str(run_dir), "-o", f"{out}/", "-j", "2"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, start_new_session=True)
    deadline = time.time() + 120
    while time.time() < deadline and len(_outputs(out) if out.is_dir() else ()) < 3:
        time.sleep(0.002)
    time.sleep(after)
    os.killpg(proc.pid, signal.SIGINT)
    try:
        _, err = proc.communicate(timeout=120)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.communicate()
        pytest.fail("the run hung after SIGINT")
    assert proc.returncode == 130, (proc.returncode, err)
    m = re.search(r"stopped by SIGINT: (\d+) dump\(s\) done, (\d+) left", err)
    assert m, err
    files = _outputs(out)
    rows = {r["dump"] for r in read_history(out / "phantom-eos-run.csv")}
    assert int(m.group(1)) == len(files) == len(rows) and rows == files, (m.group(0), sorted(files), sorted(rows))
    assert int(m.group(2)) == 16 - len(files) > 0
    assert "leaked" not in err and "resource_tracker" not in err and "Traceback" not in err, err
    assert not [p for p in out.iterdir() if p.name.endswith(".tmp")]
    again = run(["recompute", run_dir, "-o", f"{out}/", "-j", "2"])
    assert again.returncode == 0, again.stderr
    assert len(_outputs(out)) == 16 and len(read_history(out / "phantom-eos-run.csv")) == 16
    assert f"{len(files)} up to date" in again.stdout + again.stderr, again.stdout + again.stderr


# ------------------------------------------------------------------ 14. EOS tables in the up-to-date record
def _t_max(out: Path) -> float:
    import h5py
    import numpy as np

    with h5py.File(out, "r") as f:
        return float(np.nanmax(f["temperature"][()]))


def _mesa(folder: Path, mu: float) -> Path:
    from phantomeos_cli.testing import mesa_tables

    return mesa_tables.write_uniform_tables(folder, mu=mu)


def test_item14_other_or_changed_tables_are_not_up_to_date(tmp_path):
    """New or changed files under the same --tables path, or another $PHANTOM_EOS_TABLES, still gave
    'up to date' (T 9.6e5 K against 2.4e5 K).  The tables the search sees, and the files it read, are
    part of the record."""
    dump = _star(tmp_path / "run")
    out = tmp_path / "o.eos.h5"
    env = {k: v for k, v in os.environ.items() if k not in ("PHANTOM_EOS_TABLES", "PHANTOM_DIR")}
    a = _mesa(tmp_path / "A" / "mesa", 0.6)  # found as A/mesa below --tables A
    args = ["recompute", dump, "--set", "ieos=10", "-o", out]

    def rec(*extra, **more):
        proc = run(args + list(extra), env={**env, **more})
        assert proc.returncode == 0, proc.stderr
        return "up to date" in proc.stdout + proc.stderr

    assert not rec("--tables", a.parent)
    t_a = _t_max(out)
    assert rec("--tables", a.parent)  # nothing changed: up to date
    # a new table set in a folder the search looks in first (A itself, before A/mesa): another output
    _mesa(tmp_path / "A", 1.2)
    assert not rec("--tables", a.parent)
    t_new = _t_max(out)
    assert t_new > 1.5 * t_a  # mu 1.2 instead of 0.6: T about doubles (radiation takes a part)
    assert rec("--tables", a.parent)
    # the same files rewritten in place (another composition): another output
    _mesa(tmp_path / "A", 0.6)
    assert not rec("--tables", a.parent)
    assert abs(_t_max(out) / t_a - 1.0) < 1e-12
    # $PHANTOM_EOS_TABLES instead of --tables, then another one
    b = _mesa(tmp_path / "B", 1.2)
    assert not rec(PHANTOM_EOS_TABLES=str(a))
    assert rec(PHANTOM_EOS_TABLES=str(a))
    assert not rec(PHANTOM_EOS_TABLES=str(b))
    assert abs(_t_max(out) / t_new - 1.0) < 1e-12  # B is the same table as the second A


def test_item14_a_table_file_read_from_the_run_folder_is_recorded(tmp_path):
    """Tables found in the dump's own folder (searched after --tables and $PHANTOM_EOS_TABLES): the
    files read are recorded with their size and mtime, and a changed one is not up to date."""
    dump = _star(tmp_path / "run")
    env = {k: v for k, v in os.environ.items() if k not in ("PHANTOM_EOS_TABLES", "PHANTOM_DIR")}
    _mesa(tmp_path / "run", 0.6)
    args = ["recompute", dump, "--set", "ieos=10", "--format", "phantom"]
    first = run(args, env=env)
    assert first.returncode == 0 and "up to date" not in first.stdout, first.stderr
    import json

    record = json.loads((tmp_path / "run" / "star_00000.eos.json").read_text())
    assert record["tables_read"] and all(str(tmp_path / "run") in p for p in record["tables_read"])
    assert "up to date" in run(args, env=env).stdout
    _mesa(tmp_path / "run", 1.2)
    again = run(args, env=env)
    assert again.returncode == 0 and "up to date" not in again.stdout, again.stdout


# ------------------------------------------------------------------ 20. signals during a long kernel
def _many_sinks(folder: Path, n: int, nsink: int) -> Path:
    import numpy as np
    from test_robustness import header, write_native

    rng = np.random.default_rng(3)
    parts = {"x": rng.normal(size=n), "y": rng.normal(size=n), "z": rng.normal(size=n),
             "h": rng.uniform(0.1, 0.2, n).astype(np.float32), "u": rng.uniform(1, 2, n)}
    sinks = {"x": rng.normal(size=nsink), "y": rng.normal(size=nsink), "z": rng.normal(size=nsink),
             "m": rng.uniform(0.1, 1.0, nsink), "h": np.full(nsink, 0.01)}
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "many.in").write_text("ieos = 13\n")
    return write_native(folder / "many_00000", header(n, massoftype=[1e-6] + [0.0] * 7, ieos=13, nptmass=nsink),
                        parts, sinks)


def test_item20_blocks_of_a_long_chunk_give_the_same_values(tmp_path, monkeypatch):
    import numpy as np

    from phantomeos_cli import responsive
    from phantomeos_cli.pipeline import recompute_dump

    dump = _many_sinks(tmp_path, 3000, 40)
    whole = recompute_dump(dump, chunk=1 << 20)
    monkeypatch.setattr(responsive, "WORK_PER_CALL", 40 * 700)  # blocks of 700 rows
    calls = []
    real = responsive._join
    monkeypatch.setattr(responsive, "_join", lambda parts, *a: calls.append(len(parts)) or real(parts, *a))
    blocks = recompute_dump(dump, chunk=1 << 20)
    assert calls == [5]
    np.testing.assert_array_equal(blocks.index, whole.index)
    for q in whole.result:
        np.testing.assert_array_equal(blocks.result[q], whole.result[q])
    assert blocks.result.flags == whole.result.flags
    star = recompute_dump(SAMPLES / "star_00000", select="x > 0")
    monkeypatch.setattr(responsive, "WORK_PER_CALL", 256)
    small = recompute_dump(SAMPLES / "star_00000", select="x > 0")
    np.testing.assert_array_equal(small.index, star.index)
    np.testing.assert_array_equal(small.result["temperature"], star.result["temperature"])


@pytest.mark.parametrize("jobs", ["1", "2"])
def test_item20_sigterm_during_a_long_kernel_stops_within_seconds(tmp_path, jobs):
    """ieos 13 loops over every sink for every particle: 200,000 particles and 20,000 sinks is one
    chunk of 4e9 particle-sink pairs, and SIGTERM waited until the kernel was done.  Now the chunk is
    evaluated in blocks with a stop check before each."""
    run_dir = tmp_path / "run"
    _many_sinks(run_dir, 200_000, 20_000)
    shutil.copy(run_dir / "many_00000", run_dir / "many_00001")
    out = tmp_path / "out"
    proc = subprocess.Popen(EXE + ["recompute", str(run_dir), "-o", f"{out}/", "-j", jobs, "--threads", "1"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 120
    while time.time() < deadline and not (out.is_dir() and [p for p in out.iterdir() if p.name.endswith(".tmp")]):
        time.sleep(0.01)
    time.sleep(1.0)  # inside the kernel by now
    t0 = time.time()
    proc.send_signal(signal.SIGTERM)
    try:
        _, err = proc.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.communicate()
        pytest.fail("SIGTERM ignored for 60 s inside the kernel")
    took = time.time() - t0
    assert proc.returncode == 143, (proc.returncode, err)
    assert "stopped by SIGTERM" in err and "Traceback" not in err, err
    assert not [p for p in out.iterdir() if p.name.endswith(".tmp")]
    assert took < 20, took  # a hang guard (the kernel alone takes minutes), not a benchmark
