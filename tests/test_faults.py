"""Issue 11: every way found to crash phantom-eos, hang it or lose a file, one regression test (or a
few) per numbered item of the issue.  Most run the real entry point in a fresh process (``EXE``): exit
codes, signals, broken pipes and segfaults are only honest there.  docs/robustness.md says what each
guarantees and what could not be made safe."""
from __future__ import annotations

import os
import signal
import socket
import stat
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest
from click.testing import CliRunner
from fault_tools import (
    EXE,
    SAMPLES,
    assert_clean_failure,
    copy_samples,
    fill,
    h5_twin,
    patched_exe,
    run,
    sha,
    shared_or_skip,
    tmpfs,
)

from phantomeos_cli.cli import cli


@pytest.fixture
def star(tmp_path):
    copy_samples(tmp_path, "star_00000", "star.in", "disc_00000", "disc.in")
    return tmp_path / "star_00000"


# ------------------------------------------------------------------ 1. corrupt HDF5 metadata
def test_item01_corrupt_hdf5_metadata_is_one_line_in_every_command(tmp_path):
    """The issue's reproducer: byte 2579 of Phantom's disc_00000.h5 set to 158 ('wrong B-tree
    signature') was a traceback in recompute, info and check."""
    src = shared_or_skip("disc_ieos3/disc_00000.h5")
    b = bytearray(src.read_bytes())
    b[2579] = 158
    bad = tmp_path / "disc_00000.h5"
    bad.write_bytes(bytes(b))
    (tmp_path / "disc.in").write_bytes((src.parent / "disc.in").read_bytes())
    before = sha(bad)
    line = assert_clean_failure(run(["recompute", bad]), bad)
    assert "corrupt" in line
    assert_clean_failure(run(["info", bad]), bad)
    chk = run(["check", bad])
    assert chk.returncode != 0 and "Traceback" not in chk.stdout + chk.stderr and bad.name in chk.stdout + chk.stderr
    assert sha(bad) == before and not list(tmp_path.glob("*.eos.h5"))


def _unopenable_header_entry(path: Path) -> str:
    """Change one byte of ``path`` so that a header entry is still listed but cannot be opened,
    while /particles stays readable (h5py's Group.items() then yields None for that entry); returns
    the entry's name."""
    raw = path.read_bytes()
    with h5py.File(path, "r") as f:
        end = min(f["particles/h"].id.get_offset(), f["particles/xyz"].id.get_offset())
        # the object headers of the header's entries first (h5o's addr), then every byte before the data
        addrs = [getattr(h5py.h5o.get_info(f["header"][k].id), "addr", None) for k in f["header"]
                 if k not in ("hfact", "massoftype")]
    first = [a + i for a in addrs if isinstance(a, int) for i in range(32)]
    for pos in first + list(range(0, end)):
        for value in (0xFF, 0x00, 0x7F):
            if raw[pos] == value:
                continue
            b = bytearray(raw)
            b[pos] = value
            path.write_bytes(bytes(b))
            try:
                with h5py.File(path, "r") as f:
                    g = f["header"]
                    keys = list(g.keys())
                    if "hfact" not in keys or "massoftype" not in keys:
                        continue
                    g["hfact"][()], g["massoftype"][()], f["particles/h"][()], f["particles/xyz"][()]
                    broken = []
                    for k in keys:
                        try:
                            g[k]
                        except Exception:  # noqa: BLE001
                            broken.append(k)
                    if len(broken) == 1 and broken[0] not in ("hfact", "massoftype"):
                        return broken[0]
            except Exception:  # noqa: BLE001 - this change broke more than one entry
                continue
    path.write_bytes(raw)
    pytest.skip("no single byte makes exactly one header entry unopenable")


def test_item01_a_header_value_that_cannot_be_read_is_an_error_not_a_default(tmp_path):
    """h5py's Group.items() maps an entry it cannot open to None: the reader skipped it, so a
    corrupt header value silently became Phantom's default (info and check said nothing; recompute
    failed only later, in the provenance hash, with a different message)."""
    src = tmp_path / "star_00000.h5"
    h5_twin(SAMPLES / "star_00000", src)
    (tmp_path / "star.in").write_bytes((SAMPLES / "star.in").read_bytes())
    key = _unopenable_header_entry(src)
    before = sha(src)
    for cmd in ("recompute", "info"):
        res = CliRunner().invoke(cli, [cmd, str(src)])
        assert res.exit_code == 1 and str(src) in res.output, (cmd, key, res.output)
        assert "cannot read the header" in res.output, (cmd, key, res.output)
        assert res.exception is None or isinstance(res.exception, SystemExit)
    assert sha(src) == before


# ------------------------------------------------------------------ 2. a (nearly) full disk
NO_SPACE_CHECKS = ("import phantomeos_cli.io.write_h5 as w, phantomeos_cli.io.write_native as n\n"
                   "w.check_free_space = n.check_free_space = lambda *a, **k: None\n"
                   "w.reserve_space = n.reserve_space = lambda *a, **k: False\n")


def _tmps(folder: Path) -> list:
    return [p.name for p in folder.iterdir() if p.name.endswith(".tmp")]


def test_item02_nearly_full_disk_writes_or_fails_in_one_line(star):
    """The issue's reproducer (tmpfs of 200k): a 42-line traceback, then a segfault (exit 139).  A
    1 MB tmpfs got past the old free-space estimate (8 bytes a value) and segfaulted too: chunked
    datasets take whole chunks (5.2 MB for this 3000-particle dump)."""
    for size in ("200k", "1m"):
        with tmpfs(size) as mnt:
            proc = run(["recompute", star, "-o", mnt / "o.h5"])
            assert proc.returncode in (0, 1), (size, proc.returncode, proc.stderr)  # 139 = segfault
            assert "Traceback" not in proc.stderr and not _tmps(mnt)
            if proc.returncode == 0:
                with h5py.File(mnt / "o.h5", "r") as f:
                    assert f["pressure"].shape == (3000,) and np.isfinite(f["pressure"][()]).all()
            else:
                assert_clean_failure(proc, mnt / "o.h5")
                assert not (mnt / "o.h5").exists()


@pytest.mark.parametrize("fmt", ["h5", "phantom"])
def test_item02_disk_filling_up_during_the_write_is_one_line_not_a_segfault(star, fmt):
    """With the free-space check and the reservation out of the way (another process fills the disk
    meanwhile, or a file system that does not preallocate), libhdf5 met 'No space left on device':
    a RuntimeError, then a segfault at exit (h5py issue 914).  Now libhdf5 never sees the failed
    write; the dump fails in one line, and the batch goes on in the same process."""
    from test_robustness import gas, header, write_native

    disc = star.parent / "disc_00000"
    small = write_native(star.parent / "small_00000", header(40), gas(40))
    (star.parent / "small.in").write_text("ieos = 2\nmu = 0.6\n")
    with tmpfs("64k") as mnt:
        proc = run(["recompute", disc, "-o", mnt / "o.h5", "--format", fmt], exe=patched_exe(NO_SPACE_CHECKS))
        line = assert_clean_failure(proc, mnt / "o.h5")
        assert "No space left on device" in line and not _tmps(mnt) and not (mnt / "o.h5").exists()
        if fmt == "h5":  # a batch: the large dump fails, the small one after it is written
            proc = run(["recompute", disc, small, "-j", "1", "-o", f"{mnt}/"], exe=patched_exe(NO_SPACE_CHECKS))
            assert proc.returncode == 1 and "Traceback" not in proc.stderr, proc.stderr
            assert "disc_00000.eos.h5: cannot write (No space left on device)" in proc.stderr
            assert "1 recomputed" in proc.stdout + proc.stderr and not _tmps(mnt)
            with h5py.File(mnt / "small_00000.eos.h5", "r") as f:
                assert f["temperature"].shape == (40,)


def test_item02_libhdf5_never_sees_a_failed_write(star, tmp_path, monkeypatch):
    """Without root (no tmpfs): the write fails part-way (ENOSPC from pwrite) in this very process;
    the error is one OutputError naming the output, nothing is left, and libhdf5 is still healthy
    (the next output in the same process is written and reads back)."""
    import phantomeos_cli.io.write_h5 as w
    from phantomeos_cli.errors import OutputError
    from phantomeos_cli.pipeline import recompute_to_file

    real, calls = os.pwrite, []

    def failing(fd, data, offset):
        calls.append(offset)
        if len(calls) > 3:
            raise OSError(28, "No space left on device")
        return real(fd, data, offset)

    monkeypatch.setattr(w.os, "pwrite", failing)
    with pytest.raises(OutputError, match="No space left on device") as e:
        recompute_to_file(star, tmp_path / "full.eos.h5", chunk=500)
    assert str(tmp_path / "full.eos.h5") in str(e.value) and not list(tmp_path.glob("*.eos.h5")) and not _tmps(tmp_path)
    monkeypatch.setattr(w.os, "pwrite", real)
    s = recompute_to_file(star, tmp_path / "ok.eos.h5", chunk=500)
    with h5py.File(tmp_path / "ok.eos.h5", "r") as f:
        assert f["pressure"].shape == (s.n,) == (3000,)


def test_item02_a_signal_inside_a_libhdf5_callback_is_raised_after_it(star, tmp_path, monkeypatch):
    """libhdf5 calls back into Python to write; a Ctrl-C raised there is held until libhdf5 has
    returned (raised inside the callback it would leave libhdf5 half-way), then stops the write."""
    import phantomeos_cli.io.write_h5 as w
    from phantomeos_cli.pipeline import recompute_to_file

    real, calls = os.pwrite, []

    def interrupted(fd, data, offset):
        calls.append(offset)
        if len(calls) == 4:
            raise KeyboardInterrupt
        return real(fd, data, offset)

    monkeypatch.setattr(w.os, "pwrite", interrupted)
    with pytest.raises(KeyboardInterrupt):
        recompute_to_file(star, tmp_path / "int.eos.h5", chunk=500)
    assert not list(tmp_path.glob("*.eos.h5")) and not _tmps(tmp_path)
    monkeypatch.setattr(w.os, "pwrite", real)
    recompute_to_file(star, tmp_path / "ok.eos.h5", chunk=500)
    with h5py.File(tmp_path / "ok.eos.h5", "r") as f:
        assert f["pressure"].shape == (3000,)


def test_item02_full_disk_names_the_file(star):
    """A 100% full disk printed 'Error: : Unable to ... create file' over two lines, no file name."""
    with tmpfs("200k") as mnt:
        fill(mnt)
        for fmt in ("h5", "phantom"):
            assert_clean_failure(run(["recompute", star, "-o", mnt / "o.h5", "--format", fmt]), mnt / "o.h5")
        assert sorted(p.name for p in mnt.iterdir()) == ["filler"]


def test_item02_history_and_sidecar_on_a_full_disk(star, monkeypatch):
    """The run summary and the --format phantom sidecar are small writes of their own: a full disk
    there was an OSError naming the temporary file; the history's stopped the batch."""
    from phantomeos_cli import batch
    from phantomeos_cli.errors import OutputError

    run_dir = copy_samples(star.parent / "run", "star.in")
    for i in range(3):
        (run_dir / f"star_0000{i}").write_bytes(star.read_bytes())

    def full(*a, **k):
        raise OutputError("phantom-eos-run.csv: cannot write (No space left on device)")

    monkeypatch.setattr(batch, "write_history", full)
    rep = batch.recompute_run([run_dir], jobs=1)
    assert len(rep.done) == 3 and not rep.failed
    assert any("run summary not updated" in w for w in rep.warnings)
    monkeypatch.undo()
    from phantomeos_cli.io import atomic

    def no_space(path, data, *a, **k):
        raise OutputError(f"{path}: cannot write (No space left on device); check the free space")

    monkeypatch.setattr(atomic, "write_file_atomically", no_space)
    rep = batch.recompute_run([run_dir], jobs=1, fmt="phantom", history=False)
    assert len(rep.failed) == 3 and all(e.endswith("check the free space") and ".eos.json" in e for _, e in rep.failed)
    assert not list(run_dir.glob("*.eos")) and not _tmps(run_dir)


# ------------------------------------------------------------------ 3. devices, FIFOs, sockets as -o
def test_item03_device_fifo_socket_targets_are_never_replaced(star, tmp_path):
    """As root, -o /dev/null was replaced by a regular file (os.replace): data loss.  The device
    here is a private node (the same major/minor as /dev/null) made in the test's folder: a build
    with the bug must not be able to take the machine's /dev/null with it."""
    targets = []
    dev = tmp_path / "null.h5"
    try:
        os.mknod(dev, 0o666 | stat.S_IFCHR, os.makedev(1, 3))
        targets.append((dev, "device"))
    except (PermissionError, AttributeError, OSError):
        pass  # not root: FIFOs and sockets still show it
    fifo = tmp_path / "fifo.h5"
    os.mkfifo(fifo)
    sock_path = tmp_path / "s.h5"
    sock = socket.socket(socket.AF_UNIX)
    sock.bind(str(sock_path))
    targets += [(fifo, "FIFO"), (sock_path, "socket")]
    try:
        for target, kind in targets:
            before = os.stat(target)
            for fmt in ("h5", "phantom"):
                line = assert_clean_failure(run(["recompute", star, "-o", target, "--format", fmt], timeout=60), target)
                assert kind in line
                after = os.stat(target)
                assert (after.st_mode, after.st_ino, after.st_rdev) == (before.st_mode, before.st_ino, before.st_rdev)
    finally:
        sock.close()


def test_item03_a_fifo_put_at_the_target_while_writing_is_not_replaced(star, tmp_path):
    """The target is checked again just before the rename (it was checked only before the work)."""
    from phantomeos_cli.errors import OutputError
    from phantomeos_cli.io.atomic import atomic_output

    target = tmp_path / "late.h5"
    with pytest.raises(OutputError, match="FIFO"):
        with atomic_output(target) as tmp:
            Path(tmp).write_bytes(b"x")
            os.mkfifo(target)
    assert stat.S_ISFIFO(os.stat(target).st_mode) and not _tmps(tmp_path)


# ------------------------------------------------------------------ 4. FIFOs as inputs
def test_item04_fifo_as_dump_or_infile_never_hangs(star, tmp_path):
    """A FIFO as the dump, as --infile, or named like the run's .in beside the dump hung forever in
    open() (recompute, info, check)."""
    fifo_dump = tmp_path / "pipe_00000"
    os.mkfifo(fifo_dump)
    fifo_in = tmp_path / "pipe.in"
    os.mkfifo(fifo_in)
    side = tmp_path / "side"
    side.mkdir()
    (side / "disc_00000").write_bytes((SAMPLES / "disc_00000").read_bytes())
    os.mkfifo(side / "disc.in")  # found by Phantom's naming
    for cmd in ("recompute", "info", "check", "plot"):
        for args, name in (([fifo_dump], fifo_dump), ([star, "--infile", fifo_in], fifo_in),
                           ([side / "disc_00000"], side / "disc.in")):
            try:
                proc = run([cmd, *args], timeout=60)
            except subprocess.TimeoutExpired:
                pytest.fail(f"{cmd} {args} hung")
            assert proc.returncode != 0 and "Traceback" not in proc.stdout + proc.stderr, (cmd, args, proc.stderr)
            assert "FIFO" in proc.stdout + proc.stderr and name.name in proc.stdout + proc.stderr, (cmd, proc.stderr)
            if cmd in ("recompute", "info"):
                assert_clean_failure(proc, name)


def test_item04_a_fifo_swapped_in_after_the_check_does_not_block(tmp_path):
    """Inputs are opened with O_NONBLOCK and checked again on the descriptor: a FIFO put in place of
    the dump between the check and the open is refused, not waited on (in a child process: a
    blocking open would hang the test run)."""
    fifo = tmp_path / "late_00000"
    os.mkfifo(fifo)
    code = ("import sys, importlib, phantomeos_cli.io.read as rd\n"
            "for m in ('phantomeos_cli.io.read', 'phantomeos_cli.io.files', 'phantomeos_cli.io.native'):\n"
            "    try:\n        mod = importlib.import_module(m)\n    except ImportError:\n        continue\n"
            "    mod.check_regular_file = lambda *a, **k: None\n"  # as if it was a regular file at the check
            "    mod._check_regular = lambda p: __import__('os').stat(p).st_size\n"
            "try:\n    rd.read_dump(sys.argv[1])\nexcept OSError as e:\n    print(e)\n")
    try:
        proc = subprocess.run([sys.executable, "-c", code, str(fifo)], capture_output=True, text=True, timeout=60)
    except subprocess.TimeoutExpired:
        pytest.fail("read_dump blocked on a FIFO")
    assert "FIFO" in proc.stdout and str(fifo) in proc.stdout, proc.stdout + proc.stderr


# ------------------------------------------------------------------ 5. OSErrors, broken pipes
def test_item05_failing_gzip_filter_fails_that_dump_only(tmp_path):
    """A corrupt gzip chunk of particles/h (h5py's OSError 'Can't read data') stopped the batch
    with no file name."""
    run_dir = tmp_path / "run"
    copy_samples(run_dir, "star.in")
    for i in range(3):
        h5_twin(SAMPLES / "star_00000", run_dir / f"star_{i:05d}.h5", compression="gzip")
    bad = run_dir / "star_00001.h5"
    with h5py.File(bad, "r") as f:
        ds = f["particles/h"]
        off = ds.id.get_chunk_info(1).byte_offset
    raw = bytearray(bad.read_bytes())
    raw[off + 10:off + 200] = b"\xff" * 190
    bad.write_bytes(bytes(raw))
    before = sha(bad)
    proc = run(["recompute", run_dir, "-j", "1"])
    assert proc.returncode == 1 and "Traceback" not in proc.stderr, proc.stderr
    err = [ln for ln in proc.stderr.splitlines() if ln.startswith("error:")]
    assert len(err) == 1 and "star_00001.h5" in err[0] and "particles/h" in err[0], proc.stderr
    assert "2 recomputed" in proc.stdout and "1 failed" in proc.stdout
    assert sorted(p.name for p in run_dir.glob("*.eos.h5")) == ["star_00000.eos.h5", "star_00002.eos.h5"]
    assert sha(bad) == before


def test_item05_an_oserror_inside_a_batch_names_the_dump_and_the_batch_goes_on(star, monkeypatch):
    from phantomeos_cli import batch
    from phantomeos_cli.io import native

    real = native.read_bytes

    def eio(path, *a, **k):
        if Path(path).name == "star_00001":
            raise OSError(5, "Input/output error")
        return real(path, *a, **k)

    run_dir = star.parent
    for i in (1, 2):
        (run_dir / f"star_0000{i}").write_bytes(star.read_bytes())
    monkeypatch.setattr(native, "read_bytes", eio)
    rep = batch.recompute_run([run_dir / f"star_0000{i}" for i in range(3)], jobs=1, infile=run_dir / "star.in")
    assert rep.done == ["star_00000", "star_00002"]
    (name, error), = rep.failed
    assert name == "star_00001" and "star_00001" in error and "Input/output error" in error


def test_item05_recompute_into_a_closed_pipe_finishes_every_dump(tmp_path):
    """`phantom-eos recompute RUN | head -1` stopped after 2 of 40 dumps."""
    run_dir = tmp_path / "run"
    copy_samples(run_dir, "star.in")
    for i in range(12):
        (run_dir / f"star_{i:05d}").write_bytes((SAMPLES / "star_00000").read_bytes())
    proc = subprocess.Popen(EXE + ["recompute", str(run_dir), "-j", "1"], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE)
    first = proc.stdout.readline()
    proc.stdout.close()  # what head -1 does
    try:
        _, err = proc.communicate(timeout=120)
    except subprocess.TimeoutExpired:
        proc.kill()
        pytest.fail("the run hung after its stdout closed")
    err = err.decode()
    assert first.startswith(b"star_00000") and proc.returncode == 0, err
    assert "Traceback" not in err and "Broken pipe" not in err
    assert len(list(run_dir.glob("*.eos.h5"))) == 12


def test_item05_info_into_a_closed_pipe_is_quiet(star):
    """`phantom-eos info DUMP | head -3` printed 'Error: : Broken pipe' and exited 1."""
    r = subprocess.run(f"{sys.executable} -c 'import sys; from phantomeos_cli.cli import main; sys.exit(main())' "
                       f"info {star} | head -3; exit ${{PIPESTATUS[0]}}", shell=True, executable="/bin/bash",
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and r.stderr == "" and len(r.stdout.splitlines()) == 3, (r.returncode, r.stderr)


# ------------------------------------------------------------------ 6. Ctrl-C, SIGTERM, SIGKILL
SWALLOWED_CTRL_C = '''
import os, signal
import phantomeos_cli.batch as b
real = b.process_dump
count = []
class Finalizer:
    def __del__(self):  # Python ignores exceptions raised here ('Exception ignored in: ...')
        os.kill(os.getpid(), signal.SIGINT)
        for _ in range(1000):
            pass
def process_dump(task):
    out = real(task)
    count.append(1)
    if len(count) == 2:
        f = Finalizer()
        del f
    return out
b.process_dump = process_dump
'''


def test_item06_ctrl_c_swallowed_inside_a_finalizer_still_stops_the_batch(tmp_path):
    """A Ctrl-C that landed inside a __del__ / weakref callback (h5py's WeakValueDictionary) was
    printed as 'Exception ignored' and lost: the batch went on and exited 0."""
    run_dir = tmp_path / "run"
    copy_samples(run_dir, "star.in")
    for i in range(6):
        (run_dir / f"star_{i:05d}").write_bytes((SAMPLES / "star_00000").read_bytes())
    proc = run(["recompute", run_dir, "-j", "1"], exe=patched_exe(SWALLOWED_CTRL_C))
    assert proc.returncode == 130, (proc.returncode, proc.stderr)
    assert "stopped by SIGINT" in proc.stderr and "Traceback" not in proc.stderr
    assert len(list(run_dir.glob("*.eos.h5"))) == 2 and not _tmps(run_dir)


def _big_dump(folder: Path, n: int = 400_000) -> Path:
    import shutil

    from test_robustness import header, write_native

    rng = np.random.default_rng(1)
    parts = {"x": rng.normal(size=n), "y": rng.normal(size=n), "z": rng.normal(size=n),
             "h": rng.uniform(0.1, 0.2, n).astype(np.float32), "u": rng.uniform(1, 2, n)}
    folder.mkdir(parents=True, exist_ok=True)
    p = write_native(folder / "big_00000", header(n, massoftype=[1e-6] + [0.0] * 7), parts)
    for i in range(1, 6):
        shutil.copy(p, folder / f"big_{i:05d}")
    (folder / "big.in").write_text("ieos = 2\nmu = 0.6\n")
    return folder


@pytest.mark.parametrize("jobs,group", [("1", False), ("2", False), ("2", True)])
def test_item06_sigterm_while_a_temporary_file_is_open_leaves_none(tmp_path, jobs, group):
    """SIGTERM mid-write (to the main process, or to the whole process group as `timeout` and
    service managers send it) left .NAME.eos.h5.XXXXXXXX.tmp files of 25-31 MB behind."""
    run_dir = _big_dump(tmp_path / "run")
    out = tmp_path / "out"
    proc = subprocess.Popen(EXE + ["recompute", str(run_dir), "-o", f"{out}/", "-j", jobs, "--chunk", "20000",
                                   "--quiet"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            start_new_session=group)
    deadline = time.time() + 120
    while time.time() < deadline and not (out.is_dir() and _tmps(out)):
        time.sleep(0.005)
    assert out.is_dir() and _tmps(out), "no temporary file seen"
    if group:
        os.killpg(proc.pid, signal.SIGTERM)
    else:
        proc.send_signal(signal.SIGTERM)
    try:
        _, err = proc.communicate(timeout=120)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL) if group else proc.kill()
        proc.communicate()
        pytest.fail("the run hung after SIGTERM")
    assert proc.returncode == 143, (proc.returncode, err)
    assert "Traceback" not in err and not _tmps(out), (err, _tmps(out))
    for p in out.glob("*.eos.h5"):
        with h5py.File(p, "r") as f:
            assert f["pressure"].shape == (400_000,)


def test_item06_sigkill_leftovers_are_removed_a_day_later_and_said(star):
    """A SIGKILLed run's temporaries stayed forever; the next run removes ours older than a day
    (younger ones may belong to a run still going) and says so."""
    run_dir = star.parent
    old = run_dir / ".star_00000.eos.h5.phantom-eos-AbCd1234.tmp"
    young = run_dir / ".star_00000.eos.h5.phantom-eos-ZyXw9876.tmp"
    other = run_dir / ".notes.txt.swp"
    for p in (old, young, other):
        p.write_bytes(b"\0" * 1000)
    two_days = time.time() - 2 * 86400
    os.utime(old, (two_days, two_days))
    os.utime(other, (two_days, two_days))
    proc = run(["recompute", star])
    assert proc.returncode == 0, proc.stderr
    assert "removed 1 stale temporary file(s)" in proc.stderr
    assert not old.exists() and young.exists() and other.exists()


# ------------------------------------------------------------------ 7. a trailing slash
def test_item07_trailing_slash_means_a_folder(star, tmp_path):
    """`-o newdir/` wrote a file called newdir and exited 0 (the slash was lost); in Python too."""
    from phantomeos_cli.errors import OutputError
    from phantomeos_cli.io.write_h5 import write_h5
    from phantomeos_cli.pipeline import recompute_dump, recompute_to_file

    for fmt, suffix in (("h5", ".eos.h5"), ("phantom", ".eos")):
        new = tmp_path / f"new_{fmt}"
        proc = run(["recompute", star, "-o", f"{new}/", "--format", fmt])
        assert proc.returncode == 0, proc.stderr
        assert new.is_dir() and (new / f"star_00000{suffix}").is_file()
    api = tmp_path / "api"
    with pytest.raises(OutputError, match="does not exist"):
        recompute_to_file(star, f"{api}/")
    assert not api.exists()
    api.mkdir()
    recompute_to_file(star, f"{api}/")
    write_h5(recompute_dump(star), f"{api}/")
    assert [p.name for p in api.iterdir()] == ["star_00000.eos.h5"]


# ------------------------------------------------------------------ 8. h = NaN / inf
def _with_h(star: Path, tmp_path: Path, value, n: int = 1024, name: str = "hbad") -> Path:
    from phantomeos_cli.io.native import scan

    lay = scan(star)
    rec = next(r for r in lay.mpi_blocks[0].kinds[0].arrays if r.tag == "h")
    raw = bytearray(star.read_bytes())
    raw[rec.offset + 400:rec.offset + 400 + 4 * n] = np.full(n, value, np.float32).tobytes()
    out = tmp_path / f"{name}_00000"
    out.write_bytes(bytes(raw))
    (tmp_path / f"{name}.in").write_bytes((SAMPLES / "star.in").read_bytes())
    return out


@pytest.mark.parametrize("value", [np.nan, np.inf])
def test_item08_nonfinite_h_is_kept_flagged_and_fails_strict(star, tmp_path, value):
    """h = NaN particles were dropped silently (Phantom drops only h <= 0); h = inf gave rho = 0 and
    P = 0 unflagged; `check --strict` said OK (its exit status was lost by the entry point)."""
    bad = _with_h(star, tmp_path, value, name="hnan" if np.isnan(value) else "hinf")
    proc = run(["recompute", bad])
    assert proc.returncode == 0 and "1024 particle(s): h is NaN or inf" in proc.stderr, proc.stderr
    with h5py.File(tmp_path / f"{bad.name}.eos.h5", "r") as f:
        p, idx = f["pressure"][()], f["index"][()]
        assert p.shape == (3000,) and np.isnan(p).sum() == 1024 and np.isnan(f["temperature"][()]).sum() == 1024
        assert np.array_equal(idx, np.arange(1, 3001))
    assert_clean_failure(run(["recompute", bad, "--strict", "-o", tmp_path / "s.h5"]), bad)
    chk = run(["check", bad, "--strict"])
    assert chk.returncode == 1 and "Traceback" not in chk.stderr, (chk.returncode, chk.stdout)


def test_item08_h_zero_block_is_counted_in_the_summary(star, tmp_path):
    """Zeroing 4 KiB of h dropped 1,023 of 5,000 particles with nothing said (h <= 0 is Phantom's
    accreted/dead marker, so they stay out, but the line now says how many of the file's)."""
    bad = _with_h(star, tmp_path, 0.0, name="hzero")
    proc = run(["recompute", bad])
    assert proc.returncode == 0 and "1976 of 3000" in proc.stdout, proc.stdout


# ------------------------------------------------------------------ 9. trailing bytes, counts
def test_item09_trailing_bytes_warned_and_never_copied(star, tmp_path):
    """A 2 GiB sparse tail was accepted silently and copied by --format phantom into a 2 GiB file."""
    tail = tmp_path / "tail_00000"
    tail.write_bytes(star.read_bytes())
    with open(tail, "r+b") as fh:
        fh.truncate(star.stat().st_size + (2 << 30))
    (tmp_path / "tail.in").write_bytes((SAMPLES / "star.in").read_bytes())
    proc = run(["recompute", tail, "--format", "phantom"])
    assert proc.returncode == 0 and "2147483648 bytes after the last record" in proc.stderr, proc.stderr
    clean = run(["recompute", star, "--format", "phantom"])
    assert clean.returncode == 0
    assert (tmp_path / "tail_00000.eos").stat().st_size == (tmp_path / "star_00000.eos").stat().st_size
    assert (tmp_path / "tail_00000.eos").read_bytes() == (tmp_path / "star_00000.eos").read_bytes()


def test_item09_header_particle_count_checked_against_the_blocks(tmp_path):
    from test_robustness import gas, header, write_native

    p = write_native(tmp_path / "count_00000", header(40, nparttot=41), gas(40))
    line = assert_clean_failure(run(["recompute", p, "--infile", SAMPLES / "star.in"]), p)
    assert "nparttot = 41" in line and "40 particles" in line


# ------------------------------------------------------------------ 10. compute() flags
def test_item10_the_issues_examples_are_flagged():
    """compute(9, [1e14, -1.0]) gave [1.5e32 nan] and no flag; the others gave NaN or inf unflagged."""
    from test_robustness import HDR, UNITS

    import phantomeos_cli as pe
    from phantomeos_cli.errors import StrictModeError

    r = pe.compute(9, [1e14, -1.0])
    assert np.isfinite(r["pressure"][0]) and all(np.isnan(v[1]) for v in r.values())
    assert list(r.flags.values()) == [1] and "rho < 0" in next(iter(r.flags))
    with pytest.raises(StrictModeError):
        pe.compute(9, [1e14, -1.0], strict=True)
    examples = [(23, [1e-301, 1e-300], {"u": [1.0, 1.0]}), (8, [1e300, 1e308], {}), (9, [1e300, 1e308], {}),
                (12, [1e300, 1e308], {"u": [1.0, 1.0]}), (23, [1e300, 1e308], {"u": [1.0, 1.0]}),
                (2, [1.0, 1.0], {"u": [1.8e308, 1e308]})]
    for ieos, rho, kw in examples:
        with np.errstate(all="ignore"):
            r = pe.compute(ieos, rho, header=HDR, units=UNITS, **kw)
        bad = np.zeros(2, bool)
        for v in r.values():
            bad |= ~np.isfinite(v)
        assert bad.any() and sum(r.flags.values()) >= bad.sum(), (ieos, dict(r), r.flags)


def _inputs(model, rho, rng, tables):
    n = rho.size
    kw = {"tables": tables}
    inputs = model.needs | model.optional
    if "u" in inputs:
        kw["u"] = _extreme(rng, n)
    if "xyz" in inputs:
        kw["xyz"] = np.column_stack([_extreme(rng, n) for _ in range(3)])
    if "sinks" in inputs:
        kw["sinks"] = np.array([[0.5, 0, 0, 1.0], [-1, 0, 0, 0.5]])
    if "temperature" in inputs:
        kw["temperature"] = _extreme(rng, n)
    return kw


SPECIAL = np.array([0.0, -0.0, -1.0, -1e300, 1e-320, 5e-324, 1e-300, 1e300, 1.8e308, np.inf, -np.inf, np.nan, 1.0])


def _extreme(rng, n):
    x = 10.0 ** rng.uniform(-330, 308.2, n) * rng.choice([1.0, 1.0, 1.0, -1.0], n)
    m = rng.random(n) < 0.3
    x[m] = rng.choice(SPECIAL, int(m.sum()))
    return x


def _all_ieos():
    from phantomeos_cli.eos import supported

    return supported()


@pytest.mark.parametrize("ieos", _all_ieos())
def test_item10_every_nonfinite_output_is_flagged_and_rho_le_0_the_same_for_every_eos(ieos, synthetic_tables):
    """Random mixes of extreme inputs (1e-330..1.8e308, negatives, 0, denormals, inf, NaN): every
    particle with a NaN or inf output is counted under some flag; rho < 0 gives NaN in every output
    and rho = 0 is flagged, for every EOS (ieos 1, 2, 3, 6, 8, 9, 14, 23 gave finite negative P
    unflagged; ieos 23 with rho <= 1e-300, ieos 8/9/12/23 with rho >= 1e300 and ieos 2 with
    u = 1.8e308 gave NaN/inf unflagged); --strict (compute(strict=True)) fails on any of them."""
    from test_robustness import HDR, UNITS

    import phantomeos_cli as pe
    from phantomeos_cli.eos import get_model
    from phantomeos_cli.errors import StrictModeError

    model = get_model(ieos)
    rng = np.random.default_rng(ieos)
    rho = _extreme(rng, 4000)
    kw = _inputs(model, rho, rng, synthetic_tables)
    with np.errstate(all="ignore"):
        r = pe.compute(ieos, rho, header=HDR, units=UNITS, **kw)
    nonfinite = np.zeros(rho.size, bool)
    for v in r.values():
        nonfinite |= ~np.isfinite(v)
    assert sum(r.flags.values()) >= nonfinite.sum(), (r.flags, nonfinite.sum())  # counts: what --strict sees
    assert all(np.isnan(v[rho < 0]).all() for v in r.values())
    flagged = np.zeros(rho.size, bool)
    for m in r.flag_masks.values():
        flagged |= m
    nonfinite = np.zeros(rho.size, bool)
    for v in r.values():
        nonfinite |= ~np.isfinite(v)
    assert not (nonfinite & ~flagged).any(), np.flatnonzero(nonfinite & ~flagged)[:5]
    assert all(np.isnan(v[rho < 0]).all() for v in r.values())
    assert flagged[rho <= 0].all()
    assert sum(r.flags.values()) >= flagged.sum() > 0
    with pytest.raises(StrictModeError), np.errstate(all="ignore"):
        pe.compute(ieos, rho, header=HDR, units=UNITS, strict=True, **kw)


def test_item10_a_million_particle_mix_on_two_threads(monkeypatch):
    """In mixes of 1e6 particles fewer were flagged than were non-finite (ieos 9: 2,729 vs 5,490)."""
    from test_robustness import HDR, UNITS

    import phantomeos_cli as pe

    monkeypatch.setenv("PHANTOM_EOS_THREADS", "2")
    rng = np.random.default_rng(9)
    rho = _extreme(rng, 1_000_000)
    with np.errstate(all="ignore"):
        r = pe.compute(9, rho, header=HDR, units=UNITS)
    nonfinite = np.zeros(rho.size, bool)
    for v in r.values():
        nonfinite |= ~np.isfinite(v)
    assert sum(r.flags.values()) >= nonfinite.sum() > 1000, (r.flags, nonfinite.sum())
    flagged = np.zeros(rho.size, bool)
    for m in r.flag_masks.values():
        flagged |= m
    nonfinite = np.zeros(rho.size, bool)
    for v in r.values():
        nonfinite |= ~np.isfinite(v)
    assert nonfinite.sum() > 1000 and not (nonfinite & ~flagged).any()
    assert sum(r.flags.values()) == flagged.sum()


@pytest.fixture(scope="module")
def synthetic_tables(tmp_path_factory):
    from phantomeos_cli.testing import helmholtz_tables, lombardi_tables, mesa_tables, shen_tables

    d = tmp_path_factory.mktemp("tables")
    helmholtz_tables.write_helm_table(d)
    mesa_tables.write_uniform_tables(d)
    shen_tables.write_shen_table(d)
    lombardi_tables.write_lombardi_table(d)
    return d


# ------------------------------------------------------------------ 11. odd names, out of memory
def test_item11_newline_in_a_file_name_is_one_line(tmp_path):
    """A newline in a file name gave a two-line error (recompute even cut it at the newline)."""
    odd = tmp_path / "new\nline_00000"
    odd.write_bytes((SAMPLES / "star_00000").read_bytes()[:5000])
    for cmd in ("recompute", "info"):
        line = assert_clean_failure(run([cmd, odd]))
        assert "new\\nline_00000" in line and "truncated" in line, line
    line = assert_clean_failure(run(["recompute", SAMPLES / "star_00000", "--infile", tmp_path / "a\nb.in"]))
    assert "a\\nb.in" in line


OOM = ("import phantomeos_cli.pipeline as p\n"
       "def boom(self, *a, **k):\n    raise MemoryError()\n"
       "p.Plan.evaluate = boom\n")


def test_item11_out_of_memory_names_the_dump(star, tmp_path):
    """The out-of-memory message named no file and said 'process fewer dumps' for a single dump."""
    line = assert_clean_failure(run(["recompute", star, "-o", tmp_path / "o.h5"], exe=patched_exe(OOM)), star)
    assert "out of memory" in line and "fewer dumps" not in line
    info_oom = ("import phantomeos_cli.io.read as r\n"
                "def boom(*a, **k):\n    raise MemoryError()\n"
                "r.read_dump = boom\n")
    line = assert_clean_failure(run(["info", star], exe=patched_exe(info_oom)), star)
    assert "out of memory" in line and "fewer dumps" not in line


# ------------------------------------------------------------------ the top-level guard
def test_unexpected_exception_is_one_internal_error_line_and_debug_shows_it(star):
    bug = "import phantomeos_cli.batch as b\nb.summary_line = lambda s: 1 / 0\n"
    line = assert_clean_failure(run(["recompute", star, "-o", star.parent / "o.h5"], exe=patched_exe(bug)))
    assert "internal error, please report" in line and "ZeroDivisionError" in line
    dbg = run(["recompute", star, "-o", star.parent / "o2.h5", "--debug"], exe=patched_exe(bug))
    assert dbg.returncode == 1 and "Traceback" in dbg.stderr and "ZeroDivisionError" in dbg.stderr


def test_exit_status_set_by_a_command_reaches_the_shell(star, tmp_path):
    """`check` sets 1 for an unreadable dump: the entry point (click without standalone mode)
    returned it and then exited 0."""
    trunc = tmp_path / "trunc_00000"
    trunc.write_bytes(star.read_bytes()[:5000])
    proc = run(["check", trunc])
    assert proc.returncode != 0 and "Traceback" not in proc.stderr, (proc.returncode, proc.stdout)
