"""Stored pressure/temperature columns vs recomputed values: the report, its attrs, the CLI line."""
import json

import h5py
import numpy as np
import pytest
from click.testing import CliRunner
from phantom_reference import DUMPS, needs_shared
from test_hdf5_reader import UNITS, write_current_layout

from phantomeos_cli.analysis.stored import STORED_RTOL, compare_stored, summary_line
from phantomeos_cli.cli import cli
from phantomeos_cli.constants import Rg
from phantomeos_cli.eos import supported
from phantomeos_cli.pipeline import recompute_dump

GAMMA, MU = 5.0 / 3.0, 0.6


def _truth(h, u, m=1e-3):
    rho = m * (1.2 / np.asarray(h, np.float32).astype(np.float64)) ** 3
    P = (GAMMA - 1.0) * rho * u
    vel = UNITS["udist"] / UNITS["utime"]
    T = vel * vel / Rg * MU * P / rho
    return P, T


def _dump(tmp_path, rng, *, stored_p=None, stored_t=None, n=200, name="star_00004.h5"):
    h = rng.uniform(0.1, 0.3, n)
    h[3] = -h[3]  # one accreted particle: not compared
    u = rng.uniform(1.0, 2.0, n)
    P, T = _truth(h, u)
    parts = {"u": u}
    if stored_p is not None:
        parts["pressure"] = stored_p(P)
    if stored_t is not None:
        parts["temperature"] = stored_t(T)
    f = write_current_layout(tmp_path / name, xyz=rng.normal(size=(n, 3)), h=h, particles=parts,
                             massoftype=[1e-3], npartoftype=[n], ieos=np.int32(2), gamma=GAMMA)
    (tmp_path / "star.in").write_text(f"ieos = 2\nmu = {MU}\n")
    return f, h, P, T


def test_report_counts_and_worst(tmp_path):
    rng = np.random.default_rng(3)
    n = 200
    bump = np.full(n, 1.0 + 2e-3)  # an expected mid-step-like offset
    bump[[10, 50]] = [1.05, 0.9]  # two real disagreements (5 %, 10 %)

    f, h, P, T = _dump(tmp_path, rng, stored_p=lambda P: P * bump, stored_t=lambda T: T.copy(), n=n)
    dr = recompute_dump(f)
    rp = dr.stored["pressure"]
    keep = h > 0
    want = np.abs(P[keep] - P[keep] * bump[keep]) / (P[keep] * bump[keep])
    assert rp["max_rel_diff"] == pytest.approx(want.max(), rel=1e-9)
    assert rp["max_rel_diff"] == pytest.approx(0.1 / 0.9, rel=1e-9)
    assert rp["n_over"] == 2 and rp["n_compared"] == n - 1 and rp["worst_index"] == 51
    assert rp["rtol"] == STORED_RTOL
    assert dr.stored["temperature"]["max_rel_diff"] < 1e-14 and dr.stored["temperature"]["n_over"] == 0
    line = summary_line(dr.stored)
    assert "2 pressure" in line and "more than expected" in line


def test_tolerance_argument_and_zero_nan(tmp_path):
    rng = np.random.default_rng(4)

    def stored_t(T):
        T = T * (1 + 5e-4)
        T[0], T[1] = np.nan, 0.0  # NaN: skipped; stored 0 with nonzero recomputed: infinite
        return T

    f, h, P, T = _dump(tmp_path, rng, stored_t=stored_t)
    dr = recompute_dump(f)
    assert "pressure" not in dr.stored
    r = dr.stored["temperature"]
    assert r["n_skipped"] == 1 and r["max_rel_diff"] == np.inf and r["n_over"] == 1
    again = compare_stored(dr.dump, dr.index, dr.result, rtol=1e-4)
    assert again["temperature"]["n_over"] == r["n_compared"]  # every 5e-4 offset is over 1e-4
    assert json.loads(dr.attrs["stored_comparison"])["temperature"]["max_rel_diff"] == "inf"


def test_nothing_stored_nothing_reported(tmp_path):
    f, *_ = _dump(tmp_path, np.random.default_rng(5))
    dr = recompute_dump(f)
    assert dr.stored == {} and "stored_comparison" not in dr.attrs and summary_line(dr.stored) is None
    assert recompute_dump(f, compare_stored=False).stored == {}


def test_quantity_subset_compares_only_what_was_recomputed(tmp_path):
    rng = np.random.default_rng(6)
    f, *_ = _dump(tmp_path, rng, stored_p=lambda P: P.copy(), stored_t=lambda T: T.copy())
    dr = recompute_dump(f, quantities=["temperature"])
    assert list(dr.stored) == ["temperature"]


def test_cli_line_and_attrs(tmp_path):
    rng = np.random.default_rng(8)
    f, *_ = _dump(tmp_path, rng, stored_p=lambda P: P * (1 + 1e-3))
    out = tmp_path / "o.h5"
    res = CliRunner().invoke(cli, ["recompute", str(f), "-o", str(out)])
    assert res.exit_code == 0, res.output
    lines = [ln for ln in res.output.splitlines() if "stored vs recomputed" in ln]
    assert len(lines) == 1 and "expected" in lines[0] and "mid-step" in lines[0] and "0.001" in lines[0]
    with h5py.File(out) as h:
        rep = json.loads(h.attrs["stored_comparison"])
    assert rep["pressure"]["n_over"] == 0 and rep["pressure"]["max_rel_diff"] == pytest.approx(1e-3 / (1 + 1e-3))


@pytest.mark.skipif(not (DUMPS / "star_ieos12" / "star_00000").is_file(),
                    reason=needs_shared("../shared/dumps/star_ieos12/star_00000 and star_00002"))
@pytest.mark.skipif(12 not in supported(), reason="ieos 12 not implemented")
def test_real_ieos12_dumps_within_documented_offsets():
    first = recompute_dump(DUMPS / "star_ieos12" / "star_00000").stored
    last = recompute_dump(DUMPS / "star_ieos12" / "star_00002").stored
    for q in ("pressure", "temperature"):
        assert first[q]["max_rel_diff"] < 1e-5, first  # float64 h vs float32 h only
        assert 1e-5 < last[q]["max_rel_diff"] < 3e-3, last  # mid-step values
        assert first[q]["n_over"] == 0 and last[q]["n_over"] == 0
