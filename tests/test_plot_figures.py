"""The figures themselves, inspected after a draw: no two visible tick labels overlap (their window
extents on the canvas), every labelled axis says its unit (or 'code units'), log axes and log colour
bars carry enough labelled ticks to read a value; at any data range and figure size."""
import re
import shutil
from pathlib import Path

import numpy as np
import pytest

from phantomeos_cli.analysis import plots as plotting
from phantomeos_cli.analysis.plot_style import _finish, _new_figure, _plain_axis

SAMPLES = Path(__file__).resolve().parents[1] / "sample_dumps"
SHARED = Path(__file__).resolve().parents[2] / "shared" / "dumps"
DEFAULT = dict(size=(800, 550), dpi=100)
SMALLISH = dict(size=(400, 300), dpi=60)
#: labels of axes that count or compare (no unit to give)
UNITLESS = ("particles per bin", "fraction of the gas mass per cell")


@pytest.fixture
def run(tmp_path):
    for f in SAMPLES.iterdir():
        if f.suffix in ("", ".in") and f.is_file():
            shutil.copy(f, tmp_path / f.name)
    return tmp_path


def _shared(*parts):
    p = SHARED.joinpath(*parts)
    if not p.exists():
        pytest.skip("needs ../shared/dumps")
    return p


# ------------------------------------------------------------------------------ the figure inspected
def drawn_tick_labels(axis):
    """(Text, bbox) of the tick labels drawn on ``axis``: visible, with text, their tick inside the view."""
    fig = axis.get_figure(root=True)
    renderer = fig.canvas.get_renderer()
    lo, hi = sorted(axis.get_view_interval())
    tol = 1e-9 * ((hi - lo) or 1.0)
    out = []
    for tick in list(axis.get_major_ticks()) + list(axis.get_minor_ticks()):
        if not (lo - tol <= tick.get_loc() <= hi + tol):
            continue
        for lab in (tick.label1, tick.label2):
            if lab.get_visible() and lab.get_text().strip():
                out.append((lab, lab.get_window_extent(renderer)))
    return out


def overlaps(items):
    """Pairs of labels whose extents share any area."""
    bad = []
    for i in range(len(items)):
        for j in range(i + 1, len(items)):
            (ta, a), (tb, b) = items[i], items[j]
            if a.x0 < b.x1 and b.x0 < a.x1 and a.y0 < b.y1 and b.y0 < a.y1:
                bad.append((ta.get_text(), tb.get_text()))
    return bad


def assert_readable(fig):
    """No two tick labels of one Axes overlap (x and y together), every tick label lies on the canvas,
    and every axis that carries tick labels has a label with its unit in brackets."""
    fig.canvas.draw()
    W, H = fig.canvas.get_width_height()
    for ax in fig.axes:
        both = []
        for axis in (ax.xaxis, ax.yaxis):
            labs = drawn_tick_labels(axis)
            both += labs
            for lab, bb in labs:
                assert bb.x0 >= -1 and bb.y0 >= -1 and bb.x1 <= W + 1 and bb.y1 <= H + 1, \
                    f"tick label {lab.get_text()!r} off the canvas"
            if labs:
                text = axis.get_label_text()
                assert text, f"an axis with ticks {[t.get_text() for t, _ in labs]} has no label"
                assert re.search(r"\[[^\]]+\]", text) or text in UNITLESS, f"axis label without a unit: {text!r}"
        assert not overlaps(both), f"overlapping tick labels: {overlaps(both)}"


def n_labels(axis):
    return len(drawn_tick_labels(axis))


# ------------------------------------------------------------------------------ item 1: any range
@pytest.mark.parametrize("size", [DEFAULT, SMALLISH, dict(size=(240, 180), dpi=40)])
def test_log_axes_never_collide_at_any_range(size):
    """A log x and y axis over ranges from a factor 1.001 to 1e40, at three sizes: no overlap; at
    least two labels wherever the axis is at least 200 px long."""
    for lo, factor in ((1.0, 1.001), (0.4, 7 / 0.4), (3e-6, 7 / 3), (40.0, 5.0), (1e-20, 1e30), (2.2, 1.7),
                       (1e-3, 1e3), (5e4, 20.0), (0.9, 1.25), (1e-40, 1e80)):
        fig = _new_figure(**size)
        ax = fig.add_subplot(1, 1, 1)
        x = np.geomspace(lo, lo * factor, 50)
        ax.plot(x, x[::-1])
        ax.set_xscale("log")
        ax.set_yscale("log")
        ax.set_xlabel("x [cm]")
        ax.set_ylabel("y [cm]")
        _finish(fig)
        assert_readable(fig)
        if size is DEFAULT:
            assert n_labels(ax.xaxis) >= 2 and n_labels(ax.yaxis) >= 2, (lo, factor)


def test_linear_labels_distinct_and_never_collide():
    """Linear axes with long values (1.0e6 .. 1.0004e6): every label distinct (as many digits as the
    neighbours need) and none overlapping."""
    for lo, hi in ((1.0e6, 1.0004e6), (-3.3e-7, 4.1e-7), (123456.0, 123457.5), (0.0, 1e-12)):
        fig = _new_figure(**SMALLISH)
        ax = fig.add_subplot(1, 1, 1)
        ax.plot([lo, hi], [hi, lo])
        for axis in (ax.xaxis, ax.yaxis):
            _plain_axis(axis)
        ax.set_xlabel("x [cm]")
        ax.set_ylabel("y [cm]")
        _finish(fig)
        assert_readable(fig)
        texts = [t.get_text() for t, _ in drawn_tick_labels(ax.xaxis)]
        assert len(set(texts)) == len(texts) >= 2, texts


def test_phase_of_the_sample_star(run):
    for size in (DEFAULT, SMALLISH):
        fig, _ = plotting.phase_figure(plotting.gather(run / "star_00000"), **size)
        assert_readable(fig)


@pytest.mark.parametrize("ieos", [2, 20])
def test_phase_of_a_real_star(ieos):
    """star_ieos2 (and the same dump as ieos 20): matplotlib labelled 3, 4 and 6 x 10^0 side by side."""
    d = _shared("star_ieos2", "star_00002")
    g = plotting.gather(d, infile=d.with_name("star.in"), overrides={"ieos": ieos})
    for system, size in (("physical", DEFAULT), ("code", DEFAULT), ("physical", SMALLISH)):
        fig, info = plotting.phase_figure(g, system=system, **size)
        assert info["log_x"]
        assert_readable(fig)
        if size is DEFAULT:
            assert n_labels(fig.axes[0].xaxis) >= 3


# ------------------------------------------------------------------------------ item 4: colour bar
def test_log_colour_bar_of_a_disc_map_reads_values(run):
    """The disc's T map (a factor ~5): at least five labelled ticks on its log colour bar, plain numbers."""
    fig, info = plotting.map_figure(run / "disc_00000", pixels=60, **DEFAULT)
    assert info["log_c"]
    cbar = fig.axes[1]
    assert_readable(fig)
    texts = [t.get_text() for t, _ in drawn_tick_labels(cbar.yaxis)]
    assert len(texts) >= 5, texts
    values = [float(t) for t in texts]  # in range 1e-3..1e5: plain numbers, no mathtext
    img = info["image"][np.isfinite(info["image"])]
    assert all(img.min() * (1 - 1e-9) <= v <= img.max() * (1 + 1e-9) for v in values)


# ------------------------------------------------------------------------------ item 2: the cloud
def test_point_style_falls_with_n_within_bounds():
    from phantomeos_cli.analysis.plot_cloud import point_style

    ns = [10, 1000, 3000, 10_000, 100_000, 10**6, 10**8]
    styles = [point_style(n) for n in ns]
    assert styles[0] == styles[1] == (10.0, 0.9)
    for (s0, a0), (s1, a1) in zip(styles, styles[1:]):
        assert s1 <= s0 and a1 <= a0 and s1 >= 1.0 and a1 >= 0.1
    assert styles[3][1] < 0.9 * styles[1][1] and styles[-1] == (1.0, 0.1)


def test_profile_cloud_drawn_above_the_band_below_the_median(run):
    """Every particle of the ieos 3 disc drawn (no subsample), over the percentile band (which hid the
    cloud before), under the median and the law."""
    fig, info = plotting.profile_figure(plotting.gather(run / "disc_00000"), **DEFAULT)
    cloud = info["cloud"]
    assert cloud["mode"] == "points" and cloud["artist"].get_offsets().shape == (3000, 2)
    assert cloud["artist"].get_rasterized() and cloud["alpha"] >= 0.4 and "all 3000" in cloud["label"]
    ax = fig.axes[0]
    band = [c for c in ax.collections if c.get_label() == "16-84 percentile"][0]
    lines = {ln.get_label().split(" ")[0]: ln for ln in ax.get_lines()}
    assert band.get_zorder() < cloud["artist"].get_zorder() < lines["median"].get_zorder()
    assert cloud["artist"].get_zorder() < lines["prescribed:"].get_zorder()
    assert_readable(fig)


def test_profile_cloud_beyond_the_scatter_limit_is_a_2d_histogram_of_every_particle(run, monkeypatch):
    from phantomeos_cli.analysis import plot_cloud, plot_style

    monkeypatch.setattr(plot_cloud, "SCATTER_MAX", 1000)
    g = plotting.gather(run / "star_00000")
    fig, info = plotting.profile_figure(g, **DEFAULT)
    cloud = info["cloud"]
    assert cloud["mode"] == "cells" and cloud["artist"].get_rasterized()
    assert cloud["counts"].sum() == 3000 and cloud["counts"].shape == plot_cloud.CELLS
    # the cells against numpy's own 2-D histogram of the same points and edges
    r = np.linalg.norm(g.xyz - g.centre.position, axis=1) * plot_style._length(g, "physical").factor
    unit = plot_style._unit_for(g, "temperature", "physical")
    ref, _, _ = np.histogram2d(r, g.values["temperature"] * unit.factor, bins=[cloud["x_edges"], cloud["y_edges"]])
    assert np.abs(ref - cloud["counts"]).sum() <= 6  # a point on an edge may fall either side by round-off
    assert_readable(fig)


def test_units_of_one_say_code_units(run):
    from phantomeos_cli.analysis import display
    from phantomeos_cli.io.read import read_dump
    from phantomeos_cli.units import Units

    one = Units(1.0, 1.0, 1.0)
    for dim in ("density", "pressure", "velocity"):
        assert display.quantity_unit(dim, one).label == "code units"
        assert display.quantity_unit(dim, one, "code").label == "code units"
    star = read_dump(run / "star_00000").units  # physical units asked as code: the algebra says which
    assert display.quantity_unit("pressure", star, "code").label == r"code units, $u_m/(u_d\,u_t^2)$"


def test_sod_tube_profile_labels_code_units():
    d = _shared("shock_ieos2", "shock_00002")
    for q in ("pressure", "density", "sound_speed"):
        fig, _ = plotting.profile_figure(plotting.gather(d, q), q, **DEFAULT)
        ax = fig.axes[0]
        assert ax.get_ylabel().endswith("[code units]") and "u_" not in ax.get_ylabel()
        assert ax.get_xlabel() == "x [code units]"
        assert_readable(fig)


# ------------------------------------------------------------------------------ item 3: --data
def _profile_csv(path):
    import csv

    lines = Path(path).read_text().splitlines()
    head = [ln[2:] for ln in lines if ln.startswith("# ")]
    rows = list(csv.reader(ln for ln in lines if not ln.startswith("#")))
    return head, {k: np.array([float(r[i]) for r in rows[1:]]) for i, k in enumerate(rows[0])}


@pytest.mark.parametrize("where", ["sample", "shared"])
def test_profile_data_says_where_the_law_is_and_why_bins_are_nan(run, tmp_path, where):
    dump = run / "disc_00000" if where == "sample" else _shared("disc_ieos3", "disc_00002")
    _, info = plotting.plot(dump, tmp_path / "p.png", kind="profile", data=tmp_path / "p.csv", size=(400, 300),
                            dpi=50)
    head, d = _profile_csv(tmp_path / "p.csv")
    text = " ".join(head)
    assert "bin centre" not in text and "median R (r_median)" in text
    assert "fewer than 3 particles (column count)" in text and "nan" in text
    few = d["count"] < 3
    for col in ("r_median", "median", "p16", "p84", "law"):
        assert np.isnan(d[col][few]).all() and np.isfinite(d[col][~few]).all(), col
    if where == "shared":
        assert few.any()  # the inner bins of the real disc hold 2 particles each
    # the law at r_median, not at the bin centre: T ~ r^(-2q) between any two bins
    q = float(plotting.gather(dump).plan.params.get("qfacdisc"))
    ok = np.flatnonzero(~few)
    i, j = ok[0], ok[-1]
    assert d["law"][i] / d["law"][j] == pytest.approx((d["r_median"][i] / d["r_median"][j]) ** (-2 * q), rel=1e-9)
    assert d["law"][i] / d["law"][j] != pytest.approx((d["bin_centre"][i] / d["bin_centre"][j]) ** (-2 * q),
                                                     rel=1e-6)


# ------------------------------------------------------------------------------ item 7: every kind
def _figure(kind, dump, size=DEFAULT, **kw):
    if kind == "map":
        return plotting.map_figure(dump, pixels=kw.pop("pixels", 80), **size, **kw)
    if kind == "history":
        return plotting.history_figure(dump if isinstance(dump, list) else [dump], **size, **kw)
    g = plotting.gather(dump, "density" if kind == "phase" else "temperature",
                        also=("temperature",) if kind == "phase" else (), **kw)
    make = {"profile": plotting.profile_figure, "hist": plotting.histogram_figure,
            "phase": lambda g, **k: plotting.phase_figure(g, "temperature", **k)}[kind]
    return make(g, **size)


@pytest.mark.parametrize("kind,name", [
    ("profile", "disc_00000"), ("profile", "cbdisc_00000"), ("profile", "star_00000"),
    ("hist", "disc_00000"), ("hist", "star_00000"),
    ("phase", "disc_00000"), ("phase", "cbdisc_00000"),
    ("map", "cbdisc_00000"), ("map", "star_00000"),
    ("history", "star_00000"),
])
def test_every_kind_is_readable_on_the_samples(run, kind, name):
    for size in (DEFAULT, SMALLISH) if kind != "map" else (DEFAULT,):
        fig, _ = _figure(kind, run / name, size)
        assert_readable(fig)


@pytest.mark.parametrize("kind", ["profile", "hist", "phase", "map", "history"])
def test_every_kind_is_readable_on_real_dumps(kind):
    cases = [("disc_ieos3", "disc_00002", "disc.in"), ("cbdisc_ieos14", "disc_00002", "disc.in"),
             ("star_ieos12", "star_00002", "star.in"), ("shock_ieos2", "shock_00002", "shock.in"),
             ("sphere_ieos1", "cloud_00002", "cloud.in")]
    for folder, name, infile in cases:
        d = _shared(folder, name)
        if kind == "history":
            fig, _ = plotting.history_figure([d.with_name(name.replace("00002", "00000")), d], infile=d.with_name(infile),
                                             **DEFAULT)
        else:
            fig, _ = _figure(kind, d, infile=d.with_name(infile))
        assert_readable(fig)


# ------------------------------------------------------------------------------ item 7: the slow tier
#: the synthetic native dumps of the slow tier (benchmarks/make_big_dump.py, written chunk by chunk): a
#: locally isothermal disc (ieos 3: h, x, y, z; 28 bytes a particle on disk) and an adiabatic star (ieos 2:
#: h, x, y, z, u; 36 bytes a particle, rho ~ (1 - r^2)^1.5 in solar units)
BIG = {"disc": dict(ieos=3), "star": dict(ieos=2, geometry="star")}


@pytest.fixture(scope="module")
def big_dump(tmp_path_factory):
    """big_dump(geometry, n): the dump, made once per module on first use (in a temporary folder)."""
    import importlib.util

    bench = Path(__file__).resolve().parents[1] / "benchmarks"
    spec = importlib.util.spec_from_file_location("make_big_dump", bench / "make_big_dump.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    where = tmp_path_factory.mktemp("big")
    made = {}

    def get(geometry, n):
        if (geometry, n) not in made:
            made[geometry, n] = mod.make(where, n, **BIG[geometry])
        return made[geometry, n]

    return get


def test_the_big_star_is_a_star(big_dump):
    """The slow tier's star (at a size the default tier affords): a sphere of radius 1 R_sun about the
    origin, 1 M_sun, T falling outwards; the profile is against spherical r in R_sun, and readable."""
    d = big_dump("star", 20_000)
    g = plotting.gather(d)
    r = np.linalg.norm(g.xyz, axis=1)
    # half the mass of rho ~ (1 - r^2)^1.5 lies within 0.5937 (the root of int_0^r s^2 (1-s^2)^1.5 ds = pi/64)
    assert r.max() < 0.995 and np.median(r) == pytest.approx(0.5937, abs=0.01)
    assert g.mass.sum() == pytest.approx(1.0) and g.dump.units.udist == pytest.approx(6.9595e10)
    inner, outer = g.values["temperature"][r < 0.2], g.values["temperature"][r > 0.8]
    assert np.median(inner) > 3 * np.median(outer)
    fig, info = plotting.profile_figure(g, **DEFAULT)
    assert info["axis"] == "r" and info["x_unit"] == "Rsun"
    assert_readable(fig)


#: what a figure may hold at its peak per particle of the dump, beyond its fixed cost (numpy's own
#: allocations, tracemalloc): gather keeps 48 (x, y, z, the quantity, density, mass) and joins one column at a
#: time (+24); the figures add their scaled values and bin indices (this tree: gather 71, profile 16, hist 8, phase 4; before: gather 152, phase 64)
PEAK_PER_PARTICLE = {"gather": 80, "profile": 40, "hist": 24, "phase": 24}


def _peak_bytes(fn, *args, **kwargs):
    import tracemalloc

    tracemalloc.start()
    try:
        out = fn(*args, **kwargs)
        return tracemalloc.get_traced_memory()[1], out
    finally:
        tracemalloc.stop()


def test_plot_memory_per_particle_is_bounded(big_dump, monkeypatch):
    """The peak memory of gathering a star and of each figure, per particle: the rise of the peak between
    a dump of 20 000 and one of 100 000 particles over the rise in N (what does not grow with N cancels),
    with small chunks and blocks so that every N-sized array is the figure's own.  Fails on the tree before
    (the chunks and the joined columns side by side, the centre of mass and the phase diagram on copies
    of every particle, the profile's copies of r and the values)."""
    from phantomeos_cli.analysis import geometry, plot_cloud

    monkeypatch.setattr(geometry, "BLOCK", 1 << 12)
    monkeypatch.setattr(plot_cloud, "BLOCK", 1 << 12)
    monkeypatch.setattr(plot_cloud, "SCATTER_MAX", 1000)  # the profile's cloud as cells at both sizes
    small, large = 20_000, 100_000
    warm = plotting.gather(big_dump("star", 2000))  # compiled, imported, fonts and caches loaded first
    for make in (plotting.profile_figure, plotting.histogram_figure, plotting.phase_figure):
        assert_readable(make(warm, size=(400, 300), dpi=50)[0])
    peaks = {}
    for n in (small, large):
        d = big_dump("star", n)
        peaks[n, "gather"], g = _peak_bytes(plotting.gather, d, chunk=1 << 12)
        for kind, make in (("profile", plotting.profile_figure), ("hist", plotting.histogram_figure),
                           ("phase", plotting.phase_figure)):
            peaks[n, kind], (fig, _) = _peak_bytes(make, g, size=(400, 300), dpi=50)
            assert_readable(fig)
            fig = None
        g = None
    slope = {k: (peaks[large, k] - peaks[small, k]) / (large - small) for k in PEAK_PER_PARTICLE}
    assert slope["gather"] >= 48, slope  # what it keeps: the measurement sees every array
    for k, bound in PEAK_PER_PARTICLE.items():
        assert slope[k] <= bound, (k, slope)


@pytest.mark.slow
@pytest.mark.parametrize("n", [10**6, 10**7], ids=["1e6", "1e7"])
@pytest.mark.parametrize("geometry", ["disc", "star"])
@pytest.mark.parametrize("kind", ["profile", "hist", "phase", "map", "history"])
def test_every_kind_is_readable_at_large_n(big_dump, kind, geometry, n):
    """The same inspection at 1e6 and 1e7 particles, of a disc and a star (the profile's cloud is then a
    2-D histogram of all of them; every particle is counted in the profile, histogram and phase diagram).
    Memory: profile/hist/phase keep ~56 bytes a particle, a map the particles of its window, a history
    nothing per particle.  1e8 is measured in benchmarks/bench_plot_scale.py (docs/perf/bench_plot_scale.md),
    not here: a figure of it takes minutes and ~3.6 GB of disk for the dump."""
    dump = big_dump(geometry, n)
    fig, info = _figure(kind, dump, pixels=200) if kind == "map" else _figure(kind, dump)
    if kind == "profile":
        assert info["axis"] == ("R" if geometry == "disc" else "r")
        assert info["cloud"]["mode"] == "cells" and info["cloud"]["counts"].sum() == n
    if kind in ("profile", "hist", "phase"):
        assert info["n_shown"] == n
    if kind == "hist":
        assert info["counts"].sum() == n
    if kind == "phase":
        assert info["hist"].sum() == pytest.approx(1.0)
    if kind == "map":
        assert info["n_gas"] == n and np.isfinite(info["image"]).mean() > 0.3
    assert_readable(fig)
