"""DUMP.eos.h5 read without phantom-eos by an existing reader (issue 22): SWIFT's layout and unit
attributes (Header, Units, PartType0, per-dataset 'U_X exponent' and conversion factors) beside our
own root datasets, so ``swiftsimio.load`` gives unit-aware arrays; ``index`` kept and the dump's own
particle id ``iorig`` recorded where the dump has it (PartType0/ParticleIDs)."""
import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest

import phantomeos_cli as pe
from phantomeos_cli.io.swift_layout import SWIFT_CGS_ATTR
from phantomeos_cli.pipeline import recompute_to_file

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data"
SAMPLES = ROOT / "sample_dumps"


def _copy(src: Path, tmp_path: Path) -> Path:
    for f in src.parent.iterdir():
        if f.name.endswith(".in") or f.name == src.name:
            shutil.copy(f, tmp_path / f.name)
    return tmp_path / src.name


def test_root_layout_kept_and_swift_groups_are_hard_links(tmp_path):
    dump = _copy(DATA / "mpistar2_ieos2" / "star_00000", tmp_path)
    s = recompute_to_file(dump)
    dr = pe.recompute(dump)
    with h5py.File(s.out) as f:
        # our layout, as older outputs have it (docs/output.md, the h5py snippet)
        np.testing.assert_array_equal(f["pressure"][()], dr.result["pressure"])
        np.testing.assert_array_equal(f["index"][()], dr.index)
        assert f["pressure"].attrs["unit_cgs"] == dr.dump.units.unit_pressure
        # the dump's own ids, row for row
        np.testing.assert_array_equal(f["iorig"][()], np.asarray(dr.dump.column("iorig"))[dr.index - 1])
        # SWIFT's names are the same datasets (hard links), not copies
        for ours, theirs in (("density", "Densities"), ("pressure", "Pressures"), ("sound_speed", "SoundSpeeds"),
                             ("temperature", "Temperatures"), ("index", "DumpIndices"), ("iorig", "ParticleIDs")):
            assert f[f"PartType0/{theirs}"] == f[ours], theirs
        assert int(f["Header"].attrs["NumPart_Total"][0]) == dr.index.size
        assert f["Units"].attrs["Unit length in cgs (U_L)"][0] == dr.dump.units.udist
        assert f["pressure"].attrs[SWIFT_CGS_ATTR][0] == dr.dump.units.unit_pressure
        assert list(f["pressure"].attrs["U_M exponent"]) == [1.0]


def test_a_dump_without_iorig_gets_its_index_as_particle_ids(tmp_path):
    dump = _copy(SAMPLES / "disc_00000", tmp_path)
    s = recompute_to_file(dump)
    with h5py.File(s.out) as f:
        assert "iorig" not in f
        assert f["PartType0/ParticleIDs"] == f["index"]


@pytest.mark.parametrize("system", ["cgs", "code"])
def test_swiftsimio_loads_it_with_units(system, tmp_path):
    swiftsimio = pytest.importorskip("swiftsimio")
    dump = _copy(DATA / "mpistar2_ieos2" / "star_00000", tmp_path)
    s = recompute_to_file(dump, system=system)
    dr = pe.recompute(dump)
    cgs = dr.with_units("cgs")
    data = swiftsimio.load(str(s.out))
    g = data.gas
    # cgs files: exact; code units: swiftsimio rounds each base unit to 5 significant figures of the
    # nearest named unit (its find_nearest_base_unit: <= 5e-5 each), so a quantity of dimension
    # M L^-3 or M L^-1 t^-2 is off by up to 4 x 5e-5 (docs/output.md says so)
    rtol = 1e-13 if system == "cgs" else 2e-4
    for field, q, unit in (("pressures", "pressure", "dyn/cm**2"), ("sound_speeds", "sound_speed", "cm/s"),
                           ("densities", "density", "g/cm**3")):
        got = getattr(g, field).to(unit).to_value()
        want = (cgs["density"] if q == "density" else cgs[q]).to(unit).to_value()
        np.testing.assert_allclose(got, want, rtol=rtol, err_msg=field)
    np.testing.assert_allclose(g.temperatures.to("K").to_value(), dr.result["temperature"], rtol=1e-13)
    np.testing.assert_array_equal(g.particle_ids.to_value(), np.asarray(dr.dump.column("iorig"))[dr.index - 1])
    np.testing.assert_array_equal(g.dump_indices.to_value(), dr.index)
