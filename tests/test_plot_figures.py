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
    for system in ("physical", "cgs", "code"):
        for size in (DEFAULT, SMALLISH):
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
