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


def _quantile_by_full_cumsum(st, q):
    """The bin search of the histogram by one cumulative sum over every bin (the way before block sums)."""
    from phantomeos_cli.analysis import stats

    k = int(math.floor(min(max(float(q), 0.0), 1.0) * (st.n_finite - 1)))
    neg, pos = np.cumsum(st._neg[::-1]), np.cumsum(st._pos)
    if k < neg[-1]:
        b = stats._NBINS - 1 - int(np.searchsorted(neg, k, side="right"))
        return float(np.clip(-stats._bin_centre(b), st.min, st.max))
    k -= int(neg[-1])
    if k < st.n_zero:
        return 0.0
    k -= st.n_zero
    return float(np.clip(stats._bin_centre(int(np.searchsorted(pos, k, side="right"))), st.min, st.max))


@pytest.mark.parametrize("seed", range(4))
def test_block_search_finds_the_bin_a_full_cumulative_sum_finds(seed):
    """Quantiles by block sums then one block's cumulative sum: the same bin, every rank tried, values
    spread over many blocks and crowded into one, both signs, on block edges (powers of two), down to
    subnormals and up to the largest exponents."""
    rng = np.random.default_rng(seed)
    v = np.concatenate([_values(rng, 3001), 2.0 ** rng.integers(-60, 60, 200), -(2.0 ** rng.integers(-5, 5, 50)),
                        1.0 + rng.uniform(0, 1e-3, 300),
                        # the ends of the range (subnormals; the first and last blocks of both signs)
                        5e-324 * rng.integers(1, 50, 20), -5e-324 * rng.integers(1, 50, 20),
                        np.full(40, 2.0 ** -1018), np.full(40, -(2.0 ** 1018)),  # the second block from each end
                        np.full(30, -(2.0 ** 1022)),  # the negatives' first block (largest |x|)
                        2.0 ** rng.integers(1000, 1010, 20), -(2.0 ** rng.integers(1000, 1010, 20)),
                        2.0 ** rng.integers(-1070, 1000, 100) * rng.choice([-1.0, 1.0], 100)])
    st = RunningStats()
    st.update(v)
    for q in np.concatenate([np.linspace(0.0, 1.0, 401), [1e-9, 1 - 1e-9]]):
        assert st.quantile(q) == _quantile_by_full_cumsum(st, q), q


@pytest.mark.parametrize("x", [2.0 ** 1000, 1e300, 2.0 ** -1000, 1e-300, 1e-310, -1e300, -1e-300])
def test_median_of_extreme_magnitudes(x):
    """The median of values near the ends of the double range (a bin's centre was inf or 0 there)."""
    st = RunningStats()
    st.update(np.array([x, x * 2, x * 4] if abs(x) < 1e300 else [x, x / 2, x / 4]))
    want = x * 2 if abs(x) < 1e300 else x / 2
    assert st.median == pytest.approx(want, rel=MEDIAN_RTOL if abs(x) > 1e-308 else 0.5)
