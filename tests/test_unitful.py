"""Unit-aware results (issue 12): with_units() gives unyt arrays whose cgs values are the code values
times the ``unit_cgs`` factors the HDF5 output writes, bit for bit, and equal to a ``--units cgs``
output; the code-unit registry converts to the same values within a few ulp."""
import sys

import h5py
import numpy as np
import pytest

import phantomeos_cli as pe
from phantomeos_cli.api import EOSResult
from phantomeos_cli.errors import MissingInputError, ParameterError
from phantomeos_cli.pipeline import recompute_to_file
from phantomeos_cli.units import Units

unyt = pytest.importorskip("unyt")

from pathlib import Path  # noqa: E402

SAMPLES = Path(__file__).resolve().parents[1] / "sample_dumps"
CGS = {"density": "g/cm**3", "pressure": "dyn/cm**2", "sound_speed": "cm/s", "temperature": "K"}


@pytest.mark.parametrize("name", ["star_00000", "disc_00000", "cbdisc_00000"])
def test_cgs_arrays_are_code_values_times_unit_cgs_of_the_output(name, tmp_path):
    dump = SAMPLES / name
    dr = pe.recompute(dump)
    code, cgs = tmp_path / "code.eos.h5", tmp_path / "cgs.eos.h5"
    recompute_to_file(dump, code)
    recompute_to_file(dump, cgs, system="cgs")
    arrays = dr.with_units()
    assert set(arrays) == set(CGS)
    with h5py.File(code) as fc, h5py.File(cgs) as fg:
        for q, unit in CGS.items():
            a = arrays[q]
            assert a.units == unyt.Unit(unit), q
            np.testing.assert_array_equal(a.v, fc[q][()] * fc[q].attrs["unit_cgs"], err_msg=q)
            np.testing.assert_array_equal(a.v, fg[q][()], err_msg=q)
            assert fg[q].attrs["unit_cgs"] == 1.0


def test_code_registry_converts_within_a_few_ulp():
    """The code-unit arrays are the computed values; unyt converts them with its own arithmetic
    (factors from m, kg, s base values), within a few ulp of Phantom's products."""
    dr = pe.recompute(SAMPLES / "star_00000")
    cgs, code = dr.with_units(), dr.with_units(system="code")
    np.testing.assert_array_equal(code["pressure"].v, dr.result["pressure"])
    assert str(code["pressure"].units) == "code_mass/(code_length*code_time**2)"
    for q in CGS:
        np.testing.assert_allclose(code[q].to(cgs[q].units).v, cgs[q].v, rtol=1e-15, atol=0, err_msg=q)
    np.testing.assert_allclose(cgs["pressure"].to("Pa").v, cgs["pressure"].v * 0.1, rtol=1e-15)
    np.testing.assert_allclose(cgs["sound_speed"].to("km/s").v, cgs["sound_speed"].v * 1e-5, rtol=1e-15)
    with pytest.raises(ParameterError, match="system="):
        dr.with_units(system="si")


def test_eos_result_with_units_from_compute():
    units = Units.from_dist_mass_G1(6.9595e10, 1.9891e33)
    rho = np.array([1e-6, 1e-3, 1.0])
    res = pe.compute(12, rho, u=np.array([0.5, 1.0, 2.0]), units=units)
    arrays = res.with_units()
    assert set(arrays) == {"density", "pressure", "sound_speed", "temperature", "gamma"}
    np.testing.assert_array_equal(arrays["density"].v, rho * units.unit_density)
    np.testing.assert_array_equal(arrays["pressure"].v, res["pressure"] * units.unit_pressure)
    np.testing.assert_array_equal(arrays["temperature"].v, res["temperature"])
    assert arrays["gamma"].units.is_dimensionless
    np.testing.assert_array_equal(arrays["gamma"].v, res["gamma"])


def test_extra_outputs_take_the_writers_dimensions():
    units = Units(1.5e13, 2e33, 5e6)
    res = EOSResult({"pressure": np.array([1.0, 2.0])})
    res.units, res.density = units, np.array([3.0, 4.0])
    res.extra = {"kappa_bar": np.array([0.1, 0.2]), "something": np.array([5.0, 6.0]), "table": np.zeros(7)}
    arrays = res.with_units()
    assert arrays["kappa_bar"].units == unyt.Unit("cm**2/g")
    np.testing.assert_array_equal(arrays["kappa_bar"].v, [0.1, 0.2])
    assert arrays["something"].units.is_dimensionless
    assert "table" not in arrays  # not one value per particle
    np.testing.assert_array_equal(arrays["pressure"].v, np.array([1.0, 2.0]) * units.unit_pressure)


def test_without_unyt_a_one_line_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "unyt", None)
    dr = pe.recompute(SAMPLES / "star_00000")
    with pytest.raises(MissingInputError, match=r"pip install 'phantom-eos\[units\]'"):
        dr.with_units()
