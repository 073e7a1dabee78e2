"""compute() on large N evaluates in blocks and can write into the caller's arrays (out=): values bit for bit
those of one evaluation of everything, flags and diagnostics joined; reused buffers first-touch no memory."""
import resource

import numpy as np
import pytest

from phantomeos_cli import api, compute
from phantomeos_cli.errors import ParameterError

UNITS = {"udist": 1.496e13, "umass": 1.989e33, "utime": 5.0226e6}


def inputs(ieos, n, bad=True):
    rng = np.random.default_rng(ieos)
    rho = rng.uniform(1e-10, 1e-8, n)
    u = rng.uniform(1e10, 1e12, n) if ieos == 12 else rng.uniform(0.1, 2.0, n)
    if bad:  # particles every kind of flag is raised for, in different blocks
        rho[[3, n // 2]] = -1.0
        rho[n - 2] = 0.0
        u[[7, n - 5]] = np.nan
    kw = {"u": u, "params": {"gamma": 5 / 3, "polyk": 0.1}}
    if ieos == 12:
        kw["units"] = UNITS
    return rho, kw


def same(a, b):
    assert list(a) == list(b)
    for q in a:
        assert a[q].dtype == b[q].dtype and np.array_equal(a[q].view(np.uint64), b[q].view(np.uint64)), q
    assert a.flags == b.flags
    for k in a.flag_masks:
        assert np.array_equal(a.flag_masks[k], b.flag_masks[k]), k
    for name in ("iterations", "converged"):
        x, y = getattr(a, name), getattr(b, name)
        assert (x is None) == (y is None) and (x is None or np.array_equal(x, y)), name
    assert np.array_equal(a.density, b.density)
    assert a.warnings == b.warnings


@pytest.mark.parametrize("ieos", [1, 2, 12])
@pytest.mark.parametrize("threads", [1, 2])
def test_blocks_are_bit_identical(monkeypatch, ieos, threads):
    n = 10_007
    rho, kw = inputs(ieos, n)
    monkeypatch.setattr(api, "BLOCK", 10 * n)
    whole = compute(ieos, rho, threads=1, **kw)
    assert whole.flags  # the bad particles are flagged
    monkeypatch.setattr(api, "BLOCK", 997)  # 11 blocks, uneven
    monkeypatch.setattr(api.parallel, "MIN_SPLIT", 100)
    calls = []
    real = api.evaluate
    monkeypatch.setattr(api, "evaluate", lambda *a, **k: calls.append(a[1].n) or real(*a, **k))
    blocked = compute(ieos, rho, threads=threads, **kw)
    assert len(calls) == 11 and max(calls) <= 997
    same(blocked, whole)
    if ieos == 12:
        assert blocked.iterations is not None and blocked.converged is not None


def test_out_arrays_are_the_result(monkeypatch):
    n = 5000
    rho, kw = inputs(12, n)
    monkeypatch.setattr(api, "BLOCK", 1024)
    qs = ["pressure", "cs", "temperature"]
    out = api.output_buffers(qs, n, diagnostics=True)
    res = compute(12, rho, quantities=qs, out=out, threads=1, **kw)
    assert res["pressure"] is out["pressure"] and res["sound_speed"] is out["sound_speed"]
    assert res.iterations is out["iterations"] and res.converged is out["converged"]
    monkeypatch.setattr(api, "BLOCK", 10 * n)
    same(res, compute(12, rho, quantities=qs, threads=1, **kw))
    # only some outputs given: the others are allocated
    part = {"temperature": np.empty(n)}
    res2 = compute(12, rho, quantities=qs, out=part, threads=1, **kw)
    assert res2["temperature"] is part["temperature"]
    same(res2, res)


@pytest.mark.parametrize("bad, words", [
    ({"pressure": np.empty(10, dtype=np.float32)}, "float64"),
    ({"pressure": np.empty(9)}, "shape (10,)"),
    ({"pressure": np.empty(20)[::2]}, "C-contiguous"),
    ({"gamma": np.empty(10)}, "not one of the quantities"),
    ({"iterations": np.empty(10)}, "integer"),
    ([np.empty(10)], "mapping"),
])
def test_out_refused_with_a_reason(bad, words):
    with pytest.raises(ParameterError, match=words.replace("(", r"\(").replace(")", r"\)")):
        compute(2, np.ones(10), u=np.ones(10), params={"gamma": 5 / 3}, quantities=["pressure"], out=bad)


def test_reused_buffers_fault_in_no_memory():
    """The first-touch hypothesis, counted: a repeated call with out= takes (nearly) no minor page faults,
    where fresh output arrays take one per page of every output (load-independent counts).  The process opts
    in to glibc keeping the blocks' memory, as the command line does (the library leaves it to its caller)."""
    from phantomeos_cli.memory import keep_block_memory

    keep_block_memory()
    n = 2_000_000
    rho, kw = inputs(2, n, bad=False)
    qs = ["pressure", "sound_speed"]
    out = api.output_buffers(qs, n)
    compute(2, rho, quantities=qs, out=out, threads=1, **kw)  # compiled, heap warmed

    def faults(**extra):
        a = resource.getrusage(resource.RUSAGE_THREAD).ru_minflt
        compute(2, rho, quantities=qs, threads=1, **kw, **extra)
        return resource.getrusage(resource.RUSAGE_THREAD).ru_minflt - a

    pages_of_one_output = n * 8 // 4096
    assert faults(out=out) < pages_of_one_output / 50
    fresh = faults()
    assert fresh > 0  # the counter sees first touches (huge pages: fewer, but not none)
