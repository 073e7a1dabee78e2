"""Pipeline behaviours found by validating against new Phantom runs (each test builds its own input)."""
import numpy as np
import pytest
from test_hdf5_reader import write_current_layout

from phantomeos_cli.errors import MissingInputError
from phantomeos_cli.io.read import read_dump
from phantomeos_cli.pipeline import recompute_dump


@pytest.fixture
def rng():
    return np.random.default_rng(7)


def test_h5_twin_of_multigrain_one_fluid_refuses(tmp_path, rng):
    """phantom2hdf5 stores repeated particle tags once: a one-fluid dump with ndustsmall = 3 becomes an
    .h5 with a single 'dustfrac' dataset (the first species).  rho_gas = rho (1 - sum of 3) cannot be
    formed from it, so the pipeline must refuse instead of using one species only."""
    n = 12
    eps1 = rng.uniform(0.0, 0.05, n)
    f = write_current_layout(tmp_path / "mg_00000.h5", xyz=rng.normal(size=(n, 3)), h=np.full(n, 0.4),
                             particles={"dustfrac": eps1}, massoftype=[1e-3], npartoftype=[n],
                             ieos=np.int32(1), RK2=1.5, ndustsmall=np.int32(3), ndustlarge=np.int32(0))
    d = read_dump(f)
    assert d.is_one_fluid_dust()
    with pytest.raises(MissingInputError, match=r"ndustsmall = 3 .* has 1 .*native dump"):
        recompute_dump(d, infile=False)


def test_h5_single_grain_one_fluid_still_uses_dustfrac(tmp_path, rng):
    n = 12
    eps = rng.uniform(0.0, 0.3, n)
    f = write_current_layout(tmp_path / "sg_00000.h5", xyz=rng.normal(size=(n, 3)), h=np.full(n, 0.4),
                             particles={"dustfrac": eps}, massoftype=[1e-3], npartoftype=[n],
                             ieos=np.int32(1), RK2=1.5, ndustsmall=np.int32(1), ndustlarge=np.int32(0))
    res = recompute_dump(f, infile=False)
    rho = 1e-3 * (1.2 / np.float64(np.float32(0.4))) ** 3 * (1.0 - eps)
    np.testing.assert_allclose(res.density, rho, rtol=1e-14)


def test_h5_hybrid_dust_small_grains_missing_refuses(tmp_path, rng):
    """Hybrid dust (ndustsmall = 2 one-fluid species + large-grain particles): still 1 dataset in the .h5."""
    n = 10
    itype = np.ones(n, dtype=np.int8)
    itype[7:] = 7
    f = write_current_layout(tmp_path / "hy_00000.h5", xyz=rng.normal(size=(n, 3)), h=np.full(n, 0.4),
                             particles={"dustfrac": rng.uniform(0, 0.1, n), "itype": itype},
                             massoftype=[1e-3, 0, 0, 0, 0, 0, 2e-4], npartoftype=[7, 0, 0, 0, 0, 0, 3],
                             ieos=np.int32(1), RK2=1.5, ndustsmall=np.int32(2), ndustlarge=np.int32(1))
    with pytest.raises(MissingInputError, match="ndustsmall = 2"):
        recompute_dump(f, infile=False)


def _write_small(path, n, rng, ident="ST:Phantom:test: (hydro)", **params):
    """A dump with the small-dump identifier and only x, y, z, h (what Phantom's write_smalldump gives)."""
    from test_pipeline import _write

    cols = {"x": rng.normal(size=n), "y": rng.normal(size=n), "z": rng.normal(size=n),
            "h": rng.uniform(0.1, 0.2, n).astype(np.float32)}
    _write(path, cols, file_identifier=ident, **params)
    return cols


def test_small_dump_of_adiabatic_run_uses_u_zero_as_phantom(tmp_path, rng):
    """Phantom's analysis reads a small dump with vxyzu = 0: in a build that stores u (the .in holds
    ipdv_heating/ishock_heating) ieos 2 then gives P = cs = T = 0.  We match it, with a warning."""
    _write_small(tmp_path / "st_00001", 40, rng, ieos=np.int32(2), gamma=5.0 / 3.0, RK2=1.5)
    (tmp_path / "st.in").write_text("ieos = 2\nipdv_heating = 1\nishock_heating = 1\nmu = 0.6\n")
    d = read_dump(tmp_path / "st_00001")
    assert d.is_small_dump() and not d.has("u")
    res = recompute_dump(d)
    assert np.all(res.result["pressure"] == 0.0) and np.all(res.result["sound_speed"] == 0.0)
    assert np.all(res.result["temperature"] == 0.0)
    assert any("small dump" in w and "u = 0" in w for w in res.warnings)


def test_small_dump_of_isothermal_run_is_polytropic(tmp_path, rng):
    """Without evidence of a u-storing build, ieos 2 on a small dump is the isothermal-build polytrope."""
    cols = _write_small(tmp_path / "si_00001", 40, rng, ieos=np.int32(2), gamma=1.4, RK2=1.5)
    (tmp_path / "si.in").write_text("ieos = 2\nmu = 2.381\n")
    res = recompute_dump(tmp_path / "si_00001")
    h = cols["h"].astype(np.float64)
    rho = 1e-3 * (1.2 / h) ** 3
    np.testing.assert_allclose(res.result["pressure"], 1.0 * rho ** 1.4, rtol=1e-12)  # polyk = 2/3 RK2
    assert any("small dump" in w for w in res.warnings)


def test_full_dump_identifier_is_not_small(tmp_path, rng):
    _write_small(tmp_path / "f_00001", 10, rng, ident="FT:Phantom:test: (hydro)")
    assert not read_dump(tmp_path / "f_00001").is_small_dump()


def test_h5_with_empty_particles_group_names_the_cause(tmp_path):
    """phantom2hdf5 run on a small dump exits with an error after writing the header and an empty
    /particles group; the reader says so in one line."""
    import h5py

    from phantomeos_cli.errors import DumpReadError

    p = tmp_path / "sm_00001.h5"
    with h5py.File(p, "w") as f:
        g = f.create_group("header")
        g["hfact"] = 0.0
        g["massoftype"] = np.zeros(8)
        f.create_group("particles")
        f.create_group("sinks")
    with pytest.raises(DumpReadError, match="empty /particles.*small dumps") as exc:
        read_dump(p)
    assert "\n" not in str(exc.value)


def test_ieos7_on_header_without_stratification_keys_warns(tmp_path, rng):
    """A dump from a run with another ieos has no istrat/alpha_z/beta_z/z0 (written for ieos 7 only);
    re-read with ieos 7 (from the .in) Phantom's read_dump stops.  We use the defaults and warn."""
    from test_pipeline import _write

    n = 20
    cols = {"x": rng.uniform(1, 2, n), "y": rng.uniform(1, 2, n), "z": rng.uniform(-0.1, 0.1, n),
            "h": rng.uniform(0.1, 0.2, n).astype(np.float32)}
    _write(tmp_path / "d_00000", cols, ieos=np.int32(3), RK2=1.5e-2, polyk2=3e-2, qfacdisc=0.25, qfacdisc2=0.5)
    (tmp_path / "d.in").write_text("ieos = 7\nmu = 2.381\n")
    res = recompute_dump(tmp_path / "d_00000")
    assert res.ieos == 7
    w = [w for w in res.warnings if "not in the dump header" in w]
    assert len(w) == 1 and all(k in w[0] for k in ("istrat", "alpha_z", "beta_z", "z0", "stops"))
    # a header that has them: no such warning
    _write(tmp_path / "e_00000", cols, ieos=np.int32(7), RK2=1.5e-2, polyk2=3e-2, qfacdisc=0.25, qfacdisc2=0.5,
           istrat=np.int32(1), alpha_z=2.0, beta_z=0.4, z0=3.0)
    (tmp_path / "e.in").write_text("ieos = 7\nmu = 2.381\n")
    res = recompute_dump(tmp_path / "e_00000")
    assert not [w for w in res.warnings if "not in the dump header" in w]
    assert res.params.values["istrat"] == 1 and res.params.values["z0"] == 3.0
