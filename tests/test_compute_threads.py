"""How many threads one compute() call uses by default (parallel.compute_threads): every core, except
one for the few-ns kernels the registry marks thread_split=False (their split and merge cost more than
the kernel; benchmarks/bench_vs_phantom.py); an explicit threads= or $PHANTOM_EOS_THREADS always wins."""
import numpy as np
import pytest

from phantomeos_cli import compute, parallel
from phantomeos_cli.eos import get_model


def test_rule(monkeypatch):
    monkeypatch.delenv(parallel.ENV_VAR, raising=False)
    monkeypatch.setattr(parallel, "available_cores", lambda: 4)
    assert parallel.compute_threads(None, split_pays=False) == 1
    assert parallel.compute_threads(None, split_pays=True) == 4
    assert parallel.compute_threads(3, split_pays=False) == 3
    monkeypatch.setenv(parallel.ENV_VAR, "2")
    assert parallel.compute_threads(None, split_pays=False) == 2
    with pytest.raises(ValueError):
        parallel.compute_threads(0, split_pays=True)


@pytest.mark.parametrize("ieos, expensive", [(1, False), (2, False), (3, True), (12, True), (20, True)])
def test_compute_splits_only_what_pays(monkeypatch, ieos, expensive):
    """compute() asks the pool for ranges only where the split pays (counted at the map call)."""
    monkeypatch.delenv(parallel.ENV_VAR, raising=False)
    monkeypatch.setattr(parallel, "available_cores", lambda: 2)
    calls = []
    real = parallel.map_ordered
    monkeypatch.setattr(parallel, "map_ordered", lambda f, items, th: calls.append(th) or real(f, items, th))
    m = get_model(ieos)
    assert m.thread_split is expensive
    n = 2 * parallel.MIN_SPLIT
    rng = np.random.default_rng(ieos)
    kw = {"u": rng.uniform(1.0, 2.0, n), "xyz": rng.normal(size=(n, 3)) + 3.0}
    compute(ieos, rng.uniform(0.5, 1.0, n), params={"gamma": 5 / 3, "polyk": 1e-3}, **kw)
    assert calls == ([2] if expensive else [])
