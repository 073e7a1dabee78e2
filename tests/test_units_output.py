"""Units of the outputs: factors against hand computation, units text on every dataset, `info`."""
import math
import re
import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest
from click.testing import CliRunner

from phantomeos_cli.cli import cli
from phantomeos_cli.io.read import read_dump
from phantomeos_cli.units import Units

SAMPLES = Path(__file__).resolve().parents[1] / "sample_dumps"
G_PHANTOM = 6.672041e-8  # physcon gg
RG_PHANTOM = 8.31446261815324e7  # physcon Rg
AU, MSUN = 1.496e13, 1.9891e33


def test_factors_by_hand():
    utime = math.sqrt(AU ** 3 / (G_PHANTOM * MSUN))
    u = Units.from_dist_mass_G1(AU, MSUN)
    assert u.utime == pytest.approx(utime, rel=1e-15)
    assert u.utime == pytest.approx(5.022728790082334e6, rel=1e-12)  # the disc dumps' header value
    assert u.unit_density == pytest.approx(MSUN / AU ** 3, rel=1e-15)
    assert u.unit_pressure == pytest.approx(MSUN / AU / utime ** 2, rel=1e-15)
    assert u.unit_velocity == pytest.approx(AU / utime, rel=1e-15)
    assert u.unit_ergg == pytest.approx((AU / utime) ** 2, rel=1e-15)
    assert u.temperature_coef == pytest.approx((AU / utime) ** 2 / RG_PHANTOM, rel=1e-15)
    # dimensional consistency: pressure = density velocity^2
    assert u.unit_pressure == pytest.approx(u.unit_density * u.unit_velocity ** 2, rel=1e-14)


@pytest.fixture
def run(tmp_path):
    for name in ("disc_00000", "disc.in", "star_00000", "star.in"):
        shutil.copy(SAMPLES / name, tmp_path / name)
    return tmp_path


def _recompute(run, dump, out, *args):
    res = CliRunner().invoke(cli, ["recompute", str(run / dump), "-o", str(run / out), *args])
    assert res.exit_code == 0, res.output
    return h5py.File(run / out, "r")


@pytest.mark.parametrize("dump,extra", [("star_00000", []), ("disc_00000", []), ("star_00000", ["--set", "ieos=12"])])
def test_every_dataset_has_units(run, dump, extra):
    for system in ("code", "cgs"):
        with _recompute(run, dump, f"{system}.h5", "--units", system, *extra) as f:
            assert f.attrs["units_system"] == system
            for name, ds in f.items():
                if not isinstance(ds, h5py.Dataset):
                    continue  # SWIFT's Header/Units/PartType0 groups (tests/test_swift_layout.py)
                assert "units" in ds.attrs and str(ds.attrs["units"]), name
                assert "unit_cgs" in ds.attrs, name


def test_cgs_values_are_code_values_times_hand_factors(run):
    d = read_dump(run / "star_00000")
    udist, umass, utime = d.header["udist"], d.header["umass"], d.header["utime"]
    f_rho, f_p, f_v = umass / udist ** 3, umass / (udist * utime ** 2), udist / utime
    with _recompute(run, "star_00000", "code.h5") as c, _recompute(run, "star_00000", "cgs.h5", "--units", "cgs") as g:
        for name, factor, text in (("density", f_rho, "g/cm^3"), ("pressure", f_p, "dyn/cm^2"),
                                   ("sound_speed", f_v, "cm/s")):
            assert c[name].attrs["unit_cgs"] == pytest.approx(factor, rel=1e-14)
            assert c[name].attrs["units"].startswith("code units")
            assert g[name].attrs["units"] == text and g[name].attrs["unit_cgs"] == 1.0
            np.testing.assert_allclose(g[name][()], c[name][()] * factor, rtol=1e-14)
        np.testing.assert_array_equal(g["temperature"][()], c["temperature"][()])
        assert g["temperature"].attrs["units"] == "K" == c["temperature"].attrs["units"]
        # ideal gas in cgs: T = mu P / (rho Rg), mu from star.in
        mu = 0.6
        np.testing.assert_allclose(g["temperature"][()], mu * g["pressure"][()] / (g["density"][()] * RG_PHANTOM),
                                   rtol=1e-13)
        assert g.attrs["udist"] == udist and g.attrs["umass"] == umass and g.attrs["utime"] == utime


def test_info_shows_units_and_derived_factors(run):
    res = CliRunner().invoke(cli, ["info", str(run / "disc_00000")])
    assert res.exit_code == 0, res.output
    d = read_dump(run / "disc_00000")
    udist, umass, utime = d.header["udist"], d.header["umass"], d.header["utime"]

    def shown(label, unit):
        m = re.search(rf"{label}[= ]([0-9.e+-]+) ?{re.escape(unit)}", res.output)
        assert m, (label, res.output)
        return float(m.group(1))

    assert shown("udist", "cm") == pytest.approx(udist, rel=1e-5)
    assert shown("umass", "g") == pytest.approx(umass, rel=1e-5)
    assert shown("utime", "s") == pytest.approx(utime, rel=1e-5)
    assert shown("density", "g/cm^3") == pytest.approx(umass / udist ** 3, rel=1e-5)
    assert shown("pressure", "dyn/cm^2") == pytest.approx(umass / udist / utime ** 2, rel=1e-5)
    assert shown("velocity", "cm/s") == pytest.approx(udist / utime, rel=1e-5)
    assert shown("specific energy", "erg/g") == pytest.approx((udist / utime) ** 2, rel=1e-5)
