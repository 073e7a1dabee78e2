"""Closed-form EOS against Phantom's own numbers (../shared/reference), to round-off."""
import numpy as np
import pytest
from phantom_reference import compare, describe, fatal_rows, have_reference, run_reference

from phantomeos_cli.eos import get_model

CLOSED_FORMS = [1, 2, 3, 4, 5, 6, 11, 13, 14]


@pytest.mark.parametrize("ieos", CLOSED_FORMS)
def test_matches_phantom(ieos):
    if not have_reference(ieos):
        pytest.skip("no Phantom reference grid: neither ../shared/reference nor the in-repo tests/data/reference "
                    "(made by tests/data/make_reference_subset.py) is present")
    rows, ours = run_reference(ieos)
    report = compare(rows, ours)
    assert report, "nothing compared"
    tol = get_model(ieos).tolerance
    for name, (err, i, count) in report.items():
        print(f"ieos {ieos} {name}: worst rel err {err:.3g} over {count} rows")
        assert err <= tol, f"ieos {ieos} {name}: rel err {err:.3g} at {describe(rows, i)}"


@pytest.mark.parametrize("ieos", CLOSED_FORMS)
def test_phantom_fatal_cases_are_nan(ieos):
    """Where Phantom stops with a fatal error we return NaN (and count it)."""
    if not have_reference(ieos):
        pytest.skip("no Phantom reference grid: neither ../shared/reference nor the in-repo tests/data/reference "
                    "(made by tests/data/make_reference_subset.py) is present")
    rows, ours = run_reference(ieos)
    fatal = fatal_rows(rows)
    if not fatal.any():
        pytest.skip(f"no fatal rows for ieos {ieos}")
    assert np.all(np.isnan(ours["pressure"][fatal]))
