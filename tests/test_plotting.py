"""phantom-eos plots (phantomeos_cli.analysis.plots and `phantom-eos plot`): every kind renders a PNG of the
requested size for native and HDF5 dumps, and the numbers it writes with --data are checked."""
import csv
import hashlib
import os
import shutil
import struct
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner
from phantom_reference import needs_shared

from phantomeos_cli.analysis import display, geometry
from phantomeos_cli.analysis import plots as plotting
from phantomeos_cli.cli import cli
from phantomeos_cli.constants import Rg
from phantomeos_cli.eos.registry import unsupported_ieos
from phantomeos_cli.errors import PhantomEOSError
from phantomeos_cli.io.dump import Dump
from phantomeos_cli.io.read import read_dump
from phantomeos_cli.units import Units

SAMPLES = Path(__file__).resolve().parents[1] / "sample_dumps"
SHARED = Path(__file__).resolve().parents[2] / "shared" / "dumps"
PNG_SIG = b"\x89PNG\r\n\x1a\n"
SMALL = (240, 180)  # small PNGs keep the suite fast
# unyt's au and solar radius (1.4959787075e13, 6.955e10 cm: within 1e-9 and 3e-4 of the IAU values), Julian year
AU_CM, RSUN_CM, YR_S, DAY_S = 1.4959787075e13, 6.955e10, 365.25 * 86400.0, 86400.0


@pytest.fixture
def run(tmp_path):
    for f in SAMPLES.iterdir():
        if f.suffix in ("", ".in") and f.is_file():
            shutil.copy(f, tmp_path / f.name)
    return tmp_path


def _sha(p):
    return hashlib.sha256(Path(p).read_bytes()).hexdigest()


def _png_size(path):
    data = Path(path).read_bytes()
    assert data[:8] == PNG_SIG and data[12:16] == b"IHDR"
    return struct.unpack(">II", data[16:24])


def _assert_png(path, size=SMALL):
    import matplotlib.image as mpimg

    path = Path(path)
    assert path.is_file() and path.stat().st_size > 500
    assert _png_size(path) == size
    img = mpimg.imread(path)
    assert img.shape[:2] == (size[1], size[0])
    assert np.ptp(img[..., :3]) > 0.5  # not blank
    assert not list(path.parent.glob("*.tmp"))


def _read_csv(path):
    with open(path) as fh:
        rows = [r for r in csv.reader(line for line in fh if not line.startswith("#"))]
    head, body = rows[0], rows[1:]
    return {k: np.array([float(r[i]) if k != "dump" else 0.0 for r in body]) for i, k in enumerate(head)}, \
        [r[0] for r in body]


def _variant(dump, name=None, header=None, sinks=None, **cols):
    merged = {k: np.asarray(dump.column(k)) for k in dump.columns}
    merged.update({k: np.asarray(v) for k, v in cols.items()})
    hdr = dict(dump.header)
    hdr.update(header or {})
    path = dump.path if name is None else dump.path.with_name(name)
    return Dump(path, dump.format, hdr, Units.from_header(hdr), columns=merged, index=dump.index,
                sinks=dump.sinks if sinks is None else sinks)


def _ieos6(run):
    """The disc sample turned into an ieos 6 disc: moved to x = 4 around sink 1, a second sink at x = -8."""
    dump = read_dump(run / "disc_00000")
    sinks = {k: np.array([v[0], v[0]]) for k, v in dump.sinks.items()}
    sinks["x"] = np.array([4.0, -8.0])
    sinks["m"] = np.array([1.0, 0.5])
    return _variant(dump, header={"ieos": 6, "isink": 1}, sinks=sinks, x=np.asarray(dump.column("x"), float) + 4.0)


# ------------------------------------------------------------------------------------------ every kind
@pytest.mark.parametrize("kind", ["profile", "hist", "phase", "map"])
def test_every_kind_native(run, kind):
    out, info = plotting.plot(run / "cbdisc_00000", run / f"{kind}.png", kind=kind, size=SMALL, dpi=40,
                              data=run / f"{kind}.csv")
    _assert_png(out)
    assert info["n_shown"] == 3000 and (run / f"{kind}.csv").is_file()


@pytest.mark.skipif(not (SHARED / "disc_ieos3" / "disc_00002.h5").exists(),
                    reason=needs_shared("../shared/dumps/disc_ieos3/disc_00002.h5"))
@pytest.mark.parametrize("kind", ["profile", "hist", "phase", "map"])
def test_every_kind_hdf5(tmp_path, kind):
    dump = SHARED / "disc_ieos3" / "disc_00002.h5"
    out, info = plotting.plot(dump, tmp_path / f"{kind}.png", kind=kind, size=(300, 200), dpi=50,
                              infile=SHARED / "disc_ieos3" / "disc.in")
    _assert_png(out, (300, 200))
    assert info["n_shown"] == 5000


@pytest.mark.skipif(not (SHARED / "star_ieos2" / "star_00002.h5").exists(),
                    reason=needs_shared("../shared/dumps/star_ieos2/star_00002.h5 and star_00000"))
def test_history_native_and_hdf5(tmp_path):
    from phantomeos_cli.analysis.check import check_dump

    dumps = [SHARED / "star_ieos2" / n for n in ("star_00002.h5", "star_00000")]
    out, info = plotting.plot(dumps, tmp_path / "h.png", kind="history", size=SMALL, dpi=40, data=tmp_path / "h.csv",
                              infile=SHARED / "star_ieos2" / "star.in")
    _assert_png(out)
    d, names = _read_csv(tmp_path / "h.csv")
    assert names == ["star_00000", "star_00002.h5"]  # sorted by time
    assert list(d["time_code"]) == pytest.approx([0.0, 1.0])
    utime = read_dump(dumps[1]).header["utime"]
    assert list(d["time_hr"]) == pytest.approx([0.0, utime / 3600.0], rel=1e-12)
    for i, p in enumerate((dumps[1], dumps[0])):
        st = check_dump(p).statistics["temperature"]
        assert d["median"][i] == st["median"] and d["max"][i] == st["max"] and d["min"][i] == st["min"]
        assert d["p16"][i] <= d["median"][i] <= d["p84"][i]


# ------------------------------------------------------------------------------------------ the numbers
def test_profile_of_ieos6_about_its_sink_falls_as_the_law(run, tmp_path):
    six = _ieos6(run)
    out, info = plotting.plot(six, tmp_path / "p.png", kind="profile", quantity="sound_speed", size=SMALL, dpi=40,
                              data=tmp_path / "p.csv", overrides={"ieos": 6})
    _assert_png(out)
    assert info["axis"] == "R" and info["centre"] == "sink 1" and info["law"]
    d, _ = _read_csv(tmp_path / "p.csv")
    ok = d["count"] >= 3
    med, law = d["median"][ok], d["law"][ok]
    assert np.all(np.diff(med) < 0) and np.all(np.diff(law) < 0)  # falls monotonically, as the law
    # the law by hand: cs = sqrt(polyk) R^-q in the mid-plane, polyk = 2/3 RK2, in km/s
    h = six.header
    kms = h["udist"] / h["utime"] / 1e5
    # the law at each bin's median R, where the median is drawn (at the bin's centre a steep law is off by
    # its change over half a bin, which read as a mismatch)
    assert np.all((d["bin_lo"][ok] <= d["r_median"][ok]) & (d["r_median"][ok] <= d["bin_hi"][ok]))
    R_code = d["r_median"][ok] / display.length_unit(six.units, disc=True).factor
    np.testing.assert_allclose(law, np.sqrt(2 / 3 * h["RK2"]) * R_code ** -h["qfacdisc"] * kms, rtol=1e-12)
    np.testing.assert_allclose(med, law, rtol=0.005)  # thin disc: spherical r ~ R
    assert d["count"].sum() == 3000
    # about the origin (the wrong centre for ieos 6) no law is drawn and the radii differ
    _, other = plotting.plot(six, tmp_path / "o.png", kind="profile", centre="0,0,0", size=SMALL, dpi=40,
                             overrides={"ieos": 6})
    assert other["law"] is None and other["centre"] == "(0, 0, 0)"


def test_histogram_counts_sum_to_n(run, tmp_path):
    _, info = plotting.plot(run / "star_00000", tmp_path / "h.png", kind="hist", size=SMALL, dpi=40,
                            data=tmp_path / "h.csv")
    d, _ = _read_csv(tmp_path / "h.csv")
    assert d["count"].sum() == 3000 and len(d["count"]) == 60
    np.testing.assert_array_equal(d["bin_hi"][:-1], d["bin_lo"][1:])
    T = plotting.gather(run / "star_00000").values["temperature"]
    assert d["bin_lo"][0] == T.min() and d["bin_hi"][-1] == pytest.approx(T.max(), rel=1e-15)
    np.testing.assert_array_equal(d["count"], np.histogram(T, bins=np.r_[d["bin_lo"], d["bin_hi"][-1]])[0])


def test_constant_quantity_shows_its_value(run, tmp_path):
    dump = read_dump(run / "disc_00000")
    iso = _variant(dump, header={"ieos": 1})
    fig, info = plotting.histogram_figure(plotting.gather(iso, overrides={"ieos": 1}), size=SMALL, dpi=40)
    assert info["constant"] and list(info["counts"]) == [3000]
    ax = fig.axes[0]
    T = 2 / 3 * dump.header["RK2"] * (dump.header["udist"] / dump.header["utime"]) ** 2 / Rg * 2.381
    fig.canvas.draw()
    labels = [t.get_text() for t in ax.get_xticklabels()]
    assert f"{T:.6g}" in labels and ax.xaxis.get_offset_text().get_text() == ""
    assert f"{T:.6g} K" in ax.get_legend().get_texts()[0].get_text()
    fig, info = plotting.profile_figure(plotting.gather(iso, overrides={"ieos": 1}), size=SMALL, dpi=40)
    fig.canvas.draw()
    assert info["constant"] and fig.axes[0].yaxis.get_offset_text().get_text() == ""
    lo, hi = fig.axes[0].get_ylim()
    assert lo == pytest.approx(0.95 * T) and hi == pytest.approx(1.05 * T)


def test_no_offsets_on_linear_axes(run):
    """Disc radii in cgs (1e13..5e14 cm) and a narrow T range: full tick labels, no offset, no multiplier."""
    g = plotting.gather(run / "disc_00000")
    fig, _ = plotting.profile_figure(g, system="cgs", axis="x", size=SMALL, dpi=40)
    fig.canvas.draw()
    ax = fig.axes[0]
    assert ax.xaxis.get_offset_text().get_text() == "" and ax.yaxis.get_offset_text().get_text() == ""
    assert any("10^{14}" in t.get_text() for t in ax.get_xticklabels())
    assert plotting.tick_text(13.7195) == "13.7195" and plotting.tick_text(2e6) == r"$2\times10^{6}$"
    assert plotting.tick_text(1e-5) == "$10^{-5}$"


def test_phase_mass_fractions(run, tmp_path):
    _, info = plotting.plot(run / "disc_00000", tmp_path / "ph.png", kind="phase", size=SMALL, dpi=40,
                            data=tmp_path / "ph.csv")
    d, _ = _read_csv(tmp_path / "ph.csv")
    assert d["mass_fraction"].sum() == pytest.approx(1.0, rel=1e-12)
    assert info["log_x"] and not info["log_y"]  # rho spans decades, T (36..200 K) does not
    g = plotting.gather(run / "disc_00000")
    rho_cgs = g.values["density"] * g.dump.units.unit_density
    assert d["x_lo"].min() == pytest.approx(rho_cgs.min(), rel=1e-12)
    with pytest.raises(PhantomEOSError, match="phase diagram"):
        plotting.plot(run / "disc_00000", tmp_path / "x.png", kind="phase", quantity="sound_speed")


def test_map_pixels_within_the_particles_range(run, tmp_path):
    _, info = plotting.plot(run / "cbdisc_00000", tmp_path / "m.png", kind="map", size=SMALL, dpi=40,
                            data=tmp_path / "m.csv")
    d, _ = _read_csv(tmp_path / "m.csv")
    T = plotting.gather(run / "cbdisc_00000").values["temperature"]
    v = d["value"]
    fin = v[np.isfinite(v)]
    assert fin.size > 0.3 * v.size and np.isnan(v).any()  # the cavity and corners are blank
    assert fin.min() >= T.min() * (1 - 1e-9) and fin.max() <= T.max() * (1 + 1e-9)  # normalised interpolation
    nx, ny = info["pixels"]
    assert v.size == nx * ny and abs(d["x"]).max() <= 66  # au, a square about the binary's centre of mass


# ------------------------------------------------------------------------------------------ units, axes
def test_physical_units_against_the_cgs_factors(run):
    disc = read_dump(run / "disc_00000").units
    star = read_dump(run / "star_00000").units
    lu = display.length_unit(disc, disc=True)
    assert lu.name == "au" and lu.factor == pytest.approx(disc.udist / AU_CM, rel=1e-9)
    ls = display.length_unit(star)
    assert ls.name == "Rsun" and ls.factor == pytest.approx(star.udist / RSUN_CM, rel=1e-7)
    assert display.time_unit(disc).name == "yr" and display.time_unit(disc).factor == pytest.approx(disc.utime / YR_S)
    assert display.time_unit(star).name == "hr" and display.time_unit(star).factor == pytest.approx(star.utime / 3600)
    day = Units(1.0e12, 1e33, 2.0e4)
    assert display.time_unit(day).name == "day" and display.time_unit(day).factor == pytest.approx(2e4 / DAY_S)
    import unyt  # the time units are plain numbers in display._TIMES: they are unyt's

    for name, _label, seconds, _threshold in display._TIMES:
        assert seconds == float(unyt.unyt_quantity(1.0, name).to("s").value), name
    cs = display.quantity_unit("velocity", disc)
    assert cs.name == "km/s" and cs.factor == pytest.approx(disc.unit_velocity / 1e5, rel=1e-12)
    rho = display.quantity_unit("density", disc)
    assert rho.factor == pytest.approx(disc.unit_density, rel=1e-12)
    assert display.quantity_unit("pressure", disc, "code").factor == 1.0
    one = Units()
    assert display.length_unit(one).name == "code units" and display.time_text(0.1, one) == "t = 0.1 (code units)"


def test_default_axis_and_centre(run):
    disc, star, cb = (plotting.gather(run / n) for n in ("disc_00000", "star_00000", "cbdisc_00000"))
    assert geometry.default_axis(disc.model, disc.xyz, disc.centre.position) == "R"
    assert geometry.default_axis(star.model, star.xyz, star.centre.position) == "r"
    assert cb.centre.label == "the centre of mass of sinks 1 and 2"
    s = cb.sinks
    np.testing.assert_allclose(cb.centre.position, (s[:2, :3] * s[:2, 3:4]).sum(0) / s[:2, 3].sum(), atol=1e-15)
    # a shock tube: the header's box is long in x
    tube = _variant(read_dump(run / "star_00000"), header={"xmin": -40.0, "xmax": 80.0, "ymin": -0.5, "ymax": 0.5,
                                                           "zmin": -0.4, "zmax": 0.4})
    g = plotting.gather(tube)
    assert geometry.default_axis(g.model, g.xyz, g.centre.position, g.dump.header) == "x"
    assert plotting.gather(run / "cbdisc_00000", centre="sink2").centre.position[:2] == pytest.approx(tuple(s[1, :2]))
    assert plotting.gather(run / "star_00000", centre="com").centre.label == "the gas centre of mass"
    for bad in ("sink9", "1,2", "here"):
        with pytest.raises(PhantomEOSError):
            plotting.gather(run / "cbdisc_00000", centre=bad)
    xyz = disc.xyz
    np.testing.assert_allclose(geometry.axis_values(xyz, "R", (1.0, 0, 0)), np.hypot(xyz[:, 0] - 1, xyz[:, 1]))
    np.testing.assert_allclose(geometry.axis_values(xyz, "r", (0, 0, 0)), np.linalg.norm(xyz, axis=1))


def test_radial_profile_against_direct_binning():
    rng = np.random.default_rng(3)
    r = rng.uniform(1.0, 50.0, 4000)
    v = 100.0 * r ** -0.5 * (1 + 0.1 * rng.standard_normal(r.size))
    for log in (False, True):
        prof = plotting.radial_profile(r, v, nbins=12, log=log)
        e = np.geomspace(r.min(), r.max(), 13) if log else np.linspace(r.min(), r.max(), 13)
        for b in range(12):
            sel = (r >= e[b]) & ((r < e[b + 1]) if b < 11 else (r <= e[b + 1]))
            assert prof["count"][b] == sel.sum()
            assert prof["median"][b] == pytest.approx(np.median(v[sel]), rel=1e-12)
        assert prof["count"].sum() == r.size


def test_nan_and_inf_particles_excluded_and_counted(run):
    dump = read_dump(run / "star_00000")
    u = np.array(dump.column("u"), dtype=float)
    u[[0, 10, 20]] = -1.0  # ieos 2: NaN and a flag
    g = plotting.gather(_variant(dump, u=u))
    g.values["temperature"][30] = np.inf
    fig, info = plotting.profile_figure(g, size=SMALL, dpi=40)
    assert info["excluded"] == {"NaN": 3, "inf": 1} and info["n_shown"] == 2996
    assert "3 NaN" in fig.axes[0].get_title() and info["profile"]["count"].sum() == 2996
    _, info = plotting.histogram_figure(g, size=SMALL, dpi=40)
    assert info["counts"].sum() == 2996


def test_refuses_inputs_and_bad_targets(run):
    dump = run / "disc_00000"
    before = _sha(dump)
    with pytest.raises(PhantomEOSError, match="ending in .png"):
        plotting.plot(dump, run / "disc.in")
    with pytest.raises(PhantomEOSError, match="ending in .csv"):
        plotting.plot(dump, run / "a.png", data=run / "a.txt")
    with pytest.raises(PhantomEOSError, match="does not exist"):
        plotting.plot(dump, run / "nowhere" / "a.png")
    with pytest.raises(PhantomEOSError, match="choose one of profile"):
        plotting.plot(dump, run / "a.png", kind="pie")
    assert _sha(dump) == before
    shutil.copy(dump, run / "disc_00000.png")
    with pytest.raises(PhantomEOSError, match="refusing to overwrite an input"):
        plotting.plot(run / "disc_00000.png", run / "disc_00000.png", infile=run / "disc.in")


def test_default_path_and_umask(run):
    out, _ = plotting.plot(run / "disc_00000", size=SMALL, dpi=40)
    assert out == run / "disc_00000.temperature.profile.png"
    umask = os.umask(0)
    os.umask(umask)
    assert out.stat().st_mode & 0o777 == 0o666 & ~umask


# ------------------------------------------------------------------------------------------ CLI
def test_cli_plot_kinds_and_size(run):
    res = CliRunner().invoke(cli, ["plot", str(run / "star_00000"), "--kind", "hist", "-q", "pressure",
                                   "--size", "320x200", "--dpi", "40", "-o", str(run / "P.png"),
                                   "--data", str(run / "P.csv")])
    assert res.exit_code == 0, res.output
    assert "histogram of pressure" in res.output and "data ->" in res.output
    _assert_png(run / "P.png", (320, 200))
    d, _ = _read_csv(run / "P.csv")
    assert d["count"].sum() == 3000
    res = CliRunner().invoke(cli, ["plot", str(run), "--kind", "profile", "--size", "240x180", "--dpi", "40"])
    assert res.exit_code == 0, res.output
    for n in ("cbdisc_00000", "disc_00000", "star_00000"):
        _assert_png(run / f"{n}.temperature.profile.png")
    assert "about sink" not in res.output and "about the centre of mass of sinks 1 and 2" in res.output


def test_cli_history(run):
    shutil.copy(run / "disc_00000", run / "disc_00001")
    res = CliRunner().invoke(cli, ["plot", str(run / "disc_00000"), str(run / "disc_00001"), "--kind", "history",
                                   "--size", "240x180", "--dpi", "40", "--data", str(run / "h.csv")])
    assert res.exit_code == 0, res.output
    _assert_png(run / "disc.temperature.history.png")
    d, names = _read_csv(run / "h.csv")
    assert names == ["disc_00000", "disc_00001"] and d["median"][0] == d["median"][1]


@pytest.mark.parametrize("args, msg, code", [
    (["plot", "{run}/missing_00000"], "no such file", 1),
    (["plot", "{run}/disc_00000", "-o", "{run}/disc_00000"], "ending in .png", 1),
    (["plot", "{run}/star_00000", "--set", f"ieos={unsupported_ieos()}"], "ieos", 1),
    (["plot", "{run}", "-o", "{run}/x.png"], "one dump", 2),
    (["plot", "{run}/disc_00000", "--size", "big"], "WIDTHxHEIGHT", 2),
    (["plot", "{run}/disc_00000", "--centre", "sink7"], "sink", 1),
])
def test_cli_plot_errors_are_one_line(run, args, msg, code):
    res = CliRunner().invoke(cli, [a.format(run=run) for a in args])
    assert res.exit_code == code, res.output
    assert "Traceback" not in res.output and msg in res.output
    if code == 1:
        lines = [x for x in res.output.splitlines() if x.strip()]
        assert len(lines) == 1 and lines[0].startswith("Error:")
    assert not list(run.glob("*.png")) and not list(run.glob(".*.tmp"))
