"""--select on EOS outputs and derived quantities (issue 20): the same rows as filtering a full recompute
(bit for bit), the column-only terms decided before the EOS, quantities computed for the selection and
not written, and one-line errors for a quantity the EOS cannot give."""
from pathlib import Path

import h5py
import numpy as np
import pytest
from click.testing import CliRunner

from phantomeos_cli import api
from phantomeos_cli.cli import cli
from phantomeos_cli.errors import ParameterError
from phantomeos_cli.pipeline import plan, recompute_dump

SAMPLES = Path(__file__).resolve().parents[1] / "sample_dumps"
DATA = Path(__file__).resolve().parent / "data"
STAR = SAMPLES / "star_00000"  # ieos 2
STAR12 = DATA / "star_ieos12_small" / "star_00002"
DISC = DATA / "mpidisc_ieos3" / "disc_00000"


@pytest.fixture(scope="module")
def star_full():
    return recompute_dump(STAR, quantities=["pressure", "temperature", "sound_speed", "entropy", "x_HII"])


def _median(a):
    return float(np.median(a))


def _check_equal(sel, full, want, qs):
    assert want.any() and not want.all()
    np.testing.assert_array_equal(sel.index, full.index[want])
    np.testing.assert_array_equal(sel.density, full.density[want])
    assert tuple(sel.result) == tuple(qs)
    for q in qs:
        np.testing.assert_array_equal(sel.result[q], full.result[q][want], err_msg=q)


@pytest.mark.parametrize("case", ["T", "entropy", "x_HII and R", "or", "cs alias"])
def test_selection_on_eos_values_equals_filtered_full_recompute(star_full, case):
    r = star_full.result
    T, s, x, cs = r["temperature"], r["entropy"], r["x_HII"], r["sound_speed"]
    d = star_full.dump
    rows = np.searchsorted(d.index, star_full.index)
    R = np.hypot(np.asarray(d.column("x"))[rows], np.asarray(d.column("y"))[rows])
    expr, want = {
        "T": (f"T > {_median(T)!r}", T > _median(T)),
        "entropy": (f"entropy < {_median(s)!r}", s < _median(s)),
        "x_HII and R": (f"x_HII > {_median(x)!r} and R < 0.5", (x > _median(x)) & (R < 0.5)),
        "or": (f"temp > {_median(T)!r} or R < 0.3", (T > _median(T)) | (R < 0.3)),
        "cs alias": (f"0.5 * {_median(cs)!r} < c_s < {_median(cs)!r}", (cs > 0.5 * _median(cs)) & (cs < _median(cs))),
    }[case]
    sel = recompute_dump(STAR, quantities=["pressure"], select=expr, chunk=257)
    _check_equal(sel, star_full, want, ("pressure",))
    assert sel.attrs["selection"] == expr


def test_column_terms_are_decided_before_the_eos(star_full, monkeypatch):
    x = star_full.result["x_HII"]
    seen = []
    real = api.evaluate

    def spy(model, state, p, qs, **kw):
        seen.append((state.n, qs))
        return real(model, state, p, qs, **kw)

    monkeypatch.setattr(api, "evaluate", spy)
    pl = plan(STAR, quantities=["pressure"], select=f"R < 0.5 and x_HII > {_median(x)!r} and index < 2000")
    assert pl.before is not None and pl.before.names == {"R", "index"}
    assert pl.after.quantities == ("x_HII",) and pl.eos_quantities == ("pressure", "x_HII")
    assert "x" in pl.selection_columns and "u" not in pl.selection_columns
    parts = list(pl.results(chunk=10_000, threads=1))
    d = star_full.dump
    rows = np.searchsorted(d.index, star_full.index)
    R = np.hypot(np.asarray(d.column("x"))[rows], np.asarray(d.column("y"))[rows])
    pre = (R < 0.5) & (star_full.index < 2000)
    assert sum(n for n, _ in seen) == int(pre.sum())  # the EOS saw only the rows the column terms keep
    assert all(qs == ("pressure", "x_HII") for _, qs in seen)
    assert sum(p.n for p in parts) == int((pre & (x > _median(x))).sum())
    assert all(tuple(p.result) == ("pressure",) for p in parts)


def test_a_selection_without_eos_names_is_unchanged():
    pl = plan(STAR, select="R < 0.5")
    assert pl.after is None and pl.before is pl.selection and pl.eos_quantities == pl.quantities


def test_a_non_condition_term_keeps_python_semantics(star_full):
    # 'R < 0.5 and T' is true where R < 0.5 and T != 0: not split, evaluated whole after the EOS
    pl = plan(STAR, select="R < 0.5 and T")
    assert pl.before is None and pl.after is not None
    sel = recompute_dump(STAR, quantities=["temperature"], select="R < 0.5 and T")
    d = star_full.dump
    rows = np.searchsorted(d.index, star_full.index)
    R = np.hypot(np.asarray(d.column("x"))[rows], np.asarray(d.column("y"))[rows])
    np.testing.assert_array_equal(sel.index, star_full.index[(R < 0.5) & (star_full.result["temperature"] != 0)])


def test_ieos12_beta_rad_and_entropy():
    full = recompute_dump(STAR12, quantities=["temperature", "beta_rad", "entropy"])
    b = full.result["beta_rad"]
    sel = recompute_dump(STAR12, quantities=["temperature", "entropy"], select=f"beta_rad >= {_median(b)!r}",
                         chunk=100)
    _check_equal(sel, full, b >= _median(b), ("temperature", "entropy"))


def test_mach_selection_uses_annuli_of_the_column_part():
    full = recompute_dump(DISC, quantities=["sound_speed", "h_over_r"])
    hr = full.result["h_over_r"]
    med = _median(hr[np.isfinite(hr)])
    sel = recompute_dump(DISC, quantities=["sound_speed"], select=f"h_over_r < {med!r}", chunk=300)
    _check_equal(sel, full, hr < med, ("sound_speed",))


@pytest.mark.parametrize("expr, words", [
    ("x_H2 > 0.5", "cannot give x_H2: only ieos 20"),
    ("e_rec > 0", "cannot give e_rec"),
    ("kappa_bar > 1", "cannot give kappa_bar"),
    ("beta_rad > 0.1", "cannot give beta_rad"),
])
def test_a_quantity_the_eos_cannot_give_is_one_line(expr, words):
    with pytest.raises(ParameterError, match=words) as e:
        plan(STAR, select=expr)
    assert "\n" not in str(e.value) and str(STAR) in str(e.value) and "--select uses" in str(e.value)


def test_unknown_name_lists_the_eos_values():
    with pytest.raises(ParameterError, match="unknown column 'foo'.*EOS outputs and derived quantities"):
        plan(STAR, select="foo > 1")


def test_cli_writes_only_the_asked_quantities_and_errors_in_one_line(tmp_path, star_full):
    x = star_full.result["x_HII"]
    out = tmp_path / "o.h5"
    res = CliRunner().invoke(cli, ["recompute", str(STAR), "-q", "pressure", "--select",
                                   f"x_HII > {_median(x)!r}", "-o", str(out)])
    assert res.exit_code == 0, res.output
    with h5py.File(out) as f:
        assert "pressure" in f and "x_HII" not in f and "temperature" not in f
        np.testing.assert_array_equal(f["pressure"][()], star_full.result["pressure"][x > _median(x)])
    bad = CliRunner().invoke(cli, ["recompute", str(STAR), "--select", "x_H2 > 0.5", "-o", str(tmp_path / "b.h5")])
    assert bad.exit_code != 0 and "cannot give x_H2" in bad.output
    assert "Traceback" not in bad.output and not (tmp_path / "b.h5").exists()


def test_flags_and_strict_count_only_selected_particles():
    # u < 0 on 100 rows of a frame: ieos 2 flags them (NaN T); 'T > 0' leaves them out, so --strict passes
    import sarracen

    from phantomeos_cli.errors import StrictModeError

    sdf = sarracen.read_phantom(str(STAR))
    sdf.loc[sdf.index[:100], "u"] = -1.0
    infile = SAMPLES / "star.in"
    full = recompute_dump(sdf, quantities=["temperature"], infile=infile)
    assert sum(full.result.flags.values()) == 100
    sel = recompute_dump(sdf, quantities=["pressure"], infile=infile, select="T > 0", strict=True)
    assert sel.result.flags == {} and len(sel.index) == 2900
    np.testing.assert_array_equal(sel.index, full.index[100:])
    with pytest.raises(StrictModeError, match="100 particle"):
        recompute_dump(sdf, quantities=["pressure"], infile=infile, select="not T > 0", strict=True)
    part = recompute_dump(sdf, quantities=["pressure"], infile=infile, select="index <= 150 and not T > 0")
    assert sum(part.result.flags.values()) == 100 and len(part.index) == 100
