"""phantom-eos plots (phantomeos_cli.analysis.plots and `phantom-eos plot`), on copies of the sample dumps."""
import hashlib
import os
import shutil
import struct
from pathlib import Path

import numpy as np
import pytest
from click.testing import CliRunner

from phantomeos_cli.analysis import plots as plotting
from phantomeos_cli.cli import cli
from phantomeos_cli.constants import Rg
from phantomeos_cli.errors import PhantomEOSError
from phantomeos_cli.pipeline import recompute_dump

SAMPLES = Path(__file__).resolve().parents[1] / "sample_dumps"
PNG_SIG = b"\x89PNG\r\n\x1a\n"


@pytest.fixture
def run(tmp_path):
    for f in SAMPLES.iterdir():
        if f.suffix in ("", ".in") and f.is_file():
            shutil.copy(f, tmp_path / f.name)
    return tmp_path


def _sha(p):
    return hashlib.sha256(Path(p).read_bytes()).hexdigest()


def _png_size(path):
    """(width, height) from the IHDR chunk, read by hand."""
    data = Path(path).read_bytes()
    assert data[:8] == PNG_SIG
    assert data[12:16] == b"IHDR"
    return struct.unpack(">II", data[16:24])


def _assert_png(path, size=(800, 550)):
    import matplotlib.image as mpimg

    path = Path(path)
    assert path.is_file() and path.stat().st_size > 1000
    assert _png_size(path) == size
    img = mpimg.imread(path)  # matplotlib can read it back
    assert img.shape[:2] == (size[1], size[0])
    assert np.ptp(img[..., :3]) > 0.5  # not a blank image
    assert not list(path.parent.glob("*.tmp"))


def test_profile_png_default_path_and_geometry(run):
    dump = run / "disc_00000"
    before = _sha(dump)
    dr = recompute_dump(dump)
    out, info = plotting.plot(dr)
    assert out == run / "disc_00000.temperature.profile.png"
    _assert_png(out)
    assert _sha(dump) == before
    assert info["geometry"] == "cylindrical" and info["n_shown"] == 3000 and info["excluded"] == {}
    # the disc spans 1..30 au in R: log radius; T 36..200 K: linear
    assert info["log_x"] and not info["log_y"]
    # mode follows the umask like any file the user writes (not mkstemp's 0600)
    umask = os.umask(0)
    os.umask(umask)
    assert out.stat().st_mode & 0o777 == 0o666 & ~umask


def test_geometry_choice(run):
    disc, star, cb = (recompute_dump(run / n) for n in ("disc_00000", "star_00000", "cbdisc_00000"))
    assert plotting.geometry_for(disc) == "cylindrical"   # ieos 3 (and a sink)
    assert plotting.geometry_for(cb) == "cylindrical"     # ieos 14, two sinks
    assert plotting.geometry_for(star) == "spherical"     # ieos 2, no sinks
    assert plotting.geometry_for(disc, "spherical") == "spherical"
    with pytest.raises(PhantomEOSError):
        plotting.geometry_for(disc, "polar")
    xyz = disc.dump.xyz()
    np.testing.assert_allclose(plotting.radius(disc, "cylindrical"), np.hypot(xyz[:, 0], xyz[:, 1]), rtol=1e-15)
    np.testing.assert_allclose(plotting.radius(disc, "spherical"), np.linalg.norm(xyz, axis=1), rtol=1e-15)


def test_quantity_values_units(run):
    dr = recompute_dump(run / "star_00000")
    h = dr.dump.header
    unit_p = h["umass"] / (h["udist"] * h["utime"] ** 2)
    code, lab_code = plotting.quantity_values(dr, "pressure", "code")
    cgs, lab_cgs = plotting.quantity_values(dr, "P", "cgs")
    np.testing.assert_allclose(cgs, code * unit_p, rtol=1e-14)
    assert "dyn/cm^2" in lab_cgs and "code units" in lab_code
    t, lab_t = plotting.quantity_values(dr, "temperature", "cgs")
    # ieos 2: T = (udist/utime)^2/Rg mu (gamma-1) u, with mu = 0.6 from star.in
    uv = h["udist"] / h["utime"]
    np.testing.assert_allclose(t, uv * uv / Rg * 0.6 * (h["gamma"] - 1) * dr.dump.column("u"), rtol=1e-12)
    assert lab_t.endswith("[K]")
    rho, lab_rho = plotting.quantity_values(dr, "density", "cgs")
    assert "g/cm^3" in lab_rho
    np.testing.assert_allclose(rho, dr.density * h["umass"] / h["udist"] ** 3, rtol=1e-14)
    with pytest.raises(PhantomEOSError, match="cannot plot"):
        plotting.quantity_values(dr, "entropy")
    only_p = recompute_dump(run / "star_00000", quantities=["pressure"])
    with pytest.raises(PhantomEOSError, match="no temperature"):
        plotting.quantity_values(only_p, "temperature")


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
            assert prof["p16"][b] == pytest.approx(np.quantile(v[sel], 0.16), rel=1e-12)
            assert prof["p84"][b] == pytest.approx(np.quantile(v[sel], 0.84), rel=1e-12)
        assert prof["count"].sum() == r.size
    # bins of width 24.75: [1, 2] in the first, 100 in the last; bins under min_count get NaN
    sparse = plotting.radial_profile(np.array([1.0, 2.0, 100.0]), np.array([1.0, 3.0, 5.0]), nbins=4, min_count=2)
    assert list(sparse["count"]) == [2, 0, 0, 1]
    assert sparse["median"][0] == 2.0 and np.isnan(sparse["median"][1:]).all()
    assert np.isnan(plotting.radial_profile(np.array([1.0, 2.0, 100.0]), np.ones(3), nbins=4)["median"]).all()


def test_wants_log():
    assert plotting.wants_log(np.geomspace(1, 1000, 200))
    assert not plotting.wants_log(np.linspace(36, 200, 200))
    assert not plotting.wants_log(np.r_[0.0, np.geomspace(1, 1000, 200)])  # a zero: linear
    assert not plotting.wants_log(np.r_[np.full(200, 5.0), 1e6])  # one outlier does not make decades


def test_nan_and_inf_particles_excluded_and_counted(run):
    dr = recompute_dump(run / "disc_00000")
    t = dr.result["temperature"]
    t[[0, 10, 20]] = np.nan
    t[30] = np.inf
    t[40] = -np.inf
    fig, info = plotting.profile_figure(dr)
    assert info["excluded"] == {"NaN": 3, "inf": 2}
    assert info["n_shown"] == 2995
    title = fig.axes[0].get_title()
    assert "3 NaN" in title and "2 inf" in title and "2995 particles" in title
    # the binned medians ignore the excluded particles: the profile counts add up to the shown ones
    assert info["profile"]["count"].sum() == 2995
    fig, info = plotting.histogram_figure(dr)
    assert info["excluded"] == {"NaN": 3, "inf": 2} and info["counts"].sum() == 2995
    assert "3 NaN" in fig.axes[0].get_title()
    out = plotting.plot_histogram(dr, run / "h.png")
    _assert_png(out)


def test_all_nan_still_writes_a_plot(run):
    dr = recompute_dump(run / "star_00000")
    dr.result["temperature"][:] = np.nan
    out, info = plotting.plot(dr, run / "allnan.png")
    assert info["n_shown"] == 0 and info["excluded"] == {"NaN": 3000}
    _assert_png(out)


def test_refuses_inputs_and_bad_targets(run):
    shutil.copy(run / "disc_00000", run / "disc_00000.png")  # a dump whose name looks like a plot
    dump = run / "disc_00000.png"
    before = _sha(dump)
    dr = recompute_dump(dump, infile=run / "disc.in")
    with pytest.raises(PhantomEOSError, match="refusing to overwrite an input"):
        plotting.plot_profile(dr, dump)
    assert _sha(dump) == before
    with pytest.raises(PhantomEOSError, match="ending in .png"):
        plotting.plot_profile(dr, run / "disc.in")
    with pytest.raises(PhantomEOSError, match="does not exist"):
        plotting.plot_profile(dr, run / "nowhere" / "a.png")
    ro = run / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    try:
        with pytest.raises(PhantomEOSError, match="read-only"):
            plotting.plot_profile(dr, ro / "a.png")
        assert list(ro.iterdir()) == []
    finally:
        ro.chmod(0o755)
    with pytest.raises(PhantomEOSError, match="choose profile or hist"):
        plotting.plot(dr, run / "a.png", kind="pie")


def test_atomic_write_keeps_old_file_on_failure(run, monkeypatch):
    from matplotlib.figure import Figure

    dr = recompute_dump(run / "disc_00000")
    out = run / "p.png"
    out.write_bytes(b"old plot")

    def broken(self, fname, **kw):
        Path(fname).write_bytes(b"\x89PNG half")
        raise RuntimeError("disk full")

    monkeypatch.setattr(Figure, "savefig", broken)
    with pytest.raises(RuntimeError):
        plotting.plot_profile(dr, out)
    assert out.read_bytes() == b"old plot"
    assert sorted(p.name for p in run.iterdir() if p.name.startswith(".")) == []


def test_cli_plot_hist_cgs(run):
    out = run / "P.png"
    res = CliRunner().invoke(cli, ["plot", str(run / "cbdisc_00000"), "-q", "pressure", "--kind", "hist",
                                   "--units", "cgs", "-o", str(out)])
    assert res.exit_code == 0, res.output
    assert "histogram of pressure" in res.output and str(out) in res.output
    _assert_png(out)


def test_cli_plot_default_and_radius_override(run):
    res = CliRunner().invoke(cli, ["plot", str(run / "star_00000"), "--radius", "cylindrical", "-q", "sound_speed"])
    assert res.exit_code == 0, res.output
    assert "cylindrical radius" in res.output
    _assert_png(run / "star_00000.sound_speed.profile.png")


def test_cli_plot_nan_counted(run):
    import sarracen

    sdf = sarracen.read_phantom(str(run / "star_00000"))
    sdf.loc[sdf.index[:4], "u"] = -1.0  # ieos 2: Phantom stops on u < 0; we give NaN and a flag
    sarracen.write_phantom(str(run / "bad_00000"), sdf)
    res = CliRunner().invoke(cli, ["plot", str(run / "bad_00000"), "--infile", str(run / "star.in")])
    assert res.exit_code == 0, res.output
    assert "(excluded: 4 NaN)" in res.output
    _assert_png(run / "bad_00000.temperature.profile.png")


@pytest.mark.parametrize("args, msg", [
    (["plot", "{run}/missing_00000"], "no such file"),
    (["plot", "{run}/disc_00000", "-o", "{run}/disc_00000"], "ending in .png"),
    (["plot", "{run}/disc_00000", "-o", "{run}/none/x.png"], "does not exist"),
    (["plot", "{run}/star_00000", "--set", "ieos=99"], "ieos"),
])
def test_cli_plot_errors_are_one_line(run, args, msg):
    res = CliRunner().invoke(cli, [a.format(run=run) for a in args])
    assert res.exit_code == 1
    assert "Traceback" not in res.output
    assert isinstance(res.exception, SystemExit)  # click's clean exit, not an uncaught error
    lines = [x for x in res.output.splitlines() if x.strip()]
    assert len(lines) == 1 and lines[0].startswith("Error:") and msg in lines[0]
    assert not list(run.glob("*.png")) and not list(run.glob(".*.tmp"))
