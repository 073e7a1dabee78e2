"""HDF5 dumps (phantom2hdf5): both layouts built here with h5py, and the real twins in ../shared."""
from pathlib import Path

import h5py
import numpy as np
import pytest
from phantom_reference import DUMPS, needs_shared

from phantomeos_cli.errors import DumpReadError
from phantomeos_cli.io.read import read_dump
from phantomeos_cli.pipeline import recompute_dump

UNITS = {"udist": 1.496e13, "umass": 1.9891e33, "utime": 5.022728790082334e6}


def _header_current(g, *, n, ntypes=8, massoftype=None, npartoftype=None, **extra):
    """The current converter's header: scalars, arrays for repeated tags, int*8 copies as *_i8."""
    mot = np.zeros(ntypes)
    mot[: len(massoftype)] = massoftype
    npt = np.zeros(ntypes, dtype=np.int32)
    npt[: len(npartoftype)] = npartoftype
    g["massoftype"] = mot
    g["npartoftype"] = npt
    g["npartoftype_i8"] = npt.astype(np.int64)
    g["nparttot"] = np.int32(n)
    g["nparttot_i8"] = np.int64(n)
    g["ntypes"] = np.int32(ntypes)
    g["ntypes_i8"] = np.int64(ntypes)
    g["hfact"] = 1.2
    for k, v in UNITS.items():
        g[k] = v
    for k, v in extra.items():
        g[k] = v


def write_current_layout(path, *, xyz, h, particles=(), sinks=None, **header):
    with h5py.File(path, "w") as f:
        _header_current(f.create_group("header"), n=len(h), **header)
        p = f.create_group("particles")
        p["xyz"] = xyz
        p["h"] = np.asarray(h, dtype=np.float32)
        p["iorig"] = np.arange(1, len(h) + 1, dtype=np.int64)
        for k, v in dict(particles).items():
            p[k] = v
        s = f.create_group("sinks")
        for k, v in (sinks or {}).items():
            s[k] = v
    return Path(path)


def write_older_layout(path, *, xyz, h, iphase, particles=(), fileident="FT:Phantom:2022.0.1: (hydro)",
                       massoftype=(1e-5,), sinks=None, **header):
    """Phantom's former HDF5 writer: header/fileident, fixed key set, particles/itype = iphase."""
    with h5py.File(path, "w") as f:
        g = f.create_group("header")
        g["fileident"] = np.bytes_(fileident.ljust(100))
        mot = np.zeros(7)
        mot[: len(massoftype)] = massoftype
        g["massoftype"] = mot
        g["npartoftype"] = np.array([np.count_nonzero(np.abs(iphase) == t) for t in range(1, 8)], dtype=np.int32)
        g["nparttot"] = np.int32(len(h))
        g["ntypes"] = np.int32(7)
        g["hfact"] = 1.2
        for k, v in UNITS.items():
            g[k] = v
        for k, v in header.items():
            g[k] = v
        p = f.create_group("particles")
        p["itype"] = np.asarray(iphase, dtype=np.int8)
        p["xyz"] = xyz
        p["h"] = np.asarray(h, dtype=np.float32)
        for k, v in dict(particles).items():
            p[k] = v
        s = f.create_group("sinks")
        for k, v in (sinks or {}).items():
            s[k] = v
    return Path(path)


@pytest.fixture
def rng():
    return np.random.default_rng(7)


def test_current_layout_columns_types_sinks(tmp_path, rng):
    n = 50
    xyz = rng.normal(size=(n, 3))
    h = rng.uniform(0.1, 0.3, n)
    h[[4, 9]] = -h[[4, 9]]  # accreted
    itype = np.ones(n, dtype=np.int8)
    itype[40:] = 3  # boundary
    u = rng.uniform(1, 2, n)
    f = write_current_layout(tmp_path / "tube_00001.h5", xyz=xyz, h=h,
                             particles={"itype": itype, "u": u, "vxyz": rng.normal(size=(n, 3))},
                             massoftype=[1e-3, 0, 2e-3], npartoftype=[40, 0, 10], ieos=np.int32(2), gamma=1.4,
                             sinks={"xyz": np.array([[1.0, 2.0, 3.0]]), "m": np.array([0.5]),
                                    "h": np.array([0.1]), "vxyz": np.zeros((1, 3))})
    d = read_dump(f)
    assert d.format == "hdf5" and d.n == n - 2
    keep = h > 0
    np.testing.assert_array_equal(d.index, np.flatnonzero(keep) + 1)
    np.testing.assert_array_equal(d.column("x"), xyz[keep, 0])
    np.testing.assert_array_equal(d.column("z"), xyz[keep, 2])
    np.testing.assert_array_equal(d.column("vy"), d.columns["vy"])
    assert d.column("h").dtype == np.float32
    np.testing.assert_array_equal(d.column("h"), h[keep].astype(np.float32))
    np.testing.assert_array_equal(d.itype(), itype[keep])
    np.testing.assert_array_equal(d.massoftype(), [1e-3, 0, 2e-3, 0, 0, 0, 0, 0])
    np.testing.assert_array_equal(d.header["npartoftype"], [40, 0, 10, 0, 0, 0, 0, 0])
    assert d.header["ieos"] == 2 and d.header["gamma"] == 1.4 and d.file_identifier == ""
    assert d.units.udist == UNITS["udist"]
    assert d.nsink == 1 and d.sinks["y"][0] == 2.0 and d.sinks["m"][0] == 0.5 and "vz" in d.sinks
    # the EOS by hand: P = (gamma-1) rho u with rho = m (hfact/h)^3 from the float32 h
    res = recompute_dump(d, infile=False)
    hh = np.abs(h[keep].astype(np.float32).astype(np.float64))
    m = np.where(itype[keep] == 3, 2e-3, 1e-3)
    rho = m * (1.2 / hh) ** 3
    np.testing.assert_allclose(res.result["pressure"], 0.4 * rho * u[keep], rtol=1e-14)


def test_current_layout_empty_sinks_and_lazy_columns(tmp_path, rng):
    n = 30
    f = write_current_layout(tmp_path / "cloud_00000.h5", xyz=rng.normal(size=(n, 3)), h=np.full(n, 0.2),
                             particles={"u": np.ones(n), "poten": np.zeros(n, np.float32)},
                             massoftype=[1e-4], npartoftype=[n], ieos=np.int32(1), RK2=1.5)
    d = read_dump(f)
    assert d.nsink == 0 and d.sinks == {} and "itype" not in d.columns
    res = recompute_dump(d, infile=False)
    np.testing.assert_allclose(res.result["sound_speed"], 1.0)
    # isothermal needs neither u nor positions: they were never read
    assert set(d.columns.loaded()) <= {"h", "itype"}
    assert "u" not in d.columns.loaded() and "x" not in d.columns.loaded()
    d2 = read_dump(f, columns=["u"])
    assert "u" in d2.columns.loaded()


def test_current_layout_one_fluid_dust_from_ndustsmall(tmp_path, rng):
    n = 20
    eps = rng.uniform(0.0, 0.5, n)
    f = write_current_layout(tmp_path / "dd_00000.h5", xyz=rng.normal(size=(n, 3)), h=np.full(n, 0.5),
                             particles={"dustfrac": eps}, massoftype=[1e-3], npartoftype=[n],
                             ieos=np.int32(1), RK2=1.5, ndustsmall=np.int32(1), ndustlarge=np.int32(0))
    d = read_dump(f)
    assert d.is_one_fluid_dust()
    res = recompute_dump(d, infile=False)
    np.testing.assert_allclose(res.density, 1e-3 * (1.2 / np.float64(np.float32(0.5))) ** 3 * (1 - eps), rtol=1e-14)
    # two-fluid: ndustsmall = 0, dustfrac present but unused
    g = write_current_layout(tmp_path / "dd2_00000.h5", xyz=rng.normal(size=(n, 3)), h=np.full(n, 0.5),
                             particles={"dustfrac": eps}, massoftype=[1e-3], npartoftype=[n],
                             ieos=np.int32(1), RK2=1.5, ndustsmall=np.int32(0), ndustlarge=np.int32(1))
    assert not read_dump(g).is_one_fluid_dust()


def test_older_layout_iphase_fileident_dustfrac(tmp_path, rng):
    n = 40
    iphase = np.ones(n, dtype=np.int8)
    iphase[:5] = -1  # inactive gas: type is |iphase|
    iphase[30:] = 7  # dust particles: no EOS
    h = rng.uniform(0.1, 0.2, n)
    h[12] = 0.0  # dead
    eps = rng.uniform(0, 0.3, (n, 1))
    f = write_older_layout(tmp_path / "old_00003.h5", xyz=rng.normal(size=(n, 3)), h=h, iphase=iphase,
                           particles={"dustfrac": eps, "pressure": np.ones(n)},
                           fileident="FT:Phantom:2021.0.0: (hydro+1dust): 01/01/2021",
                           massoftype=(1e-5, 0, 0, 0, 0, 0, 2e-5), ieos=np.int32(1), RK2=3.0)
    d = read_dump(f)
    assert d.file_identifier.startswith("FT:Phantom:2021") and d.is_one_fluid_dust()
    keep = h > 0
    np.testing.assert_array_equal(d.index, np.flatnonzero(keep) + 1)
    np.testing.assert_array_equal(d.itype(), np.abs(iphase[keep]))
    assert "dustfrac" in d.columns and d.column("dustfrac").shape == (n - 1,)
    res = recompute_dump(d, infile=False)
    gas = keep & (np.abs(iphase) == 1)
    np.testing.assert_array_equal(res.index, np.flatnonzero(gas) + 1)
    rho = 1e-5 * (1.2 / h[gas].astype(np.float32).astype(np.float64)) ** 3 * (1 - eps[gas, 0])
    np.testing.assert_allclose(res.density, rho, rtol=1e-14)
    np.testing.assert_allclose(res.result["pressure"], 2.0 * rho, rtol=1e-14)


def test_older_layout_multi_species_dustfrac(tmp_path, rng):
    n = 10
    eps = rng.uniform(0, 0.1, (n, 3))
    f = write_older_layout(tmp_path / "m_00000.h5", xyz=rng.normal(size=(n, 3)), h=np.full(n, 0.3),
                           iphase=np.ones(n), particles={"dustfrac": eps},
                           fileident="FT:Phantom:2021.0.0: (hydro+1dust)", ieos=np.int32(1), RK2=1.5)
    d = read_dump(f)
    assert d.dustfrac_columns() == ["dustfrac1", "dustfrac2", "dustfrac3"]
    res = recompute_dump(d, infile=False)
    rho = 1e-5 * (1.2 / np.float64(np.float32(0.3))) ** 3 * (1 - eps.sum(axis=1))
    np.testing.assert_allclose(res.density, rho, rtol=1e-13)


def test_errors_are_one_line(tmp_path, rng):
    foreign = tmp_path / "foreign.h5"
    with h5py.File(foreign, "w") as f:
        f["data"] = np.arange(3)
    with pytest.raises(DumpReadError, match="no '/header' group"):
        read_dump(foreign)
    nohfact = tmp_path / "nohfact_00000.h5"
    with h5py.File(nohfact, "w") as f:
        f.create_group("header")["massoftype"] = np.ones(8)
        p = f.create_group("particles")
        p["xyz"], p["h"] = np.zeros((2, 3)), np.ones(2, np.float32)
    with pytest.raises(DumpReadError, match="no hfact"):
        read_dump(nohfact)
    noh = tmp_path / "noh_00000.h5"
    with h5py.File(noh, "w") as f:
        _header_current(f.create_group("header"), n=2, massoftype=[1.0], npartoftype=[2])
        f.create_group("particles")["xyz"] = np.zeros((2, 3))
    with pytest.raises(DumpReadError, match="no particles/h"):
        read_dump(noh)
    truncated = tmp_path / "trunc_00000.h5"
    good = write_current_layout(tmp_path / "good_00000.h5", xyz=np.zeros((4, 3)), h=np.ones(4),
                                massoftype=[1.0], npartoftype=[4])
    truncated.write_bytes(good.read_bytes()[:600])
    with pytest.raises(DumpReadError) as exc:
        read_dump(truncated)
    assert "\n" not in str(exc.value) and str(truncated) in str(exc.value)


def _twins():
    if not DUMPS.is_dir():
        return []
    return [pytest.param(p, id=f"{p.parent.name}/{p.name}") for p in sorted(DUMPS.glob("*/*.h5"))]


@pytest.mark.skipif(not DUMPS.is_dir(), reason=needs_shared("../shared/dumps/*/*.h5 (phantom2hdf5 twins of real dumps)"))
@pytest.mark.parametrize("h5", _twins())
def test_real_twin_equals_native(h5):
    native = h5.with_name(h5.name[:-3])
    a, b = read_dump(h5), read_dump(native)
    assert a.format == "hdf5" and b.format == "phantom"
    np.testing.assert_array_equal(a.index, b.index)
    for c in b.columns:
        np.testing.assert_array_equal(np.asarray(a.column(c)), np.asarray(b.column(c)), err_msg=c)
    assert set(b.sinks) == set(a.sinks)
    for c in b.sinks:
        np.testing.assert_array_equal(a.sinks[c], b.sinks[c], err_msg=c)
    for k in ("massoftype", "npartoftype", "hfact", "ieos", "gamma", "RK2", "udist", "umass", "utime", "time"):
        np.testing.assert_array_equal(np.asarray(a.header[k]), np.asarray(b.header[k]), err_msg=k)
    ra, rb = recompute_dump(a), recompute_dump(b)
    assert ra.ieos == rb.ieos
    np.testing.assert_array_equal(ra.density, rb.density)
    for q in rb.result:
        np.testing.assert_array_equal(ra.result[q], rb.result[q], err_msg=q)
