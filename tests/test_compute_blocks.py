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


def _spy_outputs(monkeypatch, module):
    """Record the arrays a family's kernels were handed to fill (its common.outputs call)."""
    handed = []
    real = module.outputs

    def spy(n, k, state=None):
        arrs = real(n, k, state)
        handed.append(arrs)
        return arrs

    monkeypatch.setattr(module, "outputs", spy)
    return handed


@pytest.mark.parametrize("ieos, kw", [
    (21, {"temperature": np.where(np.arange(3000) % 3 == 0, 1e4, 20.0), "params": {"polyk": 0.1, "mu": 2.38}}),
    (2, {"u": np.linspace(0.1, 2.0, 3000), "params": {"gamma": 5 / 3}}),
])
@pytest.mark.parametrize("threads", [1, 2])
def test_kernels_write_into_the_destination(monkeypatch, ieos, kw, threads):
    """Each block's kernel fills views of the out= (or result) arrays itself: no block-sized arrays to copy
    from.  Values bit for bit those of one evaluation of everything."""
    from phantomeos_cli.eos import hiir, ideal

    n = 3000
    rho = np.random.default_rng(1).uniform(1e-10, 1e-8, n)
    whole = compute(ieos, rho, threads=1, **kw)
    handed = _spy_outputs(monkeypatch, hiir if ieos == 21 else ideal)
    monkeypatch.setattr(api, "BLOCK", 700)
    monkeypatch.setattr(api.parallel, "MIN_SPLIT", 100)
    out = api.output_buffers(["pressure", "sound_speed", "temperature"], n)
    res = compute(ieos, rho, out=out, threads=threads, **kw)
    assert len(handed) == 5
    for arrs in handed:
        for q, a in zip(("pressure", "sound_speed", "temperature"), arrs):
            assert np.shares_memory(a, out[q]), q
    same(res, whole)
    handed.clear()
    fresh = compute(ieos, rho, threads=threads, **kw)  # no out=: the result arrays, likewise
    assert all(np.shares_memory(arrs[0], fresh["pressure"]) for arrs in handed) and len(handed) == 5
    same(fresh, whole)


def test_destination_that_is_an_input_is_filled_after_the_kernel(monkeypatch):
    """out= given the input rho itself (P in place of rho): the kernels get arrays of their own, so
    every particle's rho is read before its P replaces it; the values are those of separate arrays."""
    from phantomeos_cli.eos import isothermal

    n = 3000
    rho = np.random.default_rng(2).uniform(1e-10, 1e-8, n)
    expect = compute(1, rho.copy(), params={"polyk": 0.1}, quantities=["pressure"])["pressure"]
    handed = _spy_outputs(monkeypatch, isothermal)
    monkeypatch.setattr(api, "BLOCK", 700)
    buf = rho.copy()
    res = compute(1, buf, params={"polyk": 0.1}, quantities=["pressure"], out={"pressure": buf})
    assert res["pressure"] is buf and np.array_equal(buf, expect)
    assert handed and not any(np.shares_memory(arrs[0], buf) for arrs in handed)
    # a per-particle parameter array as a destination: likewise
    mu = np.full(n, 2.38)
    res = compute(1, rho, params={"polyk": 0.1, "mu": mu}, quantities=["temperature"], out={"temperature": mu})
    assert np.array_equal(mu, compute(1, rho, params={"polyk": 0.1, "mu": 2.38}, quantities=["temperature"])
                          ["temperature"])


def test_outputs_takes_the_states_destination():
    from phantomeos_cli.eos.common import outputs
    from phantomeos_cli.eos.registry import EOSState
    from phantomeos_cli.units import Units

    a, c = np.empty(4), np.empty(5)
    st = EOSState(rho=np.ones(4), units=Units.from_mapping(None), quantities=frozenset(),
                  out={"pressure": a, "temperature": c})
    p, cs, t = outputs(4, 3, st)
    assert p is a and cs is not a and t is not c and t.shape == (4,)  # wrong length: a new array
    assert all(x.shape == (4,) for x in outputs(4, 3))


def test_composition_array_given_as_a_destination():
    """An out= array that is also compute(composition=)'s X: the kernel must not write T into X before the
    ionisation fractions read it (found by a red-team pass of the in-place writes)."""
    rho, u = np.array([1e-3, 2e-3, 3e-3]), np.ones(3)
    kw = dict(u=u, params={"gamma": 5 / 3}, quantities=["temperature", "x_HII"])
    want = compute(2, rho, composition={"X": np.full(3, 0.7), "Z": 0.02}, **kw)
    X = np.full(3, 0.7)
    got = compute(2, rho, out={"temperature": X}, composition={"X": X, "Z": 0.02}, **kw)
    assert np.array_equal(got["x_HII"], want["x_HII"]) and np.array_equal(got["temperature"], want["temperature"])


def test_a_failed_call_leaves_the_destination_untouched():
    """A derived quantity that fails after the EOS kernel ran (mach needs velocities compute() does not take):
    the caller's out= array keeps what it held, as before the kernels wrote in place."""
    from phantomeos_cli.errors import PhantomEOSError

    cs = np.full(3, -1.0)
    with pytest.raises(PhantomEOSError):
        compute(2, np.array([1e-3, 2e-3, 3e-3]), u=np.ones(3), params={"gamma": 5 / 3},
                quantities=["sound_speed", "mach"], out={"sound_speed": cs})
    assert np.array_equal(cs, [-1.0, -1.0, -1.0])


def test_per_particle_composition_over_several_blocks(monkeypatch):
    """compute(composition={'X': array}) with N over one block: each block gets its particles' X (the whole
    array went to every block, and broadcasting it to the block failed)."""
    n = 50
    rng = np.random.default_rng(3)
    rho, u = rng.uniform(1e-3, 1e-2, n), rng.uniform(0.5, 2.0, n)
    X = rng.uniform(0.5, 0.75, n)
    kw = dict(u=u, params={"gamma": 5 / 3}, quantities=["temperature", "x_HII"], composition={"X": X, "Z": 0.02},
              units=UNITS)
    whole = compute(2, rho, **kw)
    monkeypatch.setattr(api, "BLOCK", 7)
    same(compute(2, rho, **kw), whole)


@pytest.mark.parametrize("shift", [1, -1])
def test_destination_overlapping_an_input_in_part_is_refused(shift):
    """out= a shifted view of the buffer rho lives in: which block's P lands on which rho would depend on
    the blocks' order (on two threads, a race); refused with the reason, the input untouched."""
    n = 100
    buf = np.random.default_rng(4).uniform(1e-3, 1e-2, n + 1)
    rho = buf[1:] if shift == 1 else buf[:-1]
    out = buf[:-1] if shift == 1 else buf[1:]
    before = buf.copy()
    with pytest.raises(ParameterError, match=r"out\['pressure'\] overlaps rho in part"):
        compute(1, rho, params={"polyk": 0.1}, quantities=["pressure"], out={"pressure": out})
    assert np.array_equal(buf, before)
    two = np.empty(n + 1)
    with pytest.raises(ParameterError, match=r"overlaps out\['sound_speed'\] in part"):
        compute(1, np.ones(n), params={"polyk": 0.1}, quantities=["pressure", "cs"],
                out={"pressure": two[:-1], "sound_speed": two[1:]})
