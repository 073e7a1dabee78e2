"""phantom-eos check (phantomeos_cli.analysis.check and `phantom-eos check`): crafted dumps where each
check must fail and must pass, the JSON schema, every exit status."""
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from phantom_reference import needs_shared, shared_dump

from phantomeos_cli.analysis import check as chk
from phantomeos_cli.analysis.stats import MEDIAN_RTOL
from phantomeos_cli.cli import cli
from phantomeos_cli.constants import Rg
from phantomeos_cli.io.dump import Dump
from phantomeos_cli.io.read import read_dump
from phantomeos_cli.units import Units

SAMPLES = Path(__file__).resolve().parents[1] / "sample_dumps"
SHARED = Path(__file__).resolve().parents[2] / "shared" / "dumps"
# real dumps from ../shared/dumps, else the in-repo copies (tests/data/reference/dumps)
IEOS6_DUMP = shared_dump("disc_ieos6_isink1/disc_00002")
IEOS12_DUMP = shared_dump("star_ieos12/star_00002")
DOCS = Path(__file__).resolve().parents[1] / "docs"
YEAR_S = 365.25 * 86400.0  # unyt's yr (Julian)


@pytest.fixture
def run(tmp_path):
    for f in SAMPLES.iterdir():
        if f.suffix in ("", ".in") and f.is_file():
            shutil.copy(f, tmp_path / f.name)
    return tmp_path


def _variant(dump, name=None, header=None, sinks=None, **cols):
    """An in-memory copy of ``dump`` with header keys, sinks or columns replaced (the file is untouched)."""
    merged = {k: np.asarray(dump.column(k)) for k in dump.columns}
    merged.update({k: np.asarray(v) for k, v in cols.items()})
    hdr = dict(dump.header)
    hdr.update(header or {})
    path = dump.path if name is None else dump.path.with_name(name)
    return Dump(path, dump.format, hdr, Units.from_header(hdr), columns=merged, index=dump.index,
                sinks=dump.sinks if sinks is None else sinks)


def _disc_T(dump, mu=2.381):
    """ieos 3 by hand: T = (udist/utime)^2/Rg mu polyk r^(-2q), polyk = 2/3 RK2 from the header."""
    h = dump.header
    uv = h["udist"] / h["utime"]
    xyz = dump.xyz()
    cs2 = 2.0 / 3.0 * h["RK2"] * (xyz ** 2).sum(axis=1) ** (-h["qfacdisc"])
    return uv * uv / Rg * mu * cs2, cs2


def _write_bad_star(run, n_bad=4, name="bad_00000"):
    """A star dump file where the first n_bad particles have u < 0 (Phantom stops; we give NaN)."""
    import sarracen

    sdf = sarracen.read_phantom(str(run / "star_00000"))
    sdf.loc[sdf.index[:n_bad], "u"] = -1.0
    sarracen.write_phantom(str(run / name), sdf)
    shutil.copy(run / "star.in", run / f"{name.rsplit('_', 1)[0]}.in")
    return run / name


def _status(rep):
    return {c.name: c.status for c in rep.checks}


def test_disc_passes_with_numbers_by_hand(run):
    rep = chk.check_dump(run / "disc_00000")
    dump = read_dump(run / "disc_00000")
    T, cs2 = _disc_T(dump)
    t = rep.statistics["temperature"]
    assert (t["min"], t["max"]) == pytest.approx((T.min(), T.max()), rel=1e-12)
    assert t["median"] == pytest.approx(np.median(T), rel=2 * MEDIAN_RTOL)
    assert t["n"] == 3000 and t["units"] == "K"
    assert rep.status == "pass" and rep.exit_status() == chk.EXIT_OK and rep.exit_status(strict=True) == 0
    st = _status(rep)
    assert st["finite"] == st["negative"] == st["temperature"] == st["law"] == st["needs"] == "pass"
    assert st["stored"] == "n/a"
    law = rep.check("law").numbers
    assert law["centre"] == "the origin" and law["max_rel_deviation"] <= chk.LAW_RTOL
    assert law["n_floor"] == 0 and law["floor_fraction"] == 0.0
    # d ln cs / d ln R by hand: a least-squares fit of ln sqrt(cs2) against ln R
    R = np.hypot(dump.xyz()[:, 0], dump.xyz()[:, 1])
    assert law["slope_dlncs_dlnR"] == pytest.approx(np.polyfit(np.log(R), 0.5 * np.log(cs2), 1)[0], rel=1e-9)
    assert law["expected_slope"] == -dump.header["qfacdisc"]
    line = rep.summary_line()
    assert line.startswith("disc_00000: PASS") and "ieos 3" in line and "t = 0 yr" in line


def test_time_reported_in_code_and_physical_units(run):
    dump = read_dump(run / "disc_00000")
    rep = chk.check_dump(_variant(dump, header={"time": 2.0}))
    assert rep.time["code"] == 2.0 and rep.time["unit"] == "yr"
    assert rep.time["seconds"] == pytest.approx(2.0 * dump.header["utime"], rel=1e-15)
    assert rep.time["value"] == pytest.approx(2.0 * dump.header["utime"] / YEAR_S, rel=1e-12)
    assert f"t = {2.0 * dump.header['utime'] / YEAR_S:.4g} yr (2 in code units)" in rep.summary_line()
    star = chk.check_dump(run / "star_00000")
    assert star.time["unit"] == "hr"  # utime = 1594 s


def test_nan_fails_and_flagged_particles_located(run):
    dump = read_dump(run / "star_00000")
    u = np.array(dump.column("u"), dtype=float)
    bad = np.array([3, 100, 2999])
    u[bad] = -1.0
    rep = chk.check_dump(_variant(dump, u=u))
    assert rep.check("finite").status == "fail" and "3 NaN temperature" in rep.check("finite").message
    assert rep.statistics["temperature"]["n_nan"] == 3
    fl = rep.check("flagged")
    assert fl.status == "warn" and fl.numbers["total"] == 3
    (reason, where), = fl.numbers["reasons"].items()
    assert (where["index_min"], where["index_max"]) == (bad.min() + 1, bad.max() + 1)
    r = np.linalg.norm(dump.xyz()[bad], axis=1)
    assert (where["radius_min"], where["radius_max"]) == pytest.approx((r.min(), r.max()), rel=1e-14)
    assert rep.status == "fail" and rep.exit_status() == chk.EXIT_FAILED


def test_inf_on_the_centre_fails(run):
    dump = read_dump(run / "disc_00000")
    cols = {c: np.array(dump.column(c), dtype=float) for c in "xyz"}
    for c in "xyz":
        cols[c][7] = 0.0
    rep = chk.check_dump(_variant(dump, **cols))
    assert rep.statistics["temperature"]["n_posinf"] == 1
    assert rep.check("finite").status == "fail" and "+inf" in rep.check("finite").message
    fl = rep.check("flagged").numbers["reasons"]
    assert [v["index_min"] for v in fl.values()] == [8]


def test_negative_values_fail(run, monkeypatch):
    from phantomeos_cli import pipeline

    original = pipeline.Plan.evaluate

    def negated(self, chunk, keep=None):
        out = original(self, chunk, keep)
        out.result["sound_speed"][:5] *= -1
        return out

    monkeypatch.setattr(pipeline.Plan, "evaluate", negated)
    rep = chk.check_dump(run / "star_00000")
    neg = rep.check("negative")
    assert neg.status == "fail" and neg.numbers["sound_speed"] == 5 and "5 negative sound_speed" in neg.message


def test_temperature_range(run):
    dump = read_dump(run / "disc_00000")
    T, _ = _disc_T(dump)
    rep = chk.check_dump(run / "disc_00000", tmax=100.0)
    t = rep.check("temperature")
    assert t.status == "fail" and t.numbers["n_above"] == int(np.count_nonzero(T > 100.0)) > 0
    assert t.numbers["tmin"] == 2.7 and t.numbers["tmax"] == 100.0  # the other bound stays the family's
    assert rep.exit_status() == chk.EXIT_FAILED
    low = chk.check_dump(run / "disc_00000", tmin=40.0).check("temperature")
    assert low.status == "fail" and low.numbers["n_below"] == int(np.count_nonzero(T < 40.0))
    ok = chk.check_dump(run / "disc_00000").check("temperature")
    assert ok.status == "pass" and (ok.numbers["tmin"], ok.numbers["tmax"]) == (2.7, 1e10)
    # a run in cm/g/s with T = 4e-3 K: implausible, fails with the family's default range
    cold = _variant(dump, header={"udist": 1e10, "umass": 1e30, "utime": 1e7})
    c = chk.check_dump(cold).check("temperature")
    assert c.status == "fail" and c.numbers["n_below"] == 3000


def test_every_temperature_bearing_model_has_a_range():
    from phantomeos_cli.eos import all_models

    for ieos, m in all_models().items():
        r = m.temperature_range
        if r is not None:
            assert "temperature" in m.yields and 0 < r[0] < r[1], ieos
    assert all_models()[2].temperature_range == (2.7, 1e10)
    for none in (9, 11, 23, 25):  # T means nothing (cold NS, T = 0, no T)
        assert all_models()[none].temperature_range is None


def test_units_of_one_say_what_is_not_tested(run):
    # units of 1 (a dimensionless test such as a Sod tube) is a healthy run: T is not tested, the report
    # says so (n/a, and in the assumptions), and --strict does not fail it for that alone
    dump = read_dump(run / "star_00000")
    rep = chk.check_dump(_variant(dump, header={"udist": 1.0, "umass": 1.0, "utime": 1.0}))
    st = _status(rep)
    assert st["units"] == "n/a" and "only meaningful with physical units" in rep.check("units").message
    assert st["temperature"] == "n/a" and st["composition"] == "n/a"
    assert any(a["kind"] == "not_applied" and a["name"] == "units" for a in rep.assumptions)
    assert rep.exit_status() == 0
    assert rep.time["unit"] is None and "(code units)" in rep.time_text


def test_law_fails_when_cs_leaves_the_prescribed_law(run, monkeypatch):
    import dataclasses

    from phantomeos_cli.eos import get_model, registry

    model = get_model(3)
    original = model.cs2_law

    def off(xyz, sinks, p):
        cs2 = original(xyz, sinks, p)
        cs2[10] *= 1.0 + 1e-6
        return cs2

    monkeypatch.setitem(registry._REGISTRY, 3, dataclasses.replace(model, cs2_law=off))
    law = chk.check_dump(run / "disc_00000").check("law")
    assert law.status == "fail" and law.numbers["worst_index"] == 11
    assert law.numbers["max_rel_deviation"] == pytest.approx(0.5e-6, rel=1e-3)


def test_law_floor_fraction_warns(run):
    dump = read_dump(run / "disc_00000")
    _, cs2 = _disc_T(dump)
    cs_min = float(np.sqrt(np.quantile(cs2, 0.4)))
    law = chk.check_dump(run / "disc_00000", overrides={"cs_min": cs_min}).check("law")
    expected = int(np.count_nonzero(cs2 <= cs_min * cs_min))
    assert law.numbers["n_floor"] == expected and law.numbers["floor_fraction"] == pytest.approx(expected / 3000)
    assert law.status == "warn" and "cs_min floor" in law.message
    small = chk.check_dump(run / "disc_00000", overrides={"cs_min": float(np.sqrt(cs2.min())) * 1.01}).check("law")
    assert 0 < small.numbers["n_floor"] < 0.25 * 3000 and small.status == "pass"


def test_law_about_sink_isink_and_offset_gas(run):
    """ieos 6 crafted from the disc sample: the disc moved to x = 4 around sink 1, a second sink at x = -8."""
    dump = read_dump(run / "disc_00000")
    x = np.asarray(dump.column("x"), dtype=float) + 4.0
    sinks = {k: np.array([v[0], v[0]]) for k, v in dump.sinks.items()}
    sinks["x"] = np.array([4.0, -8.0])
    sinks["m"] = np.array([1.0, 0.5])
    six = _variant(dump, header={"ieos": 6, "isink": 1}, sinks=sinks, x=x)
    rep = chk.check_dump(six, overrides={"ieos": 6})
    law = rep.check("law")
    assert law.status == "pass" and law.numbers["centre"] == "sink 1" and law.numbers["centre_xyz"][0] == 4.0
    assert law.numbers["correlation"] < -0.999
    # the same gas evaluated as ieos 3 (about the origin): the law still holds there, but the gas is
    # centred 4 au away: a warning
    three = chk.check_dump(six, overrides={"ieos": 3}).check("law")
    assert three.status == "warn" and "not centred" in three.message
    assert three.numbers["gas_com_offset"] == pytest.approx(4.0, abs=0.3)


@pytest.mark.skipif(IEOS6_DUMP is None, reason=needs_shared("../shared/dumps/disc_ieos6_isink1/disc_00002"))
def test_law_on_the_shared_ieos6_dump():
    rep = chk.check_dump(IEOS6_DUMP)
    law = rep.check("law")
    assert law.status == "pass" and law.numbers["centre"] == "sink 1"
    assert law.numbers["slope_dlncs_dlnR"] == pytest.approx(-0.35, abs=0.01) and law.numbers["correlation"] < -0.999
    assert rep.n_gas == 1994


def test_stored_values_compared(run):
    dump = read_dump(run / "disc_00000")
    T, _ = _disc_T(dump)
    off = T.copy()
    off[[1, 2, 3]] *= 1.05
    bad = chk.check_dump(_variant(dump, temperature=off)).check("stored")
    assert bad.status == "fail" and bad.numbers["temperature"]["n_over"] == 3
    assert bad.numbers["temperature"]["max_rel_diff"] == pytest.approx(0.05 / 1.05, rel=1e-9)
    good = chk.check_dump(_variant(dump, temperature=T * (1 + 1e-9))).check("stored")
    assert good.status == "pass" and good.numbers["temperature"]["max_rel_diff"] < 1e-8
    assert chk.check_dump(dump).check("stored").status == "n/a"


@pytest.mark.skipif(IEOS12_DUMP is None, reason=needs_shared("../shared/dumps/star_ieos12/star_00002"))
def test_real_dump_with_stored_values():
    rep = chk.check_dump(IEOS12_DUMP)
    st = rep.check("stored")
    assert st.status == "pass" and set(st.numbers) == {"pressure", "temperature"}
    assert 0 < st.numbers["temperature"]["max_rel_diff"] < 1e-2
    assert rep.status == "pass"


def test_header_vs_infile(run):
    # ieos is the one EOS setting both the header and the .in carry (the other parameters are header-only)
    text = (run / "disc.in").read_text()
    (run / "disc.in").write_text(text.replace("ieos =            3", "ieos =            2"))
    rep = chk.check_dump(run / "disc_00000")
    hv = rep.check("header_vs_infile")
    assert hv.status == "warn" and hv.numbers["ieos"] == {"header": 3, "infile": "2", "used": 2}
    assert rep.ieos == 2 and "disc.in wins" in hv.message
    assert rep.check("notes") is None  # the pipeline's own warning about it is not repeated
    (run / "disc.in").write_text(text)
    assert chk.check_dump(run / "disc_00000").check("header_vs_infile").status == "pass"
    (run / "disc.in").unlink()
    assert chk.check_dump(run / "disc_00000").check("header_vs_infile").status == "n/a"


def test_needs(run):
    (run / "star.in").unlink()
    nd = chk.check_dump(run / "star_00000").check("needs")
    assert nd.status == "warn" and "no .in file" in nd.message
    dump = read_dump(run / "cbdisc_00000")
    one = {k: np.asarray(v)[:1] for k, v in dump.sinks.items()}
    rep = chk.check_dump(_variant(dump, sinks=one))
    assert rep.check("needs").status == "warn" and "1 sink(s) where the EOS uses 2" in rep.check("needs").message
    assert chk.check_dump(run / "cbdisc_00000").check("needs").status == "pass"


def test_run_level_jump(run):
    dump = read_dump(run / "disc_00000")
    a = _variant(dump, name="disc_00000", header={"time": 0.0})
    b = _variant(dump, name="disc_00001", header={"time": 1.0})
    c = _variant(dump, name="disc_00002", header={"time": 2.0, "RK2": dump.header["RK2"] * 20.0})
    reps = chk.check_run([c, a, b])  # any order: compared in time order
    jumps = {r.dump.name: r.check("jump") for r in reps}
    assert jumps["disc_00000"].status == "n/a"
    assert jumps["disc_00001"].status == "pass" and jumps["disc_00001"].numbers["ratios"]["median"] == 1.0
    j = jumps["disc_00002"]
    assert j.status == "warn" and j.numbers["previous"] == "disc_00001"
    assert j.numbers["ratios"]["max"] == pytest.approx(20.0, rel=1e-12) and "x20" in j.message
    # under the factor: no warning
    assert chk.check_run([a, c], jump_factor=25.0)[1].check("jump").status == "pass"


# ----------------------------------------------------------------------------------------- JSON schema
def _validate(value, schema, where="$"):
    """A validator for the subset of JSON Schema docs/check-schema-v1.json uses."""
    types = schema.get("type")
    if types is not None:
        types = [types] if isinstance(types, str) else types
        py = {"object": dict, "array": list, "string": str, "integer": int, "number": (int, float),
              "boolean": bool, "null": type(None)}
        ok = any(isinstance(value, py[t]) and not (t in ("integer", "number") and isinstance(value, bool))
                 for t in types)
        assert ok, f"{where}: {value!r} is not {types}"
    if "enum" in schema:
        assert value in schema["enum"], f"{where}: {value!r} not in {schema['enum']}"
    if "const" in schema:
        assert value == schema["const"], f"{where}: {value!r} != {schema['const']!r}"
    if isinstance(value, dict):
        for k in schema.get("required", []):
            assert k in value, f"{where}: missing {k}"
        props = schema.get("properties", {})
        for k, v in value.items():
            if k in props:
                _validate(v, props[k], f"{where}.{k}")
            elif schema.get("additionalProperties") is False:
                raise AssertionError(f"{where}: unexpected key {k}")
            elif isinstance(schema.get("additionalProperties"), dict):
                _validate(v, schema["additionalProperties"], f"{where}.{k}")
    if isinstance(value, list) and "items" in schema:
        for i, v in enumerate(value):
            _validate(v, schema["items"], f"{where}[{i}]")


def test_json_output_follows_the_documented_schema(run):
    _write_bad_star(run)
    (run / "junk_00001").write_bytes(b"not a dump")
    res = CliRunner().invoke(cli, ["check", "--json", str(run)])
    assert res.exit_code == chk.EXIT_UNREADABLE
    doc = json.loads(res.output)
    schema = json.loads((DOCS / "check-schema-v2.json").read_text())
    _validate(doc, schema)
    assert doc["schema"] == "phantom-eos-check" and doc["schema_version"] == chk.SCHEMA_VERSION == 2
    # version 1 stays documented for readers of older output; it lacks what v2 added
    with pytest.raises(AssertionError):
        _validate(doc, json.loads((DOCS / "check-schema-v1.json").read_text()))
    by_name = {d["name"]: d for d in doc["dumps"]}
    assert set(by_name) == {"bad_00000", "cbdisc_00000", "disc_00000", "star_00000", "junk_00001"}
    assert by_name["junk_00001"]["status"] == "error" and by_name["junk_00001"]["error"]
    assert by_name["bad_00000"]["status"] == "fail"
    finite = next(c for c in by_name["bad_00000"]["checks"] if c["name"] == "finite")
    assert finite["numbers"]["temperature"]["NaN"] == 4
    assert by_name["disc_00000"]["time"] == {"code": 0.0, "seconds": 0.0, "value": 0.0, "unit": "yr"}
    # the schema file is the one docs/check.md describes, with the same version
    assert f"version {chk.SCHEMA_VERSION}" in (DOCS / "check.md").read_text()
    # the validator itself rejects a wrong document
    with pytest.raises(AssertionError):
        _validate({**doc, "schema_version": 1}, schema)


# ------------------------------------------------------------------------------------------ exit status
def test_exit_status_pass_and_fail(run):
    res = CliRunner().invoke(cli, ["check", str(run)])
    assert res.exit_code == chk.EXIT_OK, res.output
    lines = res.output.splitlines()
    assert [x.split(":")[0] for x in lines[:3]] == ["cbdisc_00000", "disc_00000", "star_00000"]
    assert all(": PASS" in x for x in lines[:3]) and "[pass] law" in res.output
    brief = CliRunner().invoke(cli, ["check", "--brief", str(run)])
    assert brief.exit_code == 0 and len(brief.output.splitlines()) == 3
    bad = _write_bad_star(run)
    res = CliRunner().invoke(cli, ["check", "--brief", str(bad), str(run / "disc_00000")])
    assert res.exit_code == chk.EXIT_FAILED and res.output.startswith("bad_00000: FAIL") and "4 NaN" in res.output
    res = CliRunner().invoke(cli, ["check", "--brief", str(run / "disc_00000"), "--tmax", "50"])
    assert res.exit_code == chk.EXIT_FAILED and "temperature fail" in res.output


def test_exit_status_strict_counts_warnings(run):
    # without its .in the disc takes Phantom's default mu (2.381, right for this disc): a warning only
    (run / "disc.in").unlink()
    res = CliRunner().invoke(cli, ["check", "--brief", str(run / "disc_00000")])
    assert res.exit_code == 0 and "WARN" in res.output
    res = CliRunner().invoke(cli, ["check", "--brief", "--strict", str(run / "disc_00000")])
    assert res.exit_code == chk.EXIT_FAILED


def test_a_star_without_its_in_file_fails_on_the_default_mu(run):
    # Phantom's default mu (2.381, molecular) on a 1e6 K star: the composition check names the default
    (run / "star.in").unlink()
    rep = chk.check_dump(run / "star_00000")
    comp = rep.check("composition")
    assert comp.status == "fail" and "Phantom's default 2.381: no .in file" in comp.message
    assert any(a["kind"] == "default" and a["name"] == "mu" for a in rep.assumptions)


@pytest.mark.parametrize("args", [["check", "{run}/disc_00000", "--set", "mu"], ["check"],
                                  ["check", "{run}/disc_00000", "--tmin", "abc"], ["check", "{run}/empty"],
                                  ["check", "{run}/disc_00000", "--jump-factor", "1"]])
def test_exit_status_usage_errors(run, args):
    (run / "empty").mkdir()
    res = CliRunner().invoke(cli, [a.format(run=run) for a in args])
    assert res.exit_code == chk.EXIT_USAGE, res.output
    assert "Traceback" not in res.output


def test_exit_status_unreadable_wins_over_failed(run):
    bad = _write_bad_star(run)
    (run / "junk_00001").write_bytes(b"not a dump at all")
    res = CliRunner().invoke(cli, ["check", "--brief", str(run / "missing_00000"), str(run / "junk_00001"),
                                   str(bad), str(run / "disc_00000")])
    assert res.exit_code == chk.EXIT_UNREADABLE
    assert "Traceback" not in res.output
    lines = res.output.splitlines()
    assert len(lines) == 4
    assert lines[0].startswith("missing_00000: ERROR") and "no such file" in lines[0]
    assert lines[1].startswith("junk_00001: ERROR")
    assert lines[2].startswith("bad_00000: FAIL") and lines[3].startswith("disc_00000: PASS")
    # an EOS that cannot be evaluated (ieos 6 without sinks) is 'could not be evaluated' too
    res = CliRunner().invoke(cli, ["check", "--brief", str(run / "star_00000"), "--set", "ieos=6"])
    assert res.exit_code == chk.EXIT_UNREADABLE and "ERROR" in res.output
    # without --brief: an unreadable dump's error is said once (its summary line), not again in the details
    res = CliRunner().invoke(cli, ["check", str(run / "missing_00000"), str(run / "disc_00000")])
    assert res.output.count("no such file") == 1 and "disc_00000: ieos 3" in res.output


def test_help_documents_the_exit_statuses():
    res = CliRunner().invoke(cli, ["check", "--help"])
    assert res.exit_code == 0
    for code in ("0  every check passed", "1  a check failed", "2  usage error", "3  a dump could not be read"):
        assert code in res.output
    assert "--json" in res.output and "--tmin" in res.output and "--strict" in res.output
