"""compute() as a forgiving API (issue 8): parameters of other ieos ignored and listed, unknown
names refused with a suggestion, Phantom's variable names as aliases, integer ieos only, units
validated, a single string is one quantity, errors are ValueError/OSError too, and the result says
which ieos and units its arrays are in."""
import numpy as np
import pytest

import phantomeos_cli as pe
from phantomeos_cli.errors import (
    DumpReadError,
    MissingInputError,
    ParameterError,
    PhantomEOSError,
    TableNotFoundError,
    UnsupportedEOSError,
)

XYZ = np.array([[1.0, 0.0, 0.0], [2.0, 0.0, 0.0]])
DISC_UNITS = {"udist": 1.496e13, "umass": 1.9891e33, "utime": 5.0226e6}


def test_one_parameter_set_serves_every_ieos():
    params = {"gamma": 1.0, "polyk": 1.0, "qfacdisc": 0.5, "mu": 2.381}
    r3 = pe.compute(3, np.ones(2), xyz=XYZ, params=params)
    assert sorted(r3.params.ignored) == ["gamma"]
    np.testing.assert_array_equal(r3["pressure"], [1.0, 2.0 ** -1.0])
    r2 = pe.compute(2, np.ones(2), u=np.ones(2), params={**params, "gamma": 1.4})
    assert r2.params.ignored == ["qfacdisc"]
    np.testing.assert_allclose(r2["pressure"], 0.4, rtol=1e-15)


def test_unknown_name_suggests_the_nearest():
    with pytest.raises(ParameterError, match=r"unknown parameter 'polyK' \(did you mean polyk\?\)"):
        pe.compute(3, np.ones(2), xyz=XYZ, params={"polyK": 1.0})
    with pytest.raises(ParameterError, match=r"did you mean qfacdisc\?"):
        pe.compute(3, np.ones(2), xyz=XYZ, params={"polyk": 1.0, "qfacdsic": 0.5})
    with pytest.raises(ParameterError, match="unknown parameter 'bogus'"):
        pe.compute(1, [1.0], params={"polyk": 1.0, "bogus": 3})


def test_phantom_variable_names_are_aliases():
    a = pe.compute(1, [1.0], params={"polyk": 1.0, "gmw": 0.6}, units=DISC_UNITS)
    b = pe.compute(1, [1.0], params={"polyk": 1.0, "mu": 0.6}, units=DISC_UNITS)
    assert a["temperature"][0] == b["temperature"][0] and a.params.values["mu"] == 0.6
    with pytest.raises(ParameterError, match="same parameter"):
        pe.compute(1, [1.0], params={"polyk": 1.0, "gmw": 0.6, "mu": 0.6})
    # .in option names that differ from ours (drhocrit for drhocrit0) are accepted too
    r = pe.compute(8, [1e-3], params={"polyk": 1.0, "drhocrit": 0.3}, units=DISC_UNITS)
    assert r.params.values["drhocrit0"] == 0.3


@pytest.mark.parametrize("bad", [3.7, float("nan"), float("inf"), "three", True, "3.5"])
def test_non_integer_ieos_is_refused(bad):
    with pytest.raises(UnsupportedEOSError, match="not an integer"):
        pe.compute(bad, np.ones(2), xyz=XYZ, params={"polyk": 1.0})


@pytest.mark.parametrize("good", [3, 3.0, np.int32(3), "3", "3d0"])
def test_integral_ieos_values_are_accepted(good):
    assert pe.compute(good, np.ones(2), xyz=XYZ, params={"polyk": 1.0}).ieos == 3


@pytest.mark.parametrize("units, match", [
    ({"udist": 1.0, "umass": 1.0}, "missing utime"),
    ({"udist": 1.0, "umass": 1.0, "utime": 1.0, "uvel": 2.0}, "unknown uvel"),
    ({"udist": 0.0, "umass": 1.0, "utime": 1.0}, "udist = 0.0 is not a positive"),
    ({"udist": "x", "umass": 1.0, "utime": 1.0}, "udist = 'x'"),
    ([1.0, 1.0, 1.0], "must be a mapping"),
])
def test_units_are_validated_in_one_line(units, match):
    with pytest.raises(ParameterError, match=match) as info:
        pe.compute(1, [1.0], params={"polyk": 1.0}, units=units)
    assert "\n" not in str(info.value)


def test_a_single_string_is_one_quantity():
    r = pe.compute(1, [1.0], params={"polyk": 1.0}, quantities="pressure")
    assert list(r) == ["pressure"]
    r = pe.compute(1, [1.0], params={"polyk": 1.0}, quantities="T")
    assert list(r) == ["temperature"]


def test_errors_are_value_errors_or_os_errors():
    for cls in (ParameterError, UnsupportedEOSError, MissingInputError):
        assert issubclass(cls, ValueError) and issubclass(cls, PhantomEOSError)
    assert issubclass(DumpReadError, OSError) and issubclass(TableNotFoundError, OSError)
    with pytest.raises(ValueError):
        pe.compute(1, [1.0], params={"polyK": 1.0})
    with pytest.raises(OSError):
        pe.read_dump("/nonexistent/disc_00000")


def test_result_says_its_ieos_and_units():
    r = pe.compute(3, np.ones(2), xyz=XYZ, params={"polyk": 1.0}, units=DISC_UNITS)
    assert r.ieos == 3 and r.units.udist == DISC_UNITS["udist"]
    assert r.unit_of("pressure") == "code units (umass/(udist utime^2))"
    assert r.unit_of("temperature") == "K" and r.unit_of("cs") == "code units (udist/utime)"
