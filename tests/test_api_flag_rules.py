"""api.evaluate's generic flag rules after the compiled clean-chunk check (``_nothing_to_flag``): the
flags, masks and values are those of the rules as they were written before (restated here, numpy only),
on clean chunks and on chunks with every kind of problem, one at a time and mixed."""
from __future__ import annotations

import dataclasses
import itertools

import numpy as np
import pytest

from phantomeos_cli.api import (
    FLAG_NONFINITE_INPUT,
    FLAG_RHO_NEGATIVE,
    FLAG_RHO_ZERO,
    _nothing_to_flag,
    evaluate,
    flag_nonfinite_output,
)
from phantomeos_cli.eos import get_model
from phantomeos_cli.eos.registry import EOSState
from phantomeos_cli.params import resolve
from phantomeos_cli.units import Units

QS = ("pressure", "sound_speed", "temperature")


def rules_as_before(model_masks: dict, rho, u, out: dict):
    """The generic rules of api.evaluate as they were (every step in numpy, always run)."""
    masks = {k: np.asarray(v, dtype=bool) for k, v in model_masks.items()}
    out = {k: v.copy() for k, v in out.items()}
    n = rho.shape[0]
    covered = np.zeros(n, dtype=bool)
    for m in masks.values():
        covered |= np.broadcast_to(m, (n,))

    def add(reason, mask):
        mask = mask & ~covered
        if mask.any():
            masks[reason] = mask
            covered[mask] = True

    bad_in = ~np.isfinite(rho)
    if u is not None:
        bad_in |= ~np.isfinite(u)
    add(FLAG_NONFINITE_INPUT, bad_in)
    with np.errstate(invalid="ignore"):
        neg = rho < 0.0
    if neg.any():
        for arr in out.values():
            arr[neg] = np.nan
        add(FLAG_RHO_NEGATIVE, neg)
    add(FLAG_RHO_ZERO, rho == 0.0)
    for q, arr in out.items():
        bad = ~np.isfinite(arr)
        if bad.any():
            add(flag_nonfinite_output(q), bad)
    flag_masks = {k: m for k, m in masks.items() if m.any()}
    return out, flag_masks


def _fake_model(outputs: dict, flags: dict, uses_u: bool):
    """ieos 2's registry entry (it takes u optionally) with a function returning the given arrays."""
    def func(state, p):
        return {**{k: v.copy() for k, v in outputs.items()}, "flags": dict(flags)}

    model = dataclasses.replace(get_model(2), func=func)
    if not uses_u:
        model = dataclasses.replace(model, optional=frozenset())
    return model


PROBLEMS = {
    "rho nan": ("rho", np.nan), "rho inf": ("rho", np.inf), "rho -inf": ("rho", -np.inf), "rho < 0": ("rho", -2.0),
    "rho -0": ("rho", -0.0), "rho 0": ("rho", 0.0), "u nan": ("u", np.nan), "u inf": ("u", np.inf),
    "P nan": ("pressure", np.nan), "P inf": ("pressure", np.inf), "cs nan": ("sound_speed", np.nan),
    "T -inf": ("temperature", -np.inf),
}


def _chunk(rng, n, problems, model_flag):
    rho = 10 ** rng.uniform(-5, 5, n)
    u = 10 ** rng.uniform(-3, 3, n)
    out = {q: rng.uniform(0.1, 10.0, n) for q in QS}
    arrays = {"rho": rho, "u": u, **out}
    for name in problems:
        where, value = PROBLEMS[name]
        arrays[where][rng.integers(0, n, 3)] = value
    flags = {}
    if model_flag == "set":
        m = np.zeros(n, dtype=bool)
        m[rng.integers(0, n, 4)] = True
        flags["model reason"] = m
    elif model_flag == "empty":
        flags["model reason"] = np.zeros(n, dtype=bool)
    elif model_flag == "scalar":
        flags["model reason"] = np.False_
    return rho, u, out, flags


CASES = ([()] + [(k,) for k in PROBLEMS] + [("rho < 0", "P nan"), ("u nan", "rho 0", "cs nan"), ("rho nan", "rho -0")]
         + [tuple(PROBLEMS)])


@pytest.mark.parametrize("uses_u", [True, False])
@pytest.mark.parametrize("model_flag", ["none", "empty", "scalar", "set"])
@pytest.mark.parametrize("problems", CASES, ids=lambda c: "+".join(c) or "clean")
def test_flags_and_values_are_those_of_the_rules_as_before(problems, model_flag, uses_u):
    rng = np.random.default_rng(abs(hash((problems, model_flag, uses_u))) % 2 ** 32)
    for n in (0, 1, 5, 1000):
        if n < 5 and (problems or model_flag == "set"):
            continue
        rho, u, out, flags = _chunk(rng, n, problems, model_flag)
        model = _fake_model(out, flags, uses_u)
        state = EOSState(rho=rho, units=Units(), quantities=frozenset(QS), u=u)
        res = evaluate(model, state, resolve(model, overrides={"gamma": 1.4}), QS)
        want_out, want_masks = rules_as_before(flags, rho, u if uses_u else None, out)
        for q in QS:
            a, b = res[q], want_out[q]
            assert np.array_equal(a.view(np.int64), b.view(np.int64)) or np.array_equal(a, b, equal_nan=True), q
        assert list(res.flag_masks) == list(want_masks)
        for k in want_masks:
            assert np.array_equal(res.flag_masks[k], want_masks[k]), k
        assert res.flags == {k: int(np.count_nonzero(m)) for k, m in want_masks.items()}
        counted = [k for k in problems if uses_u or PROBLEMS[k][0] != "u"]
        if counted or model_flag == "set":
            assert res.flags, "a problem must be flagged"
        else:
            assert not res.flags


def test_a_model_mask_outweighs_the_models_clean_verdict():
    rho, u, out, flags = _chunk(np.random.default_rng(1), 50, (), "set")
    assert not _nothing_to_flag(flags, rho, u, out, True)
    assert _nothing_to_flag({}, rho, u, out, True)


def test_clean_check_sees_every_problem():
    rng = np.random.default_rng(0)
    n = 257
    rho, u, out, _ = _chunk(rng, n, (), "none")
    assert _nothing_to_flag({}, rho, u, out) and _nothing_to_flag({}, rho, None, out)
    assert not _nothing_to_flag({"r": np.eye(1, n, 3, dtype=bool)[0]}, rho, u, out)
    assert _nothing_to_flag({"r": np.zeros(n, bool)}, rho, u, out)
    for (where, value), i in itertools.product(PROBLEMS.values(), (0, 100, n - 1)):
        arrays = {"rho": rho.copy(), "u": u.copy(), **{q: v.copy() for q, v in out.items()}}
        arrays[where][i] = value
        o = {q: arrays[q] for q in QS}
        assert not _nothing_to_flag({}, arrays["rho"], arrays["u"], o), (where, value, i)
        if where == "u":  # u that does not count does not matter
            assert _nothing_to_flag({}, arrays["rho"], None, o)
