"""phantom-eos check, the physics a dump carries (issue 19): a disc's vertical hydrostatic equilibrium, the
composition against T, a body's virial balance, stored P done right (Tillotson), and what was assumed.
Crafted cases always run (sample dumps, the Phantom-made Tillotson run in tests/data); the cases the issue
names on ../shared/dumps run when it is there.  docs/check.md gives the thresholds and the measurements."""
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from phantomeos_cli.analysis import check as chk
from phantomeos_cli.analysis.checks.composition import mu_equilibrium
from phantomeos_cli.analysis.stored import compare_stored
from phantomeos_cli.cli import cli
from phantomeos_cli.io.dump import Dump
from phantomeos_cli.io.read import read_dump
from phantomeos_cli.pipeline import recompute_dump

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "sample_dumps"
TILL = ROOT / "tests" / "data" / "tillotson_ieos23"
STAR12 = ROOT / "tests" / "data" / "star_ieos12_small"
SHARED = ROOT.parent / "shared" / "dumps"
shared = pytest.mark.skipif(not SHARED.is_dir(), reason="needs ../shared/dumps")


@pytest.fixture
def run(tmp_path):
    for f in SAMPLES.iterdir():
        if f.suffix in ("", ".in") and f.is_file():
            shutil.copy(f, tmp_path / f.name)
    return tmp_path


def _rotated(dump, angle):
    """The dump rotated by ``angle`` about the x axis (a tilted disc), in memory; sinks rotated too."""
    c, s = np.cos(angle), np.sin(angle)
    cols = {k: np.asarray(dump.column(k)) for k in dump.columns}
    y, z = cols["y"].copy(), cols["z"].copy()
    cols["y"], cols["z"] = c * y - s * z, s * y + c * z
    return Dump(dump.path, dump.format, dict(dump.header), dump.units, columns=cols, index=dump.index,
                sinks=dump.sinks)


def _run_polyk(dump_path):
    """The run's polyk: Phantom's header holds RK2 = 3/2 polyk."""
    return 2.0 / 3.0 * read_dump(dump_path).header["RK2"]


# ------------------------------------------------------------------------------------------ the disc
def test_disc_in_hydrostatic_equilibrium_passes_and_a_wrong_polyk_fails(run):
    rep = chk.check_dump(run / "disc_00000")
    d = rep.check("disc_hydrostatic")
    assert d.status == "pass" and 0.75 < d.numbers["ratio_mass_weighted"] < 1.33
    assert d.numbers["central_mass_from"] == "sink 1"
    polyk = _run_polyk(run / "disc_00000")
    for factor, word in ((100.0, "thinner"), (0.01, "thicker")):
        bad = chk.check_dump(run / "disc_00000", overrides={"polyk": repr(factor * polyk)})
        d = bad.check("disc_hydrostatic")
        # cs scales as sqrt(polyk): the ratio moves by 1/sqrt(factor), to 0.1 and 10 here
        assert d.status == "fail" and word in d.message and "--set polyk=" in d.message
        assert d.numbers["ratio_mass_weighted"] == pytest.approx(
            rep.check("disc_hydrostatic").numbers["ratio_mass_weighted"] / np.sqrt(factor), rel=1e-6)
        assert bad.exit_status() == chk.EXIT_FAILED


def test_disc_is_measured_in_its_own_plane(run):
    # ieos 3 depends on spherical r about the origin: a disc tilted by 60 degrees has the same cs, so the
    # same verdict, measured about the tilted normal
    dump = read_dump(run / "disc_00000")
    flat = chk.check_dump(dump).check("disc_hydrostatic")
    tilted = chk.check_dump(_rotated(dump, np.radians(60.0))).check("disc_hydrostatic")
    assert tilted.status == "pass"
    assert tilted.numbers["ratio_mass_weighted"] == pytest.approx(flat.numbers["ratio_mass_weighted"], rel=1e-6)
    normal = np.array(tilted.numbers["bins"][len(tilted.numbers["bins"]) // 2]["normal"])
    assert abs(abs(normal @ [0.0, -np.sin(np.radians(60.0)), np.cos(np.radians(60.0))]) - 1) < 0.01


def test_wrong_qfacdisc_shows_as_a_radial_trend(run):
    rep = chk.check_dump(run / "disc_00000", overrides={"qfacdisc": "0.5"})  # the run's is 0.25
    d = rep.check("disc_hydrostatic")
    assert d.status in ("warn", "fail") and "qfacdisc" in d.message
    assert d.numbers["slope_dlnratio_dlnr"] > 0.15
    assert rep.exit_status(strict=True) == chk.EXIT_FAILED


def test_disc_check_streams_the_same_numbers_for_any_chunk(run):
    a = chk.check_dump(run / "cbdisc_00000").check("disc_hydrostatic").numbers
    b = chk.check_dump(run / "cbdisc_00000", chunk=317).check("disc_hydrostatic").numbers
    assert a["ratio_mass_weighted"] == pytest.approx(b["ratio_mass_weighted"], rel=1e-9)
    assert a["central_mass_from"] == "sinks 1, 2"


# ------------------------------------------------------------------------------------------ composition
def test_equilibrium_mu_of_the_phantom_fit():
    # X = 0.7, Z = 0.02 (Y = 0.28): molecular 1/(1/2 - Y/4) = 2.3256, fully ionised 1/(3X/2 + Y/4 + 1/2) = 0.6173
    mu, _ = mu_equilibrium(np.array([1e-12, 1e-12, 1e-2]), np.array([20.0, 1e6, 1e7]), 0.7, 0.02)
    assert mu[0] == pytest.approx(1 / (0.5 - 0.07), rel=1e-6)
    assert mu[1] == pytest.approx(1 / 1.62, rel=1e-6) and mu[2] == pytest.approx(1 / 1.62, rel=1e-6)


def test_composition_flags_an_ionised_mu_in_a_cold_disc_and_a_molecular_mu_in_a_star(run):
    assert chk.check_dump(run / "disc_00000").check("composition").status == "pass"
    assert chk.check_dump(run / "star_00000").check("composition").status == "pass"
    cold = chk.check_dump(run / "disc_00000", overrides={"mu": "0.6"}).check("composition")
    assert cold.status == "fail" and "molecular" in cold.message and "mu (--set mu=0.6" in cold.message
    hot = chk.check_dump(run / "star_00000", overrides={"mu": "2.381"}).check("composition")
    assert hot.status == "fail" and "ionised" in hot.message and "too high" in hot.message


# ------------------------------------------------------------------------------------------ virial
def test_virial_balance_of_the_sample_star_and_a_wrong_gamma(run):
    v = chk.check_dump(run / "star_00000").check("virial")
    assert v.status == "pass" and abs(v.numbers["alpha"] - 1) < 0.05
    assert v.numbers["W_from"].startswith("spherical shells")  # the sample star has no poten
    bad = chk.check_dump(run / "star_00000", overrides={"gamma": "1.4"})
    v = bad.check("virial")
    # u fixed: P = (gamma - 1) rho u falls by 0.4/(2/3) = 0.6, and alpha with it
    assert v.status == "fail" and v.numbers["alpha"] == pytest.approx(0.6 * 1.004, rel=0.02)
    assert "gamma (--set gamma=1.4" in v.message


def test_virial_is_not_judged_for_a_solid_body():
    v = chk.check_dump(TILL / "star_00003").check("virial")
    assert v.status == "pass" and v.numbers["W_from"] == "poten"
    assert v.numbers["equilibrium_expected"] is False and "no gas" in v.numbers["why_not_expected"]


# ------------------------------------------------------------------------------------------ stored, Tillotson
def test_healthy_tillotson_run_does_not_fail_on_its_stored_pressure():
    # Phantom stores P of its last force evaluation (predicted u); P crosses zero (tension): relative to
    # |P| the difference is huge, on the pressure scale rho cs^2 (plus one step's allowance) it is not
    dump = read_dump(TILL / "star_00001")
    dr = recompute_dump(dump)
    plain = compare_stored(dump, dr.index, dr.result)["pressure"]
    assert plain["n_over"] > 100 and plain["max_rel_diff"] > 1.0
    for name in ("star_00000", "star_00001", "star_00003"):
        rep = chk.check_dump(TILL / name)
        assert rep.status == "pass", rep.summary_line()
        assert rep.exit_status(strict=True) == 0
        st = rep.check("stored")
        assert st.status == "pass" and st.numbers["pressure"]["scale"] == "max(|stored|, rho cs^2)"
    assert rep.check("negative").status == "pass" and "tension" in rep.check("negative").message


def test_wrong_tillotson_parameter_fails_and_names_its_own_parameters():
    rep = chk.check_dump(TILL / "star_00003", overrides={"A": "1.335e11"})
    st = rep.check("stored")
    assert st.status == "fail" and st.message.split("check ", 1)[1].startswith("A (--set A=1.335e+11")
    for absent in ("mu", "gamma", "X", "Z"):  # issue 21 item 17: not an EOS parameter of Tillotson
        assert f" {absent}," not in st.message and f" {absent} " not in st.message
    assert rep.exit_status() == chk.EXIT_FAILED


def test_a_wrong_mu_on_a_dump_that_stores_T_still_fails_on_stored():
    for name in ("star_00000", "star_00002"):
        assert chk.check_dump(STAR12 / name).exit_status(strict=True) == 0
    rep = chk.check_dump(STAR12 / "star_00002", overrides={"mu": "1.0"})  # the run's is 0.5988
    st = rep.check("stored")
    assert st.status == "fail" and st.numbers["temperature"]["n_over"] == 518
    assert "mu (--set mu=1" in st.message and "gamma" not in st.message  # ieos 12 has no gamma parameter


def test_a_wrong_X_on_an_ieos20_dump_fails_on_stored(run):
    # crafted (Phantom's star setup cannot make an ieos 20 polytrope): the sample star with stored P, T
    # equal to ieos 20 of its own state, as Phantom's t = 0 dump holds them; X is the run's
    dump = read_dump(run / "star_00000")
    own = recompute_dump(dump, overrides={"ieos": "20", "X": "0.74", "Z": "0.02"})
    cols = {k: np.asarray(dump.column(k)) for k in dump.columns}
    cols["pressure"] = np.asarray(own.result["pressure"])
    cols["temperature"] = np.asarray(own.result["temperature"])
    hdr = {**dump.header, "ieos": np.int32(20)}
    crafted = Dump(dump.path.with_name("gasrec_00000"), dump.format, hdr, dump.units, columns=cols,
                   index=dump.index, sinks=dump.sinks)
    ok = chk.check_dump(crafted, infile=False, overrides={"X": "0.74", "Z": "0.02"})
    assert ok.check("stored").status == "pass" and ok.check("composition").status == "pass"
    bad = chk.check_dump(crafted, infile=False, overrides={"X": "0.3", "Z": "0.02"})
    st = bad.check("stored")
    assert st.status == "fail" and "X (--set X=0.3" in st.message


# ------------------------------------------------------------------------------------------ assumptions
def test_assumptions_name_every_override_default_and_check_not_applied(run):
    res = CliRunner().invoke(cli, ["check", "--json", str(run / "disc_00000"), "--set", "polyk=1"])
    assert res.exit_code == chk.EXIT_FAILED
    d = json.loads(res.output)["dumps"][0]
    over = [a for a in d["assumptions"] if a["kind"] == "override"]
    assert over and over[0]["name"] == "polyk" and over[0]["value"] == 1.0
    assert over[0]["run_value"] == pytest.approx(2 / 3 * read_dump(run / "disc_00000").header["RK2"])
    assert over[0]["run_source"] == "header"
    defaults = {a["name"] for a in d["assumptions"] if a["kind"] == "default"}
    assert {"X", "Z"} <= defaults  # the disc's .in has no X, Z: the composition check took Phantom's
    na = {a["name"] for a in d["assumptions"] if a["kind"] == "not_applied"}
    assert {"stored", "virial"} <= na
    text = CliRunner().invoke(cli, ["check", str(run / "disc_00000"), "--set", "polyk=1"]).output
    assert "assumed:" in text and "polyk = 1 from --set (the run's header has" in text


# ------------------------------------------------------------------------------------------ the issue's cases
@shared
@pytest.mark.parametrize("case,check,words", [
    (("disc_ieos3/disc_00002", "polyk=1"), "disc_hydrostatic", "thinner than cs/Omega"),
    (("disc_ieos3/disc_00002", "mu=0.6"), "composition", "molecular"),
    (("star_ieos2/star_00002", "mu=2.381"), "composition", "ionised"),
    (("star_ieos2/star_00002", "gamma=1.4"), "virial", "too little support"),
    (("star_ieos12/star_00002", "mu=2.381"), "stored", "temperature"),
])
def test_the_issues_wrong_runs_fail_with_the_cause_named(case, check, words):
    path, setting = case
    res = CliRunner().invoke(cli, ["check", "--json", str(SHARED / path), "--set", setting])
    assert res.exit_code == chk.EXIT_FAILED, res.output
    c = next(c for c in json.loads(res.output)["dumps"][0]["checks"] if c["name"] == check)
    assert c["status"] == "fail" and words in c["message"] and f"--set {setting.split('=')[0]}=" in c["message"]


@shared
def test_every_healthy_shared_run_exits_0_even_with_strict():
    dumps = sorted(p for p in SHARED.glob("*/*_0000?"))
    assert len(dumps) >= 18
    res = CliRunner().invoke(cli, ["check", "--brief", "--strict", *map(str, dumps)])
    assert res.exit_code == 0, res.output


def test_recompute_stored_advice_names_the_eos_own_parameters():
    # issue 21 item 17: no advice about mu, gamma, X, Z for an EOS without them
    from phantomeos_cli.analysis.stored import summary_line

    report = {"pressure": {"max_rel_diff": 0.5, "n_over": 3, "rtol": 0.01}}
    line = summary_line(report, 23)
    assert "(rho_0, aparam, bparam, A, B" in line and "mu" not in line and "gamma" not in line
    assert "(mu, eos_rtol)" in summary_line(report, 12)
