"""Statistics of a quantity accumulated chunk by chunk, in memory that does not grow with N.

:class:`RunningStats` counts NaN, +inf, -inf, negative and zero values and keeps the exact min, max
and mass-weighted mean of the finite values, in one compiled pass per chunk.  The median comes from
a histogram of the values' bit patterns: sign, exponent and the top :data:`MANTISSA_BITS` bits of
the mantissa, i.e. bins whose width is at most 2^-8 of their value (4 MB per sign).  The median
returned is the geometric centre of the bin holding it, within a relative :data:`MEDIAN_RTOL`
(0.2%) of the exact median for any N, and exact when every finite value is the same.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..eos.backend import kernel

MANTISSA_BITS = 8
_SHIFT = 52 - MANTISSA_BITS
_NBINS = 1 << (11 + MANTISSA_BITS)  # exponent and top mantissa bits of a positive double
#: relative accuracy of :attr:`RunningStats.median` (half a bin, bins 2^-8 wide at most)
MEDIAN_RTOL = 2.0 ** (-MANTISSA_BITS - 1)
#: bins per block of the quantile search (RunningStats._cumulative)
_QBLOCK = 1024


@kernel
def _accumulate(v, bits, m, use_mass, hist, pos, neg, counts, sums):
    """One pass: counts = [n_nan, n_posinf, n_neginf, n_negative, n_zero], sums = [min, max,
    sum m, sum m x]; histograms of |x| bit patterns for positive and negative finite values.

    ``bits`` is ``v.view(np.int64)``, made by the caller: a ``.view`` inside the kernel makes loading it
    from numba's cache import numba.np.arrayobj (with numpy.ma and numba's string support), about 50 ms of
    every fresh process's start-up (benchmarks/bench_startup.py)."""
    nnan = npinf = nninf = nneg = nzero = 0
    lo, hi, sm, smx = sums[0], sums[1], sums[2], sums[3]
    for i in range(v.shape[0]):
        x = v[i]
        if x - x != 0.0:  # NaN or +-inf
            if x != x:
                nnan += 1
            elif x > 0:
                npinf += 1
            else:
                nninf += 1
            continue
        w = m[i] if use_mass else 1.0
        lo = min(lo, x)
        hi = max(hi, x)
        sm += w
        smx += w * x
        if x == 0.0:
            nzero += 1
        elif x > 0.0:
            if hist:
                pos[bits[i] >> _SHIFT] += 1
        else:
            nneg += 1
            if hist:
                neg[(bits[i] & 0x7FFFFFFFFFFFFFFF) >> _SHIFT] += 1
    counts[0] += nnan
    counts[1] += npinf
    counts[2] += nninf
    counts[3] += nneg
    counts[4] += nzero
    sums[0], sums[1], sums[2], sums[3] = lo, hi, sm, smx


def _bin_centre(b: int) -> float:
    """Geometric centre of histogram bin ``b`` (bit patterns [b << shift, (b + 1) << shift))."""
    lo = np.array([b << _SHIFT], dtype=np.int64).view(np.float64)[0]
    hi = np.array([min((b + 1) << _SHIFT, 0x7FF0000000000000)], dtype=np.int64).view(np.float64)[0]
    # sqrt(lo) * sqrt(hi): lo * hi overflows above 2^512 and underflows below 2^-537 (the centre was then
    # inf or 0, clipped to the max or min of the values)
    return float(math.sqrt(lo) * math.sqrt(hi)) if lo > 0 else float(hi / 2)


@dataclass
class RunningStats:
    n: int = 0
    n_nan: int = 0
    n_posinf: int = 0
    n_neginf: int = 0
    n_negative: int = 0
    n_zero: int = 0
    min: float = math.inf
    max: float = -math.inf
    sum_m: float = 0.0  # total mass of the finite values
    sum_mx: float = 0.0  # mass-weighted sum
    #: keep the histogram the median needs (about 5 ns per value); False: no median
    with_median: bool = True
    _pos: np.ndarray | None = field(default=None, repr=False)
    _neg: np.ndarray | None = field(default=None, repr=False)
    _cum: tuple | None = field(default=None, repr=False, compare=False)

    @property
    def n_finite(self) -> int:
        return self.n - self.n_nan - self.n_posinf - self.n_neginf

    @property
    def n_nonfinite(self) -> int:
        return self.n_nan + self.n_posinf + self.n_neginf

    def update(self, values, mass=None) -> None:
        """Add values (and their masses, for the mass-weighted mean; None: equal weights)."""
        v = np.ascontiguousarray(values, dtype=np.float64).ravel()
        if v.size == 0:
            return
        if self._pos is None:
            size = _NBINS if self.with_median else 1
            self._pos = np.zeros(size, dtype=np.int64)
            self._neg = np.zeros(size, dtype=np.int64)
        m = (np.ascontiguousarray(np.broadcast_to(np.asarray(mass, dtype=np.float64), v.shape))
             if mass is not None else np.empty(0))
        counts = np.zeros(5, dtype=np.int64)
        sums = np.array([math.inf, -math.inf, 0.0, 0.0])
        _accumulate(v, v.view(np.int64), m, mass is not None, self.with_median, self._pos, self._neg, counts, sums)
        self.n += v.size
        self.n_nan += int(counts[0])
        self.n_posinf += int(counts[1])
        self.n_neginf += int(counts[2])
        self.n_negative += int(counts[3] + counts[2])
        self.n_zero += int(counts[4])
        self.min = min(self.min, float(sums[0]))
        self.max = max(self.max, float(sums[1]))
        self.sum_m += float(sums[2])
        self.sum_mx += float(sums[3])

    def merge(self, other: RunningStats) -> None:
        for name in ("n", "n_nan", "n_posinf", "n_neginf", "n_negative", "n_zero", "sum_m", "sum_mx"):
            setattr(self, name, getattr(self, name) + getattr(other, name))
        self.min = min(self.min, other.min)
        self.max = max(self.max, other.max)
        self.with_median = self.with_median and other.with_median
        if other._pos is not None and self.with_median:
            if self._pos is None:
                self._pos, self._neg = other._pos.copy(), other._neg.copy()
            else:
                self._pos += other._pos
                self._neg += other._neg

    @property
    def mean_mass_weighted(self) -> float:
        return self.sum_mx / self.sum_m if self.sum_m > 0 else math.nan

    @property
    def median(self) -> float:
        """The median of the finite values (see the module docstring for its accuracy)."""
        return self.quantile(0.5)

    def _cumulative(self) -> tuple:
        """(cumulative counts per block of :data:`_QBLOCK` bins of the negatives' histogram, largest |x|
        first; of the positives'), computed once per set of values (a run summary asks for the median and
        two quantiles of each quantity).  Block sums read the histograms once and write nothing large; a
        full cumulative sum of both (4 MB each) cost ~7 ms per quantity, most of a small dump's summary."""
        key = (self.n, self.n_negative, self.n_zero)
        if self._cum is None or self._cum[0] != key:
            self._cum = (key, np.cumsum(self._neg.reshape(-1, _QBLOCK).sum(axis=1)[::-1]),
                         np.cumsum(self._pos.reshape(-1, _QBLOCK).sum(axis=1)))
        return self._cum[1], self._cum[2]

    @staticmethod
    def _rank_bin(hist: np.ndarray, blocks: np.ndarray, k: int) -> int:
        """The bin of ``hist`` (in the order of ``blocks``, its cumulative block sums) holding rank ``k``:
        ``searchsorted(cumsum(hist), k, side="right")``, found block first, then inside that block."""
        j = int(np.searchsorted(blocks, k, side="right"))
        if j >= blocks.shape[0]:
            return hist.shape[0]
        before = int(blocks[j - 1]) if j > 0 else 0
        inside = np.cumsum(hist[j * _QBLOCK:(j + 1) * _QBLOCK])
        return j * _QBLOCK + int(np.searchsorted(inside, k - before, side="right"))

    def quantile(self, q: float) -> float:
        """The ``q`` quantile (0..1) of the finite values, from the histogram (the centre of the bin holding
        rank floor(q (n - 1)), within :data:`MEDIAN_RTOL`); ``q`` = 0.5 is :attr:`median`, the lower median
        for an even count."""
        nf = self.n_finite
        if nf == 0:
            return math.nan
        if self.min == self.max:
            return self.min
        if not self.with_median:
            return math.nan
        k = int(math.floor(min(max(float(q), 0.0), 1.0) * (nf - 1)))
        neg, pos = self._cumulative()
        nneg = int(neg[-1])
        if k < nneg:  # among the negatives: the largest |x| comes first
            b = _NBINS - 1 - self._rank_bin(self._neg[::-1], neg, k)
            return float(np.clip(-_bin_centre(b), self.min, self.max))
        k -= nneg
        if k < self.n_zero:
            return 0.0
        k -= self.n_zero
        b = self._rank_bin(self._pos, pos, k)
        return float(np.clip(_bin_centre(b), self.min, self.max))

    def as_dict(self) -> dict:
        """JSON-ready numbers (NaN/inf as None)."""
        def clean(x):
            return x if (isinstance(x, int) or math.isfinite(x)) else None
        return {"n": self.n, "n_nan": self.n_nan, "n_posinf": self.n_posinf, "n_neginf": self.n_neginf,
                "n_negative": self.n_negative, "n_zero": self.n_zero,
                "min": clean(self.min if self.n_finite else math.nan),
                "median": clean(self.median), "max": clean(self.max if self.n_finite else math.nan),
                "mean_mass_weighted": clean(self.mean_mass_weighted)}
