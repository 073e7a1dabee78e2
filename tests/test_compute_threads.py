"""How many threads one compute() call uses by default (parallel.compute_threads): every core for an
expensive EOS (iterative or tabulated), one for a closed form, whose split and merge cost more than its
kernel (benchmarks/bench_vs_phantom.py); an explicit threads= or $PHANTOM_EOS_THREADS always wins."""
import numpy as np
import pytest

from phantomeos_cli import compute, parallel
from phantomeos_cli.eos import get_model


def test_rule(monkeypatch):
    monkeypatch.delenv(parallel.ENV_VAR, raising=False)
    monkeypatch.setattr(parallel, "available_cores", lambda: 4)
    assert parallel.compute_threads(None, expensive=False) == 1
    assert parallel.compute_threads(None, expensive=True) == 4
    assert parallel.compute_threads(3, expensive=False) == 3
    monkeypatch.setenv(parallel.ENV_VAR, "2")
    assert parallel.compute_threads(None, expensive=False) == 2
    with pytest.raises(ValueError):
        parallel.compute_threads(0, expensive=True)


@pytest.mark.parametrize("ieos, expensive", [(2, False), (3, False), (12, True), (20, True)])
def test_compute_splits_only_what_pays(monkeypatch, ieos, expensive):
    """compute() asks the pool for ranges only for the expensive EOS (counted at the map call)."""
    monkeypatch.delenv(parallel.ENV_VAR, raising=False)
    monkeypatch.setattr(parallel, "available_cores", lambda: 2)
    calls = []
    real = parallel.map_ordered
    monkeypatch.setattr(parallel, "map_ordered", lambda f, items, th: calls.append(th) or real(f, items, th))
    m = get_model(ieos)
    assert (m.iterative or m.needs_tables) is expensive
    n = 2 * parallel.MIN_SPLIT
    rng = np.random.default_rng(ieos)
    kw = {"u": rng.uniform(1.0, 2.0, n), "xyz": rng.normal(size=(n, 3)) + 3.0}
    compute(ieos, rng.uniform(0.5, 1.0, n), params={"gamma": 5 / 3, "polyk": 1e-3}, **kw)
    assert calls == ([2] if expensive else [])
