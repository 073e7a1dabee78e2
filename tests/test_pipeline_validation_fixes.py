"""Pipeline behaviours found by validating against new Phantom runs (each test builds its own input)."""
import numpy as np
import pytest

from test_hdf5_reader import write_current_layout

from phantomeos_cli.errors import MissingInputError
from phantomeos_cli.pipeline import recompute_dump
from phantomeos_cli.reader import read_dump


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
