"""RunningStats (analysis/stats.py): counts, min/max, mass-weighted mean exact; median and quantiles within
MEDIAN_RTOL of numpy's on the same values, chunk by chunk, merged, and after more values arrive."""
import math

import numpy as np
import pytest

from phantomeos_cli.analysis.stats import MEDIAN_RTOL, RunningStats


def _lower_quantile(finite, q):
    s = np.sort(finite)
    return s[int(math.floor(q * (s.size - 1)))]


def _values(rng, n):
    v = rng.lognormal(0.0, 3.0, n) * rng.choice([-1.0, 1.0], n, p=[0.3, 0.7])
    v[rng.integers(0, n, n // 50)] = 0.0
    v[rng.integers(0, n, n // 100)] = np.nan
    v[:3] = [np.inf, -np.inf, np.inf]
    return v


@pytest.mark.parametrize("seed", [0, 1])
def test_counts_exact_and_quantiles_within_the_stated_accuracy(seed):
    rng = np.random.default_rng(seed)
    v = _values(rng, 20001)
    m = rng.uniform(0.5, 2.0, v.size)
    st = RunningStats()
    for a in range(0, v.size, 4096):  # chunk by chunk, as a streamed recompute
        st.update(v[a:a + 4096], m[a:a + 4096])
    fin = np.isfinite(v)
    assert (st.n, st.n_nan, st.n_posinf, st.n_neginf) == (v.size, np.isnan(v).sum(), 2, 1)
    assert st.n_zero == (v == 0).sum() and st.n_negative == (v < 0).sum()
    assert st.min == v[fin].min() and st.max == v[fin].max()
    assert st.mean_mass_weighted == pytest.approx((m[fin] * v[fin]).sum() / m[fin].sum(), rel=1e-12)
    for q in (0.16, 0.5, 0.84, 0.0, 1.0, 0.02):
        want = _lower_quantile(v[fin], q)
        got = st.median if q == 0.5 else st.quantile(q)
        assert got == pytest.approx(want, rel=MEDIAN_RTOL, abs=0.0 if want else 1e-300), q


def test_quantiles_follow_values_added_after_they_were_asked_for():
    """The cumulative histogram is kept between questions; values added (update or merge) afterwards are seen."""
    st = RunningStats()
    st.update(np.full(10, 1.0))
    st.update(np.full(5, 2.0))
    assert st.median == pytest.approx(1.0, rel=MEDIAN_RTOL)
    st.update(np.full(20, 8.0))
    assert st.median == pytest.approx(8.0, rel=MEDIAN_RTOL)
    other = RunningStats()
    other.update(np.full(100, -3.0))
    st.merge(other)
    assert st.median == pytest.approx(-3.0, rel=MEDIAN_RTOL)
    assert st.quantile(0.99) == pytest.approx(8.0, rel=MEDIAN_RTOL)


def test_one_repeated_value_and_nothing_finite():
    st = RunningStats()
    st.update(np.full(7, 2.5))
    assert st.median == 2.5 and st.quantile(0.9) == 2.5
    empty = RunningStats()
    empty.update(np.array([np.nan, np.inf]))
    assert math.isnan(empty.median) and empty.n_nonfinite == 2
