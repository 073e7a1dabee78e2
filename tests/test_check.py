"""phantom-eos sanity check (phantomeos_cli.analysis.check and `phantom-eos check`), on copies of the sample dumps."""
import shutil
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from phantomeos_cli.analysis.check import EXIT_HARD, EXIT_OK, EXIT_WARN_STRICT, check_dump
from phantomeos_cli.cli import cli
from phantomeos_cli.constants import Rg
from phantomeos_cli.pipeline import recompute_dump
from phantomeos_cli.io.read import read_dump

SAMPLES = Path(__file__).resolve().parents[1] / "sample_dumps"
SHARED = Path(__file__).resolve().parents[2] / "shared" / "dumps"


@pytest.fixture
def run(tmp_path):
    for f in SAMPLES.iterdir():
        if f.suffix in ("", ".in") and f.is_file():
            shutil.copy(f, tmp_path / f.name)
    return tmp_path


def _disc_T(dump, mu=2.381):
    """ieos 3 by hand: T = (udist/utime)^2/Rg mu polyk r^(-2q), polyk = 2/3 RK2 from the header."""
    h = dump.header
    uv = h["udist"] / h["utime"]
    polyk = 2.0 / 3.0 * h["RK2"]
    xyz = np.column_stack([dump.column(c) for c in "xyz"]).astype(float)
    r2 = (xyz ** 2).sum(axis=1)
    cs2 = polyk * r2 ** (-h["qfacdisc"])
    return uv * uv / Rg * mu * cs2, cs2


def _with_columns(dump, **cols):
    """A copy of ``dump`` with some columns replaced or added (full length, dump order)."""
    return dump.with_columns(**cols)


def _bad_star(run, n_bad=4):
    """A star dump file where the first n_bad particles have u < 0 (Phantom stops; we give NaN)."""
    import sarracen

    sdf = sarracen.read_phantom(str(run / "star_00000"))
    sdf.loc[sdf.index[:n_bad], "u"] = -1.0
    sarracen.write_phantom(str(run / "bad_00000"), sdf)
    shutil.copy(run / "star.in", run / "bad.in")
    return run / "bad_00000"


def test_disc_numbers_match_independent_formula(run):
    rep = check_dump(recompute_dump(run / "disc_00000"))
    T, cs2 = _disc_T(read_dump(run / "disc_00000"))
    t = rep.quantities["temperature"]
    assert (t.min, t.median, t.max) == pytest.approx((T.min(), np.median(T), T.max()), rel=1e-12)
    assert t.units == "K" and t.n == 3000
    for q in rep.quantities.values():
        assert (q.n_nan, q.n_posinf, q.n_neginf, q.n_negative, q.n_zero) == (0, 0, 0, 0, 0)
    cs = rep.quantities["sound_speed"]
    assert cs.max == pytest.approx(np.sqrt(cs2.max()), rel=1e-12)
    assert rep.cs_min == 0.0 and rep.n_floor == 0
    assert rep.verdict == "OK" and rep.reasons == [] and rep.exit_status(strict=True) == EXIT_OK
    line = rep.summary_line()
    assert line.startswith("disc_00000: OK") and "ieos 3" in line and f"{T.max():.4g} K" in line


def test_cgs_statistics(run):
    dr = recompute_dump(run / "star_00000")
    code, cgs = check_dump(dr), check_dump(dr, system="cgs")
    h = dr.dump.header
    unit_p = h["umass"] / (h["udist"] * h["utime"] ** 2)
    assert cgs.quantities["pressure"].max == pytest.approx(code.quantities["pressure"].max * unit_p, rel=1e-14)
    assert cgs.quantities["pressure"].units == "dyn/cm^2"
    assert cgs.quantities["temperature"].median == code.quantities["temperature"].median


def test_cs_min_floor_counted(run):
    dr = recompute_dump(run / "disc_00000", overrides={"cs_min": 0.02})
    rep = check_dump(dr)
    _, cs2 = _disc_T(dr.dump)
    expected = int(np.count_nonzero(cs2 <= 0.02 * 0.02))
    assert 0 < expected < 3000
    assert rep.cs_min == 0.02 and rep.n_floor == expected
    assert rep.quantities["sound_speed"].min == pytest.approx(0.02, rel=1e-15)
    assert rep.verdict == "OK"  # a floor in use is reported, not a problem
    assert any(f"{expected} particle(s)" in x and "cs_min floor" in x for x in rep.detail_lines())
    star = check_dump(recompute_dump(run / "star_00000"))
    assert star.n_floor is None and star.cs_min is None  # ieos 2 has no cs_min floor


def test_nan_particles_counted_and_hard(run):
    dump = read_dump(run / "star_00000")
    u = np.array(dump.column("u"), dtype=float)
    bad = np.array([3, 100, 2999])
    u[bad] = -1.0
    dump = _with_columns(dump, u=u)
    rep = check_dump(recompute_dump(dump))
    t = rep.quantities["temperature"]
    assert t.n_nan == 3 and rep.quantities["pressure"].n_nan == 3
    # statistics over the finite particles, by hand: ieos 2, T = uv^2/Rg mu (gamma-1) u
    h = dump.header
    uv = h["udist"] / h["utime"]
    good = np.delete(u, bad)
    T = uv * uv / Rg * 0.6 * (h["gamma"] - 1) * good
    assert (t.min, t.median, t.max) == pytest.approx((T.min(), np.median(T), T.max()), rel=1e-12)
    assert sum(rep.flags.values()) == 3
    assert rep.verdict == "WARN" and any("3 NaN" in r and "temperature" in r for r in rep.hard)
    assert rep.exit_status(strict=False) == EXIT_OK and rep.exit_status(strict=True) == EXIT_HARD


def test_inf_on_centre_is_hard(run):
    dump = read_dump(run / "disc_00000")
    cols = {}
    for c in "xyz":
        cols[c] = np.array(dump.column(c), dtype=float)
        cols[c][7] = 0.0
    dump = _with_columns(dump, **cols)
    rep = check_dump(recompute_dump(dump))
    assert rep.quantities["temperature"].n_posinf == 1 and rep.quantities["sound_speed"].n_posinf == 1
    assert rep.quantities["temperature"].n_nan == 0
    assert any("+inf temperature" in r for r in rep.hard) and rep.exit_status(True) == EXIT_HARD


def test_negative_values_warn(run):
    dr = recompute_dump(run / "star_00000")
    dr.result["pressure"][:5] *= -1
    rep = check_dump(dr)
    assert rep.quantities["pressure"].n_negative == 5
    assert rep.verdict == "WARN" and "5 negative pressure" in rep.reasons and not rep.hard
    assert rep.exit_status(False) == EXIT_OK and rep.exit_status(True) == EXIT_WARN_STRICT


def test_stored_temperature_compared(run):
    dump = read_dump(run / "disc_00000")
    T, _ = _disc_T(dump)
    stored = T.copy()
    stored[[1, 2, 3]] *= 1.05  # three particles 5 % off; the rest agree to rounding
    dr = recompute_dump(_with_columns(dump, temperature=stored))
    rep = check_dump(dr)
    r = rep.stored["temperature"]
    assert r["n_over"] == 3 and r["n_compared"] == 3000
    assert r["max_rel_diff"] == pytest.approx(0.05 / 1.05, rel=1e-9)  # |T - 1.05 T| / (1.05 T)
    assert r["worst_index"] in (2, 3, 4)
    assert rep.verdict == "WARN" and any(x.startswith("stored temperature differs") for x in rep.reasons)
    # check_dump compares by itself when the DumpResult carries no comparison
    dr.stored = {}
    assert check_dump(dr).stored["temperature"]["n_over"] == 3
    ok = check_dump(recompute_dump(_with_columns(dump, temperature=T * (1 + 1e-9))))
    assert ok.verdict == "OK" and ok.stored["temperature"]["max_rel_diff"] < 1e-8


@pytest.mark.skipif(not (SHARED / "star_ieos12" / "star_00002").exists(), reason="needs ../shared/dumps")
def test_real_dump_with_stored_values():
    rep = check_dump(recompute_dump(SHARED / "star_ieos12" / "star_00002"))
    assert set(rep.stored) == {"pressure", "temperature"}
    assert 0 < rep.stored["temperature"]["max_rel_diff"] < 1e-2  # Phantom's mid-step values (stored.py)
    assert rep.verdict == "OK"


def test_pipeline_warning_is_a_reason(run):
    (run / "star.in").unlink()
    rep = check_dump(recompute_dump(run / "star_00000"))
    assert rep.verdict == "WARN" and any("no .in file" in r for r in rep.reasons)
    assert rep.exit_status(True) == EXIT_WARN_STRICT


def test_cli_check_folder(run):
    res = CliRunner().invoke(cli, ["check", str(run)])
    assert res.exit_code == 0, res.output
    lines = res.output.splitlines()
    assert [x.split(":")[0] for x in lines[:3]] == ["cbdisc_00000", "disc_00000", "star_00000"]
    assert all(": OK" in x for x in lines[:3])
    assert "verdict: OK" in res.output and "cs_min floor" in res.output
    brief = CliRunner().invoke(cli, ["check", "--brief", str(run)])
    assert brief.exit_code == 0 and len(brief.output.splitlines()) == 3


def test_cli_check_exit_status(run):
    bad = _bad_star(run)
    res = CliRunner().invoke(cli, ["check", str(bad), str(run / "disc_00000")])
    assert res.exit_code == 0, res.output
    assert res.output.splitlines()[0].startswith("bad_00000: WARN") and "4 NaN" in res.output
    res = CliRunner().invoke(cli, ["check", "--strict", str(bad), str(run / "disc_00000")])
    assert res.exit_code == EXIT_HARD
    (run / "star.in").unlink()
    res = CliRunner().invoke(cli, ["check", "--strict", str(run / "star_00000")])
    assert res.exit_code == EXIT_WARN_STRICT and "no .in file" in res.output
    assert CliRunner().invoke(cli, ["check", str(run / "star_00000")]).exit_code == 0


def test_cli_check_errors_one_line_and_batch_continues(run):
    (run / "junk_00001").write_bytes(b"not a dump at all")
    res = CliRunner().invoke(cli, ["check", str(run / "missing_00000"), str(run / "junk_00001"),
                                   str(run / "disc_00000"), "--brief"])
    assert res.exit_code == EXIT_HARD
    assert "Traceback" not in res.output
    lines = res.output.splitlines()
    assert len(lines) == 3
    assert lines[0].startswith("missing_00000: ERROR") and "no such file" in lines[0]
    assert lines[1].startswith("junk_00001: ERROR")
    assert lines[2].startswith("disc_00000: OK")
    res = CliRunner().invoke(cli, ["check", str(run / "disc_00000"), "--set", "mu"])
    assert res.exit_code != 0 and "Traceback" not in res.output
    assert len([x for x in res.output.splitlines() if x.strip()]) == 1
