"""ieos 10 (MESA tables) on synthetic tables written in Phantom's format, plus optional checks
against real tables ($PHANTOM_EOS_TABLES).

Interpolation error bounds used below (f = log10 P or log10 T as a function of (logE, logV), grid
steps hE, hV):

* interior cells (Phantom's two-stage cubic, Hermite with centred-difference slopes = Catmull-Rom
  on a uniform grid): the slope error f'''h^2/6 enters through the Hermite slope basis, giving
  e(t) = (f''' h^3/6) t(1-t)(1-2t) + O(h^4), |t(1-t)(1-2t)| <= sqrt(3)/18.  With C3 = sqrt(3)/108,
  the E stage contributes C3 hE^3 max|f_EEE| to each of the four rows, which the V stage carries
  with the basis' Lebesgue constant L (computed below, 1.25), and the V stage adds
  C3 hV^3 max|f_VVV|:   |e| <= L C3 hE^3 M_EEE + C3 hV^3 M_VVV  (+ O(h^4)), i.e. third order;
* outermost cells (bilinear): |e| <= hE^2/8 M_EE + hV^2/8 M_VV, second order.
The relative error of P or T is ln(10) |e| to first order.
"""
import os
import struct

import numpy as np
import pytest
from oracles import mesa as oracle

from phantomeos_cli import compute
from phantomeos_cli.eos.mesa import model as M
from phantomeos_cli.errors import MissingInputError, ParameterError, TableNotFoundError
from phantomeos_cli.testing import mesa_tables as mt
from phantomeos_cli.units import Units

MU = 0.6


# ------------------------------------------------------------------------------------------------
# helpers
# ------------------------------------------------------------------------------------------------
def _f(le, lv, col="logP", mu=MU):
    return mt.model(mt.rho_from_logs(lv, le), 10.0 ** le, mu)[col]


def _deriv(le, lv, axis, order, col, s=0.01):
    g = (lambda k: _f(le + k * s, lv, col)) if axis == 0 else (lambda k: _f(le, lv + k * s, col))
    if order == 2:
        return (g(1) - 2 * g(0) + g(-1)) / s ** 2
    return (g(2) - 2 * g(1) + 2 * g(-1) - g(-2)) / (2 * s ** 3)


@pytest.fixture(scope="module")
def derivative_bounds():
    """max |d^k f / d(axis)^k| over the default grid's domain, from the analytic model."""
    LE, LV = np.meshgrid(np.linspace(12, 16, 161), np.linspace(0, 14, 281), indexing="ij")
    out = {}
    for col in ("logP", "logT"):
        for axis, name in ((0, "E"), (1, "V")):
            for order in (2, 3):
                out[col, name, order] = float(np.max(np.abs(_deriv(LE, LV, axis, order, col))))
    return out


def _lebesgue_catmull_rom():
    t = np.linspace(0, 1, 2001)
    w = [(-t ** 3 + 2 * t ** 2 - t) / 2, (3 * t ** 3 - 5 * t ** 2 + 2) / 2, (-3 * t ** 3 + 4 * t ** 2 + t) / 2,
         (t ** 3 - t ** 2) / 2]
    return float(np.max(sum(np.abs(x) for x in w)))


@pytest.fixture(scope="module")
def uniform_dirs(tmp_path_factory):
    """Tables with one composition (mu = 0.6) at refinements 1, 2, 4 of the default grid."""
    out = {}
    for r in (1, 2, 4):
        d = tmp_path_factory.mktemp(f"mesa_uniform{r}")
        logE, logV = mt.default_grid(r)
        mt.write_uniform_tables(d, logE, logV, mu=MU)
        out[r] = (d, logE, logV)
    return out


@pytest.fixture(scope="module")
def composition_dir(tmp_path_factory):
    """All 15 files, each with its own fully-ionised mu(X, Z)."""
    d = tmp_path_factory.mktemp("mesa_comp")
    mt.write_synthetic_tables(d)
    return d


def _eval(d, le, lv, X=0.7, Z=0.02, **kw):
    return compute(10, mt.rho_from_logs(lv, le), u=10.0 ** le, tables=d, params={"X": X, "Z": Z}, **kw)


def _read_fortran_sequential(path):
    """An independent reader: walk the records one by one with struct."""
    recs = []
    with open(path, "rb") as fh:
        while True:
            head = fh.read(4)
            if not head:
                break
            (n,) = struct.unpack("<i", head)
            payload = fh.read(n)
            (n2,) = struct.unpack("<i", fh.read(4))
            assert n2 == n
            recs.append(payload)
    return recs


# ------------------------------------------------------------------------------------------------
# files and format
# ------------------------------------------------------------------------------------------------
def test_filenames_are_phantoms():
    # the list in Phantom's data/eos/mesa/README, minus z0.00x1.00, which read_eos_mesa never opens (nh=5)
    expected = [f"output_DE_z{z}x{x}.bindata" for z in ("0.00", "0.02", "0.04")
                for x in ("0.00", "0.20", "0.40", "0.60", "0.80")]
    assert M.table_filenames() == expected
    assert mt.phantom_filenames() == expected


def test_writer_and_reader_round_trip(tmp_path):
    rng = np.random.default_rng(5)
    ne, nv, nvar = 7, 5, 12
    logE = np.sort(rng.uniform(10, 17, ne))
    logV = np.sort(rng.uniform(0, 14, nv))
    data = rng.normal(size=(nv, ne, nvar))
    p = mt.write_table(tmp_path / "t.bindata", logE, logV, data)
    recs = _read_fortran_sequential(p)
    assert len(recs) == 3 + nv * ne
    assert struct.unpack("<3i", recs[0]) == (ne, nv, nvar)
    assert np.array_equal(np.frombuffer(recs[1], "<f8"), logV)
    assert np.array_equal(np.frombuffer(recs[2], "<f8"), logE)
    # record k*ne + l holds V index k, E index l
    assert np.array_equal(np.frombuffer(recs[3 + 3 * ne + 4], "<f8"), data[3, 4])
    f = M.read_mesa_file(p)
    assert (f.ne, f.nv, f.nvar) == (ne, nv, nvar)
    assert np.array_equal(f.logE, logE) and np.array_equal(f.logV, logV)
    assert np.array_equal(np.asarray(f.data), data)
    assert isinstance(f.data.base, np.memmap) or isinstance(f.data, np.memmap)
    # big-endian files (gfortran -fconvert=big-endian) are recognised too
    pb = mt.write_table(tmp_path / "b.bindata", logE, logV, data, endian=">")
    fb = M.read_mesa_file(pb)
    assert np.array_equal(np.asarray(fb.data), data) and np.array_equal(fb.logE, logE)


def test_malformed_files_are_clear_errors(tmp_path):
    logE, logV = np.linspace(12, 16, 5), np.linspace(0, 14, 6)
    p = mt.write_table(tmp_path / "t.bindata", logE, logV, np.zeros((6, 5, 12)))
    raw = bytearray(p.read_bytes())
    (tmp_path / "short.bindata").write_bytes(bytes(raw[:-8]))
    with pytest.raises(MissingInputError, match="short.bindata.*size"):
        M.read_mesa_file(tmp_path / "short.bindata")
    bad = bytearray(raw)
    bad[-4:] = struct.pack("<i", 7)  # last record's trailing marker
    (tmp_path / "marker.bindata").write_bytes(bytes(bad))
    with pytest.raises(MissingInputError, match="marker.bindata.*markers"):
        M.read_mesa_file(tmp_path / "marker.bindata")
    (tmp_path / "junk.bindata").write_bytes(b"\0" * 64)
    with pytest.raises(MissingInputError, match="junk.bindata"):
        M.read_mesa_file(tmp_path / "junk.bindata")


def test_missing_tables_name_the_files(tmp_path, monkeypatch):
    monkeypatch.delenv("PHANTOM_EOS_TABLES", raising=False)
    monkeypatch.delenv("PHANTOM_DIR", raising=False)
    with pytest.raises(TableNotFoundError) as e:
        compute(10, np.array([1e-3]), u=np.array([1e14]), tables=tmp_path)
    msg = str(e.value)
    assert "output_DE_z0.00x0.00.bindata" in msg and "output_DE_z0.04x0.80.bindata" in msg
    assert str(tmp_path) in msg and "\n" not in msg
    # one of the 15 missing is enough to fail (Phantom opens all of them)
    mt.write_uniform_tables(tmp_path, *mt.default_grid(), mu=MU)
    (tmp_path / "output_DE_z0.02x0.40.bindata").unlink()
    with pytest.raises(TableNotFoundError):
        compute(10, np.array([1e-3]), u=np.array([1e14]), tables=tmp_path)


def test_table_dir_found_through_phantom_dir(tmp_path, monkeypatch):
    d = tmp_path / "data" / "eos" / "mesa"
    mt.write_uniform_tables(d, *mt.default_grid(), mu=MU)
    monkeypatch.delenv("PHANTOM_EOS_TABLES", raising=False)
    monkeypatch.setenv("PHANTOM_DIR", str(tmp_path))
    assert M.find_table_dir(None) == d


def test_inconsistent_grids_are_an_error(tmp_path):
    mt.write_uniform_tables(tmp_path, *mt.default_grid(), mu=MU)
    t = tmp_path / "output_DE_z0.02x0.20.bindata"
    t.unlink()
    logE, logV = mt.default_grid(2)
    mt.write_table(t, logE, logV, mt.model_on_grid(logE, logV, MU))
    with pytest.raises(MissingInputError, match="one grid"):
        _eval(tmp_path, np.array([14.0]), np.array([7.0]))


# ------------------------------------------------------------------------------------------------
# interpolation in (logE, logV)
# ------------------------------------------------------------------------------------------------
def test_grid_nodes_reproduce_the_table(uniform_dirs):
    d, logE, logV = uniform_dirs[1]
    LE, LV = np.meshgrid(logE[2:-3], logV[2:-3], indexing="ij")
    r = _eval(d, LE.ravel(), LV.ravel())
    assert not r.flags
    assert np.allclose(np.log10(r["pressure"]), _f(LE.ravel(), LV.ravel()), rtol=0, atol=1e-12)
    assert np.allclose(np.log10(r["temperature"]), _f(LE.ravel(), LV.ravel(), "logT"), rtol=0, atol=1e-12)
    assert np.allclose(r["gamma"], _f(LE.ravel(), LV.ravel(), "Gamma1"), rtol=0, atol=1e-12)


def test_lebesgue_constant():
    assert abs(_lebesgue_catmull_rom() - 1.25) < 1e-6


@pytest.mark.parametrize("col,out", [("logP", "pressure"), ("logT", "temperature")])
def test_interior_error_within_cubic_bound(uniform_dirs, derivative_bounds, col, out):
    d, logE, logV = uniform_dirs[2]
    hE, hV = logE[1] - logE[0], logV[1] - logV[0]
    rng = np.random.default_rng(11)
    le = rng.uniform(logE[1], logE[-2], 40000)
    lv = rng.uniform(logV[1], logV[-2], 40000)
    r = _eval(d, le, lv)
    assert not r.flags  # strictly interior: cubic, no warning
    err = np.max(np.abs(np.log10(r[out]) - _f(le, lv, col)))
    c3 = np.sqrt(3) / 108
    bound = (_lebesgue_catmull_rom() * c3 * hE ** 3 * derivative_bounds[col, "E", 3]
             + c3 * hV ** 3 * derivative_bounds[col, "V", 3])
    print(f"{col}: max |error| {err:.3g} (relative {np.log(10) * err:.3g}), leading-order bound {bound:.3g}")
    assert err <= 1.25 * bound  # 25% for the O(h^4) terms
    assert err >= 0.25 * bound  # and the bound is not vacuous: the scheme really is this accurate, no better


def test_interior_error_is_third_order(uniform_dirs):
    rng = np.random.default_rng(12)
    errs = []
    for r in (2, 4):
        d, logE, logV = uniform_dirs[r]
        le = rng.uniform(logE[2], logE[-3], 40000)
        lv = rng.uniform(logV[2], logV[-3], 40000)
        res = _eval(d, le, lv)
        errs.append(np.max(np.abs(np.log10(res["pressure"]) - _f(le, lv))))
    ratio = errs[0] / errs[1]
    print(f"halving h: error ratio {ratio:.2f} (8 for third order)")
    assert 6.0 < ratio < 10.5


def test_outer_cells_are_bilinear_second_order(uniform_dirs, derivative_bounds):
    rng = np.random.default_rng(13)
    errs = []
    for r in (1, 2, 4):
        d, logE, logV = uniform_dirs[r]
        hE, hV = logE[1] - logE[0], logV[1] - logV[0]
        le = rng.uniform(logE[0], logE[1], 20000)  # the first E cell, interior in V
        lv = rng.uniform(logV[1], logV[-2], 20000)
        res = _eval(d, le, lv)
        assert res.flags == {M.FLAG_EDGE: 20000}
        err = np.max(np.abs(np.log10(res["pressure"]) - _f(le, lv)))
        bound = hE ** 2 / 8 * derivative_bounds["logP", "E", 2] + hV ** 2 / 8 * derivative_bounds["logP", "V", 2]
        assert err <= 1.05 * bound
        errs.append(err)
    assert all(3.3 < a / b < 4.7 for a, b in zip(errs, errs[1:])), errs


def test_off_table_is_linear_extrapolation_and_flagged(uniform_dirs):
    d, logE, logV = uniform_dirs[1]
    hE, hV = logE[1] - logE[0], logV[1] - logV[0]
    # beyond each side, and a corner: Phantom extrapolates the nearest cell's bilinear interpolant
    le = np.array([logE[0] - 0.5, logE[-1] + 0.7, 14.03, 14.03, logE[-1] + 0.3])
    lv = np.array([7.1, 6.9, logV[0] - 1.3, logV[-1] + 0.4, logV[-1] + 2.0])
    ie = np.clip(np.floor((le - logE[0]) / hE).astype(int), 0, logE.size - 2)
    iv = np.clip(np.floor((lv - logV[0]) / hV).astype(int), 0, logV.size - 2)
    s = (le - logE[ie]) / hE
    t = (lv - logV[iv]) / hV
    node = lambda a, b, col: _f(logE[a], logV[b], col)  # noqa: E731
    for col, out in (("logP", "pressure"), ("logT", "temperature")):
        expect = ((1 - s) * (1 - t) * node(ie, iv, col) + s * (1 - t) * node(ie + 1, iv, col)
                  + (1 - s) * t * node(ie, iv + 1, col) + s * t * node(ie + 1, iv + 1, col))
        r = _eval(d, le, lv)
        assert np.allclose(np.log10(r[out]), expect, rtol=0, atol=1e-12)
    assert r.flags == {M.FLAG_BEYOND: 5}
    assert np.all(r.extra["mesa_ierr"] == 1)
    # mixing interior, outer-cell and off-table points: each counted once, in its own flag
    le2 = np.concatenate([le, [14.01, logE[0] + 0.05, 14.01]])
    lv2 = np.concatenate([lv, [7.03, 7.03, logV[-1] - 0.1]])
    r2 = _eval(d, le2, lv2)
    assert r2.flags == {M.FLAG_BEYOND: 5, M.FLAG_EDGE: 2}
    assert list(r2.extra["mesa_ierr"]) == [1, 1, 1, 1, 1, 0, 1, 1]
    with pytest.raises(Exception, match="extrapolating"):
        _eval(d, le2, lv2, strict=True)


def test_kernel_equals_numpy_oracle(uniform_dirs, composition_dir):
    rng = np.random.default_rng(8)
    le = rng.uniform(11.0, 17.0, 20000)
    lv = rng.uniform(-2.0, 16.0, 20000)
    rho, u = mt.rho_from_logs(lv, le), 10.0 ** le
    rho[:4] = [0.0, -1.0, np.nan, 1.0]
    u[4:8] = [0.0, -1.0, np.nan, np.inf]
    for d, X, Z in ((uniform_dirs[1][0], 0.7, 0.02), (composition_dir, 0.1, 0.03)):
        tab = M.build_table(d, X, Z)
        a = M.lookup(tab, rho, u)
        b = oracle.lookup(tab, rho, u)
        for k in ("interior", "beyond"):
            assert np.array_equal(a[k][8:], b[k][8:]), k
        for k in ("P", "Pgas", "T", "Gamma1"):
            ok = np.isfinite(b[k])
            assert np.array_equal(ok, np.isfinite(a[k])), k
            # same operations in the same order; only libm pow/log10 vs numpy's may differ by an ulp
            assert np.allclose(a[k][ok], b[k][ok], rtol=4e-16, atol=0), k


@pytest.mark.parametrize("n", [0, 1])
def test_zero_and_one_particle(uniform_dirs, n):
    d, logE, logV = uniform_dirs[1]
    le, lv = np.full(n, 14.01), np.full(n, 7.03)
    rho, u = mt.rho_from_logs(lv, le), 10.0 ** le
    tab = M.build_table(d, 0.7, 0.02)
    a = M.lookup(tab, rho, u)
    b = oracle.lookup(tab, rho, u)
    for k in a:
        assert a[k].shape == (n,)
        assert np.allclose(a[k], b[k], rtol=4e-16, atol=0), k
    r = compute(10, rho, u=u, tables=d, params={"X": 0.7, "Z": 0.02})
    for q in ("pressure", "sound_speed", "temperature", "gamma", "mu"):
        assert r[q].shape == (n,) and np.all(np.isfinite(r[q])), q
    np.testing.assert_array_equal(r["temperature"], a["T"])
    assert not r.flags


def test_invalid_inputs_are_nan_and_flagged(uniform_dirs):
    d = uniform_dirs[1][0]
    rho = np.array([1e-3, 1e-3, 0.0, -1.0, 1e-3, np.nan])
    u = np.array([1e14, 0.0, 1e14, 1e14, -1e14, 1e14])
    r = compute(10, rho, u=u, tables=d)
    for q in ("pressure", "sound_speed", "temperature", "gamma", "mu"):
        assert np.isfinite(r[q][0]) and np.all(np.isnan(r[q][1:])), q
    assert r.flags[M.FLAG_BAD_INPUT] == 4
    assert r.flags["non-finite input (rho or u)"] == 1
    assert M.FLAG_BEYOND not in r.flags and M.FLAG_EDGE not in r.flags


def test_outputs_relations_and_units(uniform_dirs):
    d, logE, logV = uniform_dirs[2]
    rng = np.random.default_rng(3)
    le = rng.uniform(12.5, 15.5, 500)
    lv = rng.uniform(1.0, 13.0, 500)
    rho, u = mt.rho_from_logs(lv, le), 10.0 ** le
    r = compute(10, rho, u=u, tables=d)
    assert np.allclose(r["sound_speed"], np.sqrt(r["gamma"] * r["pressure"] / rho), rtol=1e-14)
    assert np.allclose(r["mu"], MU, rtol=1e-3)  # Pgas/(rho Rg T) of the interpolated table
    units = Units(udist=6.96e10, umass=1.989e33, utime=1593.0)
    rc = compute(10, rho / units.unit_density, u=u / units.unit_ergg, tables=d, units=units)
    assert np.allclose(rc["pressure"] * units.unit_pressure, r["pressure"], rtol=1e-13)
    assert np.allclose(rc["sound_speed"] * units.unit_velocity, r["sound_speed"], rtol=1e-13)
    assert np.allclose(rc["temperature"], r["temperature"], rtol=1e-13)


# ------------------------------------------------------------------------------------------------
# interpolation between the X and Z files
# ------------------------------------------------------------------------------------------------
# (X, Z) -> ((Z_lo, Z_hi, dz), (X_lo, X_hi, dx)) following read_eos_mesa by hand.  X grid values are
# Phantom's repeated sums (0.6000000000000001).  (0.1, 0.03): the out-of-bounds data_exists(3,0) read
# is 0 with glibc, so Phantom takes X = 0.2, 0.4 and extrapolates down (see eos/mesa.py).
X6 = 0.2 + 0.2 + 0.2
CASES = {
    (0.74, 0.02): ((0.0, 0.02, 1.0), (X6, 0.8, (0.74 - X6) / (0.8 - X6))),
    (0.1, 0.01): ((0.0, 0.02, 0.5), (0.0, 0.2, 0.5)),
    (0.1, 0.03): ((0.02, 0.04, 0.5), (0.2, 0.4, -0.5)),
    (0.4, 0.0): ((0.0, 0.02, 0.0), (0.4, X6, 0.0)),
    (0.9, 0.05): ((0.02, 0.04, 1.5), (X6, 0.8, (0.9 - X6) / (0.8 - X6))),
    (0.0, 0.04): ((0.02, 0.04, 1.0), (0.2, 0.4, -1.0)),
}


@pytest.mark.parametrize("XZ", list(CASES))
def test_composition_weights(XZ):
    (z1, z2, dz), (x1, x2, dx) = CASES[XZ]
    (iz1, iz2, gz), (ix1, ix2, gx) = M.composition_weights(*XZ)
    assert (M.MESA_Z[iz1], M.MESA_Z[iz2], M.MESA_X[ix1], M.MESA_X[ix2]) == (z1, z2, x1, x2)
    assert gz == pytest.approx(dz, abs=1e-12) and gx == pytest.approx(dx, abs=1e-12)


@pytest.mark.parametrize("XZ", list(CASES))
def test_interpolation_between_files(composition_dir, XZ):
    """At interior grid nodes the lookup returns the node value, so P must be 10^(bilinear blend in
    (X, Z) of the four files' analytic log P)."""
    (z1, z2, dz), (x1, x2, dx) = CASES[XZ]
    logE, logV = mt.default_grid()
    LE, LV = np.meshgrid(logE[3:-3:3], logV[3:-3:3], indexing="ij")
    le, lv = LE.ravel(), LV.ravel()
    r = _eval(composition_dir, le, lv, *XZ)
    for col, out in (("logP", "pressure"), ("logT", "temperature"), ("Gamma1", "gamma")):
        v = {(z, x): _f(le, lv, col, mu=mt.mu_ionised(x, z)) for z in (z1, z2) for x in (x1, x2)}
        blend = ((1 - dx) * (1 - dz) * v[z1, x1] + dz * (1 - dx) * v[z2, x1] + dx * (1 - dz) * v[z1, x2]
                 + dx * dz * v[z2, x2])
        got = r[out] if col == "Gamma1" else np.log10(r[out])
        assert np.allclose(got, blend, rtol=0, atol=1e-11), col


def test_bad_composition_is_a_parameter_error(composition_dir):
    for X, Z in ((0.9, 0.2), (-0.1, 0.02), (0.7, -0.01)):
        with pytest.raises(ParameterError):  # --set values are range-checked before the model runs
            _eval(composition_dir, np.array([14.0]), np.array([7.0]), X, Z)
        # .in values get the same checks as --set (issue 21 item 10), naming the .in as their source
        with pytest.raises(ParameterError, match=r"\.in"):
            compute(10, np.array([1e-3]), u=np.array([1e14]), tables=composition_dir,
                    infile={"X": str(X), "Z": str(Z)})
    n = 3
    with pytest.raises(ParameterError, match="single composition"):
        _eval(composition_dir, np.full(n, 14.0), np.full(n, 7.0), np.array([0.7, 0.7, 0.6]), 0.02)
    ok = _eval(composition_dir, np.full(n, 14.0), np.full(n, 7.0), np.full(n, 0.7), np.full(n, 0.02))
    ref = _eval(composition_dir, np.full(n, 14.0), np.full(n, 7.0), 0.7, 0.02)
    assert np.array_equal(ok["pressure"], ref["pressure"])


def test_defaults_are_phantoms(composition_dir):
    r = compute(10, np.array([1e-3]), u=np.array([1e14]), tables=composition_dir)
    assert (r.params.X, r.params.Z) == (0.74, 0.02)
    assert r.params.sources["X"] == "default"
    r2 = compute(10, np.array([1e-3]), u=np.array([1e14]), tables=composition_dir, infile={"X": "0.70", "Z": "0.01"})
    assert (r2.params.X, r2.params.Z) == (0.7, 0.01)


# ------------------------------------------------------------------------------------------------
# real tables, and Phantom's own routines
# ------------------------------------------------------------------------------------------------
def test_real_tables_if_available():
    env = os.environ.get("PHANTOM_EOS_TABLES")
    if not env:
        pytest.skip("PHANTOM_EOS_TABLES is not set: no real MESA tables to read (set it to a Phantom checkout, "
                    "its data/eos, or the folder holding output_DE_z*x*.bindata; Phantom downloads them from "
                    "https://zenodo.org/records/21712204, datafiles.f90); Phantom's numbers on synthetic tables: "
                    "tests/test_tabulated_vs_phantom.py")
    try:
        d = M.find_table_dir(None)
    except TableNotFoundError as e:
        pytest.skip(f"PHANTOM_EOS_TABLES={env} does not hold the 15 MESA tables: {e}")
    f = M.read_mesa_file(d / M.table_filenames()[0])
    assert f.nvar >= 11 and np.all(np.diff(f.logE) > 0) and np.all(np.diff(f.logV) > 0)
    # the Sun's centre and photosphere-like gas, cgs: ideal-gas-like conditions
    rho = np.array([150.0, 1e-7, 1.0])
    u = np.array([3.4e15, 2e11, 2e14])
    r = compute(10, rho, u=u, tables=d, params={"X": 0.7, "Z": 0.02})
    assert np.all(r["pressure"] > 0) and np.all(r["temperature"] > 0)
    assert np.all((r["gamma"] > 1.0) & (r["gamma"] < 1.7))
    assert np.all((r["mu"] > 0.5) & (r["mu"] < 2.5))
    # near-ideal, fully ionised at the centre: T ~ 1.5e7 K
    assert 0.8e7 < r["temperature"][0] < 2.5e7
