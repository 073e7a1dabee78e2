"""A whole run (issue 9): discovery, resumable batches, -j processes, interruption, the run history,
and the same outputs from a dask.distributed LocalCluster."""
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest
from click.testing import CliRunner

from phantomeos_cli.batch import HISTORY_COLUMNS, HISTORY_NAME, find_dumps, read_history, recompute_run
from phantomeos_cli.cli import cli
from phantomeos_cli.io.read import read_dump
from phantomeos_cli.pipeline import recompute_dump

SAMPLES = Path(__file__).resolve().parents[1] / "sample_dumps"
EXE = [sys.executable, "-c", "import sys; from phantomeos_cli.cli import main; sys.exit(main())"]


def _h5_twin(native: Path, target: Path) -> Path:
    """An HDF5 twin of a native sample in phantom2hdf5's current layout (h, xyz, u as stored)."""
    from test_hdf5_reader import write_current_layout

    d = read_dump(native)
    xyz = np.column_stack([d.column(c) for c in "xyz"])
    extra = {"u": d.column("u")} if d.has("u") else {}
    hdr = {k: v for k, v in d.header.items() if k in ("ieos", "gamma", "RK2", "time")}
    return write_current_layout(target, xyz=xyz, h=d.column("h"), particles=extra, massoftype=d.massoftype(),
                                npartoftype=[d.n], **hdr)


def _run_folder(tmp_path: Path, n: int = 5) -> Path:
    """star_00000..: copies of the star sample as a run, plus the traps a real run folder has."""
    run = tmp_path / "run"
    run.mkdir()
    for i in range(n):
        shutil.copy(SAMPLES / "star_00000", run / f"star_{i:05d}")
    shutil.copy(SAMPLES / "star.in", run / "star.in")
    (run / "star01.ev").write_text("# time ekin\n0 1\n")
    (run / "star01.log").write_text("log\n")
    (run / "notes.txt").write_text("hi\n")
    return run


def _datasets(path: Path) -> dict:
    with h5py.File(path, "r") as f:
        return {k: f[k][()] for k in f if isinstance(f[k], h5py.Dataset)}  # not the SWIFT groups


def test_find_dumps_orders_by_number_and_prefers_native_over_twin(tmp_path):
    run = _run_folder(tmp_path, 3)
    shutil.copy(SAMPLES / "star_00000", run / "star_00010")
    _h5_twin(SAMPLES / "star_00000", run / "star_00002.h5")  # twin of a native dump: left out
    _h5_twin(SAMPLES / "star_00000", run / "star_00011.h5")  # no native dump: taken
    (run / "star_00001.eos.h5").write_bytes(b"not ours to read")  # an output, never a dump
    found = find_dumps(run)
    assert [p.name for p in found.dumps] == ["star_00000", "star_00001", "star_00002", "star_00010", "star_00011.h5"]
    assert found.twins_skipped == ["star_00002.h5"]


def test_h5_input_gives_name_eos_h5(tmp_path):
    twin = _h5_twin(SAMPLES / "star_00000", tmp_path / "star_00007.h5")
    shutil.copy(SAMPLES / "star.in", tmp_path / "star.in")
    rep = recompute_run([twin], jobs=1)
    assert rep.done == ["star_00007.h5"] and (tmp_path / "star_00007.eos.h5").is_file()
    assert not (tmp_path / "star_00007.h5.eos.h5").exists()


def test_output_file_with_several_dumps_is_an_error(tmp_path):
    run = _run_folder(tmp_path, 2)
    target = tmp_path / "out.h5"
    target.write_text("x")
    res = CliRunner().invoke(cli, ["recompute", str(run), "-o", str(target)])
    assert res.exit_code == 1 and "need an output folder" in res.output
    assert target.read_text() == "x"


def test_resumable_skip_redo_force(tmp_path):
    run = _run_folder(tmp_path, 3)
    first = recompute_run([run], jobs=1)
    assert len(first.done) == 3 and not first.skipped
    again = recompute_run([run], jobs=1)
    assert again.skipped == ["star_00000", "star_00001", "star_00002"] and not again.done
    # a changed dump (mtime) and a changed option are redone
    os.utime(run / "star_00001", ns=(time.time_ns(), time.time_ns() + 10**9))
    changed = recompute_run([run], jobs=1)
    assert changed.done == ["star_00001"] and len(changed.skipped) == 2
    other = recompute_run([run], jobs=1, overrides={"mu": "0.7"})
    assert len(other.done) == 3
    forced = recompute_run([run], jobs=1, overrides={"mu": "0.7"}, force=True)
    assert len(forced.done) == 3
    # a changed .in file is a changed input
    inf = run / "star.in"
    inf.write_text(inf.read_text().replace("mu =", "mu = 0.61 ! was\n#mu =", 1))
    assert len(recompute_run([run], jobs=1, overrides={"mu": "0.7"}).done) == 3


def test_bad_dumps_never_stop_the_batch(tmp_path):
    run = _run_folder(tmp_path, 3)
    raw = (SAMPLES / "star_00000").read_bytes()
    (run / "star_00005").write_bytes(raw[: len(raw) // 2])  # truncated
    (run / "star_00006").write_text("this is text named like a dump\n")  # a non-dump
    res = CliRunner().invoke(cli, ["recompute", str(run), "-j", "1"])
    assert res.exit_code == 1
    out = res.output
    assert "2 of 5 dumps failed (star_00005, star_00006)" in out
    assert out.count("error: ") == 2 and "Traceback" not in out
    assert sorted(p.name for p in run.glob("*.eos.h5")) == ["star_00000.eos.h5", "star_00001.eos.h5",
                                                             "star_00002.eos.h5"]


def test_parallel_equals_serial_and_history(tmp_path):
    run = _run_folder(tmp_path, 4)
    serial = tmp_path / "serial"
    parallel = tmp_path / "parallel"
    r1 = recompute_run([run], serial, jobs=1)
    r2 = recompute_run([run], parallel, jobs=2)
    assert len(r1.done) == len(r2.done) == 4
    for name in ("star_00000.eos.h5", "star_00003.eos.h5"):
        a, b = _datasets(serial / name), _datasets(parallel / name)
        assert list(a) == list(b)
        for k in a:
            np.testing.assert_array_equal(a[k], b[k], err_msg=k)
    assert (serial / HISTORY_NAME).read_text() == (parallel / HISTORY_NAME).read_text()
    rows = read_history(serial / HISTORY_NAME)
    assert [r["dump"] for r in rows] == [f"star_{i:05d}" for i in range(4)]
    assert list(rows[0]) == list(HISTORY_COLUMNS)
    # the statistics against a direct computation
    dr = recompute_dump(run / "star_00000")
    t = dr.result["temperature"]
    m = dr.mass
    r = rows[0]
    assert r["n"] == t.size and r["T_min"] == t.min() and r["T_max"] == t.max()
    assert r["T_median"] == pytest.approx(np.sort(t)[(t.size - 1) // 2], rel=2 ** -9)
    assert r["T_mean_mw"] == pytest.approx(np.sum(m * t) / np.sum(m), rel=1e-12)
    assert r["time_unit"] == "hr" and r["time_code"] == 0.0


def test_plain_lines_quiet_and_warnings_said_once(tmp_path):
    run = _run_folder(tmp_path, 3)
    (run / "star.in").unlink()  # every dump then warns 'no .in file found'
    res = CliRunner().invoke(cli, ["recompute", str(run), "-j", "1"])
    assert res.exit_code == 0, res.output
    lines = res.output.splitlines()
    assert sum("no .in file found" in x for x in lines) == 1 and "(3 dumps)" in res.output
    assert sum(x.startswith("star_0000") and "->" in x for x in lines) == 3
    quiet = CliRunner().invoke(cli, ["recompute", str(run), "-j", "1", "--quiet", "--force"])
    assert quiet.exit_code == 0 and not any("->" in x for x in quiet.output.splitlines())


def _big_run(tmp_path: Path, n_dumps: int = 10, n: int = 200_000) -> Path:
    import pandas as pd
    import sarracen

    run = tmp_path / "big"
    run.mkdir()
    rng = np.random.default_rng(3)
    df = pd.DataFrame({"x": rng.normal(size=n), "y": rng.normal(size=n), "z": rng.normal(size=n),
                       "h": rng.uniform(0.1, 0.2, n).astype(np.float32), "u": rng.uniform(1, 2, n)})
    params = {"massoftype": 1e-6, "hfact": 1.2, "ieos": np.int32(2), "gamma": 5 / 3, "RK2": 0.0,
              "udist": 6.9595e10, "umass": 1.9891e33, "utime": 1593.0, "umagfd": 1.0, "time": 0.0}
    sarracen.write_phantom(str(run / "big_00000"), sarracen.SarracenDataFrame(df, params=params))
    for i in range(1, n_dumps):
        shutil.copy(run / "big_00000", run / f"big_{i:05d}")
    (run / "big.in").write_text("ieos = 2\nmu = 0.6\n")
    return run


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_interrupted_batch_leaves_nothing_partial_and_resumes(tmp_path, sig):
    run = _big_run(tmp_path)
    clean = tmp_path / "clean"
    subprocess.run(EXE + ["recompute", str(run), "-o", str(clean), "-j", "1", "--quiet"], check=True,
                   capture_output=True)
    out = tmp_path / "out"
    proc = subprocess.Popen(EXE + ["recompute", str(run), "-o", str(out), "-j", "2", "--quiet"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.time() + 60
    while time.time() < deadline and not (out.is_dir() and list(out.glob("*.eos.h5"))):
        time.sleep(0.02)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == (130 if sig == signal.SIGINT else 143), err
    assert "stopped by" in err and "left" in err and "Traceback" not in err
    assert not [p for p in out.iterdir() if p.name.endswith(".tmp")]
    done_before = sorted(p.name for p in out.glob("*.eos.h5"))
    assert 0 < len(done_before) < 10
    for p in out.glob("*.eos.h5"):  # what is there is complete
        with h5py.File(p, "r") as f:
            assert f["pressure"].shape == (200_000,) and "provenance" in f.attrs
    res = subprocess.run(EXE + ["recompute", str(run), "-o", str(out), "-j", "2", "--quiet"], capture_output=True,
                         text=True)
    assert res.returncode == 0, res.stderr
    assert f"{len(done_before)} up to date" in res.stderr
    for name in (f"big_{i:05d}.eos.h5" for i in range(10)):
        a, b = _datasets(clean / name), _datasets(out / name)
        for k in a:
            np.testing.assert_array_equal(a[k], b[k], err_msg=f"{name}/{k}")
    assert (clean / HISTORY_NAME).read_text() == (out / HISTORY_NAME).read_text()


def test_dask_local_cluster_equals_local_path(tmp_path):
    distributed = pytest.importorskip("distributed")
    run = _run_folder(tmp_path, 3)
    (run / "star_00004").write_bytes(b"\x00" * 7)  # one bad dump among good ones
    local = tmp_path / "local"
    recompute_run([run], local, jobs=1)
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                       host="127.0.0.1")
    try:
        out = tmp_path / "dask"
        rep = recompute_run([run], out, scheduler=cluster.scheduler_address)
    finally:
        cluster.close()
    assert sorted(rep.done) == ["star_00000", "star_00001", "star_00002"]
    assert [n for n, _ in rep.failed] == ["star_00004"] and "star_00004" in rep.failed[0][1]
    for i in range(3):
        a, b = _datasets(local / f"star_{i:05d}.eos.h5"), _datasets(out / f"star_{i:05d}.eos.h5")
        for k in a:
            np.testing.assert_array_equal(a[k], b[k], err_msg=k)
    assert (local / HISTORY_NAME).read_text() == (out / HISTORY_NAME).read_text()


def test_phantom_format_batches_resume_too(tmp_path):
    run = _run_folder(tmp_path, 2)
    assert len(recompute_run([run], jobs=1, fmt="phantom").done) == 2
    again = recompute_run([run], jobs=1, fmt="phantom")
    assert again.skipped == ["star_00000", "star_00001"]
    assert len(read_history(run / HISTORY_NAME)) == 2


def test_history_plot_from_the_run_summary_equals_recomputing(tmp_path):
    from phantomeos_cli.analysis.plots import history_table

    run = _run_folder(tmp_path, 3)
    recompute_run([run], jobs=1)
    from_csv = history_table([run / HISTORY_NAME])["rows"]
    computed = history_table(sorted(run.glob("star_0000?")))["rows"]
    assert [r["dump"] for r in from_csv] == [r["dump"] for r in computed]
    for a, b in zip(from_csv, computed):
        for k in ("min", "p16", "median", "p84", "max", "mean_mass_weighted", "time", "n"):
            assert a[k] == b[k], k
    assert from_csv[0]["units"].utime == computed[0]["units"].utime
    res = CliRunner().invoke(cli, ["plot", str(run / HISTORY_NAME), "--kind", "history", "-o", str(tmp_path / "h.png"),
                                   "--size", "300x240", "--dpi", "50"])
    assert res.exit_code == 0 and "[hr]" in res.output


def test_recompute_run_from_an_unguarded_script_and_from_stdin(tmp_path):
    """Worker processes import the caller's __main__ unless told not to: a script calling recompute_run
    without `if __name__ == "__main__":` (or code read from stdin) used to kill every worker."""

    run = tmp_path / "run"
    run.mkdir()
    for i in range(2):
        shutil.copy(SAMPLES / "star_00000", run / f"star_0000{i}")
    shutil.copy(SAMPLES / "star.in", run / "star.in")
    code = ("import phantomeos_cli as pe\n"
            "r = pe.recompute_run('run', 'OUT', jobs=2)\n"
            "print('done', len(r.done), 'failed', len(r.failed))\n")
    script = tmp_path / "unguarded.py"
    script.write_text(code.replace("OUT", "out_script"))
    res = subprocess.run([sys.executable, str(script)], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert res.returncode == 0 and "done 2 failed 0" in res.stdout, res.stdout + res.stderr
    res = subprocess.run([sys.executable, "-"], input=code.replace("OUT", "out_stdin"), cwd=tmp_path,
                         capture_output=True, text=True, timeout=300)
    assert res.returncode == 0 and "done 2 failed 0" in res.stdout, res.stdout + res.stderr
    for out in ("out_script", "out_stdin"):
        assert sorted(p.name for p in (tmp_path / out).glob("*.eos.h5")) == ["star_00000.eos.h5", "star_00001.eos.h5"]


def test_the_worker_returns_a_typed_outcome_and_scans_the_dump_once(tmp_path, monkeypatch):
    """issue 18: process_dump gives a DumpOutcome (data, no terminal text), and the provenance hashes
    the header through the layout plan() scanned (the dump was scanned twice)."""
    from phantomeos_cli import batch
    from phantomeos_cli.io import native

    shutil.copy(SAMPLES / "star_00000", tmp_path / "star_00000")
    shutil.copy(SAMPLES / "star.in", tmp_path / "star.in")
    scans = []
    real = native.scan

    def counting(path, *a, **k):
        scans.append(Path(path).name)
        return real(path, *a, **k)

    monkeypatch.setattr(native, "scan", counting)
    r = batch.process_dump({"dump": str(tmp_path / "star_00000"), "out": str(tmp_path / "star_00000.eos.h5"),
                            "options": {}})
    assert isinstance(r, batch.DumpOutcome) and r.status == "done", r.error
    assert scans == ["star_00000"]
    d = recompute_dump(tmp_path / "star_00000")
    assert r.n == d.density.size and r.ieos == d.ieos and r.history["n"] == r.n
    t = d.result["temperature"]
    assert r.temperature_range == (np.nanmin(t), np.nanmax(t))
    line = batch.summary_line(r)
    assert line.startswith("star_00000: ieos") and f"{r.n} particles" in line
    with h5py.File(tmp_path / "star_00000.eos.h5") as f:
        assert "provenance" in f.attrs
