"""Derived quantities (phantomeos_cli/eos/derived): kernels against the numpy oracles on our own grids,
hand-checkable limits, compute()'s wiring, and Phantom's own values (../shared/reference/derived)."""
from __future__ import annotations

import derived_reference as dref
import numpy as np
import pytest
from oracles import derived as O

import phantomeos_cli as pe
from phantomeos_cli.constants import Rg, kb_on_mh, radconst
from phantomeos_cli.eos.derived import entropy, radiation, saha, spec, xion
from phantomeos_cli.eos.gasradrec.ionization import EION0, eion_for
from phantomeos_cli.errors import UnsupportedEOSError
from phantomeos_cli.units import Units

RNG = np.random.default_rng(20)
N = 3000
RHO = 10 ** RNG.uniform(-16, 2, N)  # g/cm^3
T = 10 ** RNG.uniform(1.5, 6.5, N)  # K: across H2 dissociation, H and He ionisation
STAR = Units.from_dist_mass_G1(6.9595e10, 1.9891e33)


def _p_gasrad(rho, T, mu):
    return rho * Rg * T / mu + radconst * T ** 4 / 3.0


# ---- kernels against the oracles ---------------------------------------------------------------------
@pytest.mark.parametrize("ient", [1, 2])
def test_entropy_kernel_matches_oracle(ient):
    mu = RNG.uniform(0.5, 2.4, N)
    P = _p_gasrad(RHO, T, mu)
    s = entropy.entropy(RHO, P, mu, ient)
    np.testing.assert_allclose(s, O.entropy(RHO, P, mu, ient), rtol=4e-15 if ient == 1 else 2e-14, atol=0)


def test_entropy_gasrad_recovers_the_temperature():
    # ientropy 2 solves P = rho Rg T/mu + a T^4/3 for T: s is then the closed form at the T that made P
    mu = 0.6
    P = _p_gasrad(RHO, T, mu)
    s = entropy.entropy(RHO, P, mu, 2)
    closed = kb_on_mh / mu * np.log(T ** 1.5 / RHO) + 4.0 * radconst * T ** 3 / (3.0 * RHO)
    np.testing.assert_allclose(s, closed, rtol=1e-13)


def test_entropy_gas_uses_rg_temperature_and_kb_on_mh_prefactor():
    # Phantom's quirk: T = P mu/(rho Rg) inside, prefactor kB/m_H (not Rg)
    rho, mu, Tg = np.array([1e-3]), 0.6, 1e4
    P = rho * Rg * Tg / mu
    s = entropy.entropy(rho, P, mu, 1)
    assert s[0] == pytest.approx(kb_on_mh / mu * np.log(Tg ** 1.5 / 1e-3), rel=1e-14)
    assert s[0] != pytest.approx(Rg / mu * np.log(Tg ** 1.5 / 1e-3), rel=1e-3)


def test_saha_kernel_matches_oracle():
    X = RNG.uniform(0.6, 0.8, N)
    Y = (1.0 - X) - 0.02
    o = saha.ionisation_fraction(RHO, T, X, Y)
    ref = O.saha(RHO, T, X, Y)
    for q, r in zip(("x_HII", "x_HeII", "x_HeIII"), ref):
        err = np.abs(o[q] - r) / np.maximum(np.abs(r), 1e-12)
        assert err.max() < 1e-12, q


def test_saha_limits_and_floor():
    o = saha.ionisation_fraction(np.array([1e-10, 1e-10]), np.array([1e3, 1e7]), 0.7, 0.28)
    # cold: neutral up to the Newton steps' rounding residue (Phantom's too), never below Phantom's 1e-99 clip
    assert o["x_HII"][0] < 1e-12 and o["x_HeIII"][0] < 1e-12
    tiny = saha.ionisation_fraction(np.array([1e-2]), np.array([50.0]), 0.7, 0.28)
    assert min(tiny["x_HII"][0], tiny["x_HeII"][0], tiny["x_HeIII"][0]) >= 1e-99
    assert o["x_HII"][1] == pytest.approx(1.0, abs=1e-9) and o["x_HeIII"][1] == pytest.approx(1.0, abs=1e-9)
    assert o["x_HI"][1] == pytest.approx(0.0, abs=1e-9)


def test_xion_kernel_matches_oracle_and_irecomb():
    X = 0.7
    Y = 0.28
    for irec in range(4):
        o = xion.xion(RHO, T, X, Y, irec)
        ref = O.xion_erec(RHO, T, X, Y, eion_for(irec))
        for q, r in zip(("x_H2", "x_HII", "x_HeII", "x_HeIII", "e_rec"), ref):
            np.testing.assert_allclose(o[q], r, rtol=1e-14, atol=1e-300, err_msg=f"{q} irecomb {irec}")
    assert np.all(xion.xion(RHO, T, X, Y, 3)["e_rec"] == 0.0)  # irecomb 3 zeroes every energy
    full = xion.xion(np.array([1e-8]), np.array([1e8]), X, Y, 0)["e_rec"][0]
    assert full == pytest.approx(0.5 * EION0[0] * X + EION0[1] * X + 0.25 * (EION0[2] + EION0[3]) * Y, rel=1e-12)


def test_xion_h2_fit_switches_at_the_edge():
    # arec1/brec1 switch at log10 rho = -9.4: x_H2 jumps at 1995 K (the README's numbers)
    rho = np.array([10 ** -9.400001, 10 ** -9.399999])
    o = xion.xion(rho, np.array([1995.0, 1995.0]), 0.7, 0.28, 0)
    assert o["x_H2"][0] > 0.99 and 0.7 < o["x_H2"][1] < 0.85


def test_beta_rad_matches_oracle_and_limits():
    P = _p_gasrad(RHO, T, 0.6)
    b = radiation.beta_rad(T, P)
    np.testing.assert_allclose(b, O.beta_rad(T, P), rtol=4e-16 * 4)
    assert np.all((b > 0) & (b < 1))


# ---- compute(): wiring ---------------------------------------------------------------------------------
def test_compute_returns_only_what_is_asked():
    rho = np.array([1e-9, 1e-6]) / STAR.unit_density
    u = np.array([1e12, 1e13]) / STAR.unit_ergg
    r = pe.compute(12, rho, u=u, units=STAR, params={"mu": 0.6}, quantities=["entropy", "beta_rad"])
    assert list(r) == ["entropy", "beta_rad"]
    full = pe.compute(12, rho, u=u, units=STAR, params={"mu": 0.6})
    P = full["pressure"] * STAR.unit_pressure
    np.testing.assert_allclose(r["beta_rad"], radconst * full["temperature"] ** 4 / 3.0 / P, rtol=1e-15)
    np.testing.assert_allclose(r["entropy"] * STAR.unit_ergg,
                               O.entropy(rho * STAR.unit_density, P, 0.6, 2), rtol=1e-14)
    assert r.unit_of("entropy") == "code units ((udist/utime)^2/K)"


def test_compute_ieos20_fractions_and_erec():
    rho = np.array([1e-12, 1e-9, 1e-6])
    u = np.array([1e11, 1e12, 1e13])
    r = pe.compute(20, rho, u=u, params={"X": 0.7, "Z": 0.02, "irecomb": 0},
                   quantities=["temperature", "x_H2", "x_HII", "x_HeII", "x_HeIII", "e_rec"])
    o = O.xion_erec(rho, r["temperature"], 0.7, 0.28, eion_for(0))
    for q, ref in zip(("x_H2", "x_HII", "x_HeII", "x_HeIII", "e_rec"), o):
        np.testing.assert_allclose(r[q], ref, rtol=1e-14, atol=1e-300)
    assert r.flags.get(spec.FLAG_LOGQ, 0) == int(np.sum(~((np.log10(rho) - 2 * np.log10(r["temperature"]) + 12 > -6)
                                                          & (np.log10(rho) - 2 * np.log10(r["temperature"]) + 12 < -3.5))))


def test_compute_saha_composition_and_default_warning():
    rho, u = np.array([1e-10]), np.array([1e12])
    a = pe.compute(2, rho, u=u, params={"gamma": 5 / 3, "mu": 0.6}, quantities=["x_HII", "temperature"])
    assert any("X = 0.74" in w for w in a.warnings)
    b = pe.compute(2, rho, u=u, params={"gamma": 5 / 3, "mu": 0.6}, composition={"X": 0.7, "Z": 0.02},
                   quantities=["x_HII", "temperature"])
    assert not any("X = 0.74" in w for w in b.warnings)
    ref = O.saha(rho, b["temperature"], 0.7, 0.28)[0]
    np.testing.assert_allclose(b["x_HII"], ref, rtol=1e-12)
    assert a["x_HII"][0] != b["x_HII"][0]


def test_compute_ieos24_opacities_as_quantities(tmp_path):
    from phantomeos_cli.testing.lombardi_tables import PowerLawGas, lombardi_grid, write_lombardi_table

    gas = PowerLawGas()
    grid = lombardi_grid(gas)
    write_lombardi_table(tmp_path, grid)
    i, j = np.meshgrid(np.arange(3, 20, 4), np.arange(2, 28, 5), indexing="ij")
    rho, Tn, u = grid[i, j, 0].ravel(), grid[i, j, 1].ravel(), grid[i, j, 2].ravel()
    r = pe.compute(24, rho, u=u, tables=str(tmp_path), quantities=["kappa_bar", "kappa_part"])
    assert list(r) == ["kappa_bar", "kappa_part"] and "kappa_bar" not in r.extra
    # at the table's nodes the lookup returns the table's own opacities
    np.testing.assert_allclose(r["kappa_bar"], gas.kappa_bar(rho, Tn), rtol=1e-12)
    np.testing.assert_allclose(r["kappa_part"], gas.kappa_part(rho, Tn), rtol=1e-12)
    plain = pe.compute(24, rho, u=u, tables=str(tmp_path))  # not asked: still an extra output, as before
    np.testing.assert_array_equal(plain.extra["kappa_bar"], r["kappa_bar"])
    assert r.unit_of("kappa_bar") == "cm^2/g"


@pytest.mark.parametrize("ieos, q, words", [(2, "x_H2", "ieos 20"), (1, "kappa_bar", "ieos 24"),
                                            (2, "e_rec", "ieos 20"), (2, "beta_rad", "radiation"),
                                            (16, "entropy", "nuclear"), (23, "x_HII", "Tillotson")])
def test_quantity_the_eos_cannot_give_is_one_line(ieos, q, words):
    with pytest.raises(UnsupportedEOSError) as e:
        pe.compute(ieos, np.ones(2), u=np.ones(2), quantities=[q])
    msg = str(e.value)
    assert "\n" not in msg and q in msg and words in msg


def test_aliases_and_units_table():
    from phantomeos_cli.quantities import canonical_name

    assert canonical_name("s") == "entropy" and canonical_name("erec") == "e_rec"
    assert STAR.cgs_factor("specific_entropy") == STAR.unit_ergg


# ---- Phantom's own values (../shared/reference/derived) ---------------------------------------------------
needs_shared = pytest.mark.skipif(not dref.have(), reason="../shared/reference/derived not present")

#: worst error allowed: kernel at Phantom's T (round-off), compute() through our EOS (its tolerance)
TOL = {("entropy.csv", "kernel"): 4e-15, ("entropy.csv", "compute"): 1e-14,
       ("saha.csv", "kernel"): 4e-15, ("saha.csv", "compute"): 1e-13,
       ("ieos20_ionisation.csv", "kernel"): 4e-15, ("ieos20_ionisation.csv", "compute"): 1e-10}


@needs_shared
@pytest.mark.parametrize("name", list(dref.FILES))
@pytest.mark.parametrize("mode", ["kernel", "compute"])
def test_against_phantom(name, mode):
    worst = dref.compare(name, mode)
    assert set(worst) == set(dref.FILES[name])
    for q, (err, rows) in worst.items():
        assert rows > 100, q
        assert err <= TOL[(name, mode)], f"{name} {mode} {q}: {err:.3g}"


# ---- the pipeline: recompute -q, HDF5 units, run history, DataFrames, plots -------------------------------
DATA = __import__("pathlib").Path(__file__).parent / "data" / "mpistar2_ieos2"


@pytest.fixture(scope="module")
def star_run(tmp_path_factory):
    import shutil

    d = tmp_path_factory.mktemp("star2")
    for f in DATA.iterdir():
        shutil.copy(f, d / f.name)
    return d


def test_recompute_q_entropy_writes_units_history_and_reads_only_what_it_needs(star_run):
    import csv

    import h5py
    from click.testing import CliRunner

    from phantomeos_cli.cli import cli
    from phantomeos_cli.pipeline import plan, recompute_dump

    out = star_run / "out"
    res = CliRunner().invoke(cli, ["recompute", str(star_run / "star_00000"), str(star_run / "star_00002"),
                                   "-q", "entropy,x_HII", "--units", "cgs", "-o", str(out) + "/"])
    assert res.exit_code == 0, res.output
    full = recompute_dump(star_run / "star_00000")  # P, T of the run's own EOS
    with h5py.File(out / "star_00000.eos.h5") as f:
        names = set(f) if "entropy" in f else set(next(iter(f.values())))
        g = f if "entropy" in f else next(iter(f.values()))
        assert {"entropy", "x_HII", "density"} <= names and "pressure" not in names and "temperature" not in names
        assert g["entropy"].attrs["units"] == "erg/(g K)"
        s = g["entropy"][()]
    u = full.dump.units
    mu = float(full.result.params.mu)
    ref = O.entropy(full.density * u.unit_density, full.result["pressure"] * u.unit_pressure, mu, 1)
    np.testing.assert_allclose(s, ref, rtol=1e-13)
    with open(out / "phantom-eos-run.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 2 and float(rows[0]["entropy_max"]) == pytest.approx(ref.max() / u.unit_ergg, rel=1e-13)
    assert float(rows[0]["entropy_min"]) == pytest.approx(ref.min() / u.unit_ergg, rel=1e-13)
    pl = plan(star_run / "star_00000", quantities=["entropy"])
    assert "u" in pl.columns and "x" not in pl.columns  # entropy of ieos 2 needs rho, u only


def test_frame_and_plot_of_derived(star_run, tmp_path):
    from phantomeos_cli.analysis.plots import plot
    from phantomeos_cli.pipeline import recompute_dump

    dr = recompute_dump(star_run / "star_00000", quantities=["entropy", "temperature"])
    df = dr.to_frame()
    assert "entropy" in df.columns and "T" in df.columns and len(df) == dr.result["entropy"].size
    png, info = plot(star_run / "star_00000", tmp_path / "s.png", kind="hist", quantity="s")
    assert png.is_file() and png.stat().st_size > 1000


def test_docs_table_is_the_registry_s():
    page = (__import__("pathlib").Path(__file__).parents[1] / "docs" / "derived.md").read_text()
    for row in spec.markdown_table():
        assert row in page, f"docs/derived.md is stale (paste spec.markdown_table()): {row}"


# ---- mach, h_over_r, toomre_q (from a dump) -------------------------------------------------------------
DISC = __import__("pathlib").Path(__file__).parent / "data" / "mpidisc_ieos3" / "disc_00000"


@pytest.fixture(scope="module")
def disc_result():
    from phantomeos_cli.pipeline import recompute_dump

    dr = recompute_dump(DISC, quantities=["mach", "h_over_r", "toomre_q", "sound_speed"])
    c = next(dr.dump.chunks(["x", "y", "z", "vx", "vy", "vz"], dr.dump.n_rows)).columns
    rows = np.flatnonzero(np.isin(np.arange(dr.dump.n_rows) + 1, dr.index)) if hasattr(dr, "index") else None
    xyz = np.column_stack([np.asarray(c[k], float)[rows] for k in "xyz"])
    v = np.column_stack([np.asarray(c[k], float)[rows] for k in ("vx", "vy", "vz")])
    return dr, xyz, v


def test_kinematics_match_the_oracle(disc_result):
    dr, xyz, v = disc_result
    r = dr.result
    m = np.full(xyz.shape[0], dr.dump.massoftype()[0])
    nb = int(min(64, max(8, int(np.sqrt(xyz.shape[0]) / 2))))
    mach, hr, q = O.kinematics(xyz, v, m, r["sound_speed"], (0.0, 0.0, 0.0), disc=True, n_annuli=nb)
    for ours, ref in ((r["mach"], mach), (r["h_over_r"], hr), (r["toomre_q"], q)):
        np.testing.assert_array_equal(np.isnan(ours), np.isnan(ref))
        np.testing.assert_allclose(ours, ref, rtol=1e-10, equal_nan=True)
    assert any("local circular velocity" in w for w in r.warnings)


def test_h_over_r_is_the_setup_s(disc_result):
    # disc.setup: H_R = 0.05 at R_ref = 10 with qindex 0.5 (cs ~ R^-1/2, so H/R is the same at every R), where the
    # cs_min floor does not act (R < 10 here)
    dr, xyz, _ = disc_result
    R = np.hypot(xyz[:, 0], xyz[:, 1])
    sel = (R > 3) & (R < 9)
    assert np.nanmedian(dr.result["h_over_r"][sel]) == pytest.approx(0.05, rel=0.02)
    assert np.nanmedian(dr.result["mach"][sel]) < 1.0  # against the local rotation, not the orbital speed


def test_toomre_q_against_the_setup_surface_density(disc_result):
    # Sigma = disc_m (2 - p) / (2 pi (R_out^(2-p) - R_in^(2-p))) R^-p (1 - sqrt(R_in/R)) with p = 1 (setup default),
    # Keplerian kappa = Omega = R^-1.5 (G = M = 1): Q = cs Omega/(pi Sigma); annuli smear it by a few per cent
    dr, xyz, _ = disc_result
    R = np.hypot(xyz[:, 0], xyz[:, 1])
    sel = (R > 4) & (R < 9)
    cs = dr.result["sound_speed"][sel]
    Rs = R[sel]
    grid = np.linspace(1, 30, 200001)
    f = grid ** -1 * (1 - np.sqrt(1 / grid)) * grid
    norm = 0.05 / (2 * np.pi * np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(grid)))  # disc_m = int Sigma 2 pi R dR
    sigma = norm * Rs ** -1 * (1 - np.sqrt(1 / Rs))
    q_ref = cs * Rs ** -1.5 / (np.pi * sigma)
    assert np.nanmedian(dr.result["toomre_q"][sel] / q_ref) == pytest.approx(1.0, rel=0.1)


def test_kinematics_need_a_dump_and_velocities():
    from phantomeos_cli.errors import MissingInputError

    with pytest.raises(MissingInputError) as e:
        pe.compute(2, np.ones(3), u=np.ones(3), params={"gamma": 5 / 3}, quantities=["mach"])
    assert "from a dump" in str(e.value) and "\n" not in str(e.value)


# ---- Phantom-made values shipped with the project (tests/data/derived_phantom, see its README) ---------
PHANTOM_MADE = __import__("pathlib").Path(__file__).parent / "data" / "derived_phantom"


def _csv(name):
    import csv

    with open(PHANTOM_MADE / name, newline="") as fh:
        rows = list(csv.DictReader(fh))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


def test_saha_other_compositions_against_phantom():
    d = _csv("saha.csv")
    o = saha.ionisation_fraction(d["rho_cgs"], d["T"], d["X"], d["Y"])
    for q, col in (("x_HII", "xh1"), ("x_HeII", "xhe1"), ("x_HeIII", "xhe2")):
        ref = d[col]
        err = np.abs(o[q] - ref) / np.maximum(np.abs(ref), dref.FRACTION_FLOOR)
        assert err.max() <= 4e-15, (q, err.max())
    for q, col in (("x_HI", "xh0"), ("x_HeI", "xhe0")):  # neutral fractions: 1 - (ionised), cancellation
        assert np.max(np.abs(o[q] - d[col])) <= 1e-15, q


def test_entropy_against_phantom():
    d = _csv("entropy.csv")
    for ient in (1, 2):
        m = d["ientropy"] == ient
        s = entropy.entropy(d["rho_cgs"][m], d["P_cgs"][m], d["mu"][m], ient)
        assert np.max(np.abs(s / d["entropy"][m] - 1)) <= 4e-15, ient


def test_lombardi_opacities_against_phantom(tmp_path):
    from phantomeos_cli.testing.lombardi_tables import lombardi_grid, write_lombardi_table

    write_lombardi_table(tmp_path, lombardi_grid())  # the table Phantom read (README: made the same way)
    d = _csv("opacity.csv")
    r = pe.compute(24, d["rho_cgs"], u=d["u_cgs"], tables=str(tmp_path),
                   quantities=["kappa_bar", "kappa_part", "temperature", "mu"])
    for q, col in (("kappa_bar", "kappa_bar"), ("kappa_part", "kappa_part"), ("temperature", "T"), ("mu", "mu")):
        np.testing.assert_array_equal(r[q], d[col], err_msg=q)  # bit for bit, off the table too
    from phantomeos_cli.eos.stamatellos.model import FLAG_RHO_ABOVE, FLAG_RHO_BELOW

    assert r.flags.get(FLAG_RHO_ABOVE, 0) > 0 and r.flags.get(FLAG_RHO_BELOW, 0) > 0  # off-table rows are in it


def test_entropy_ieos20_is_gas_plus_radiation_at_its_own_temperature():
    rho = np.array([1e-10, 1e-7, 1e-4])
    u = np.array([3e12, 3e13, 3e14])
    r = pe.compute(20, rho, u=u, params={"X": 0.7, "Z": 0.02}, quantities=["entropy", "temperature", "mu"])
    T, mu = r["temperature"], r["mu"]
    closed = kb_on_mh / mu * np.log(T ** 1.5 / rho) + 4.0 * radconst * T ** 3 / (3.0 * rho)
    np.testing.assert_allclose(r["entropy"], closed, rtol=1e-12)


def test_quantity_table_agrees_with_the_spec():
    from phantomeos_cli.eos import all_models
    from phantomeos_cli.eos.registry import models_yielding
    from phantomeos_cli.quantities import QUANTITIES, derived_outputs

    assert set(derived_outputs()) == set(spec.DERIVED)
    for q in derived_outputs():
        givers = [i for i, m in all_models().items() if spec.DERIVED[q].unavailable(m) is None]
        assert models_yielding(q) == givers, q
        assert QUANTITIES[q].source == "derived"


# ---- ieos 20's opt-in exact derivative mode (sound_speed_exact, gamma_exact) -----------------------------
def _exact_cases():
    rng = np.random.default_rng(21)
    rho = np.concatenate([10 ** rng.uniform(-12, -2, 10), [1e-6, 1e-3]])
    u = np.concatenate([10 ** rng.uniform(11, 14.5, 10), [0.0, 0.0]])
    return rho, u


def test_exact_mode_against_mpmath():
    from phantomeos_cli.eos.gasradrec.ionization import eion_for

    rho, u = _exact_cases()
    rho, u = rho[:10], u[:10]
    r = pe.compute(20, rho, u=u, params={"X": 0.7, "Z": 0.02},
                   quantities=["temperature", "sound_speed", "sound_speed_exact", "gamma", "gamma_exact"])
    worst_exact = worst_phantom = 0.0
    for i in range(rho.size):
        cs2, gam = O.gasradrec_cs2_mpmath(rho[i], r["temperature"][i], 0.7, 0.28, eion_for(0))
        assert r["sound_speed_exact"][i] ** 2 == pytest.approx(cs2, rel=1e-13)
        assert r["gamma_exact"][i] == pytest.approx(gam, rel=1e-13)
        worst_exact = max(worst_exact, abs(r["sound_speed_exact"][i] ** 2 / cs2 - 1))
        worst_phantom = max(worst_phantom, abs(r["sound_speed"][i] ** 2 / cs2 - 1))
    # the default stays Phantom's (its dxion lacks 1/ln 10): far from the exact derivative in ionisation zones
    assert worst_phantom > 1e-3 > worst_exact


def test_exact_mode_agrees_with_phantom_where_the_fractions_saturate():
    # fully ionised: the fractions are constant, so Phantom's forward differences are its only error (~1e-9)
    rho = np.array([1e-6, 1e-3])
    T = np.array([3e7, 1e8])
    imu = 0.7 + 0.25 * 0.28 + 0.5
    erec = 0.5 * 4.36e12 * 0.7 + 1.312e13 * 0.7 + 0.25 * (2.3723e13 + 5.2505e13) * 0.28
    u = (1.5 * Rg * imu * T * rho + radconst * T ** 4) / rho + erec
    r = pe.compute(20, rho, u=u, params={"X": 0.7, "Z": 0.02}, quantities=["sound_speed", "sound_speed_exact"])
    np.testing.assert_allclose(r["sound_speed"], r["sound_speed_exact"], rtol=1e-8)


def test_set_x_z_gives_saha_its_composition_on_the_command_line(star_run, tmp_path):
    import h5py
    from click.testing import CliRunner

    from phantomeos_cli.cli import cli
    from phantomeos_cli.pipeline import recompute_dump

    out = tmp_path / "x.eos.h5"
    res = CliRunner().invoke(cli, ["recompute", str(star_run / "star_00000"), "-q", "x_HII,temperature",
                                   "--set", "X=0.7", "--set", "Z=0.02", "-o", str(out)])
    assert res.exit_code == 0, res.output
    assert "X = 0.74" not in res.output and "ignored" not in res.output
    with h5py.File(out) as f:
        g = f if "x_HII" in f else next(iter(f.values()))
        x, T = g["x_HII"][()], g["temperature"][()]
    dr = recompute_dump(star_run / "star_00000")
    ref = O.saha(dr.density * dr.dump.units.unit_density, T, 0.7, 0.28)[0]
    np.testing.assert_allclose(x, ref, rtol=1e-12)
    bad = CliRunner().invoke(cli, ["recompute", str(star_run / "star_00000"), "-q", "x_HII", "--set", "X=1.5",
                                   "-o", str(tmp_path / "y.eos.h5")])
    assert bad.exit_code != 0 and "X=1.5" in bad.output


# ---- ieos 12's and 20's entropy at the EOS's own T (no second solve) equals Phantom's re-solve from P ------
@pytest.mark.parametrize("ieos, params", [(12, {"mu": 0.6}), (20, {"X": 0.7, "Z": 0.02})])
def test_entropy_at_the_eos_temperature_equals_the_resolve_from_pressure(ieos, params):
    rng = np.random.default_rng(ieos)
    n = 4000
    rho = 10 ** rng.uniform(-14, 0, n)
    T = 10 ** rng.uniform(1.5, 8, n)
    u = 1.5 * 8.314e7 * T / 0.6 + radconst * T ** 4 / rho
    qs = ["entropy", "pressure", "temperature"] + (["mu"] if ieos == 20 else [])
    r = pe.compute(ieos, rho, u=u, params=params, quantities=qs)
    ok = np.isfinite(r["temperature"])
    assert ok.sum() > 0.95 * n
    mu = r["mu"] if ieos == 20 else 0.6
    resolved = O.entropy(rho, r["pressure"], mu, 2)  # Phantom's entropy(rho, P, mu, 2): T solved again from P
    gas = kb_on_mh / mu * np.abs(np.log(r["temperature"] ** 1.5 / rho))
    scale = (gas + 4.0 * radconst * r["temperature"] ** 3 / (3.0 * rho))[ok]
    err = np.abs(r["entropy"][ok] - resolved[ok]) / scale
    assert err.max() <= 1e-14, err.max()
    # the kernel itself: the same expression as entropy_cgs's after its solve, at a given T (round-off)
    s_at = entropy.entropy_gasrad_at(rho[ok], r["temperature"][ok], np.broadcast_to(mu, (n,))[ok])
    np.testing.assert_array_equal(s_at, r["entropy"][ok])
    assert np.isnan(entropy.entropy_gasrad_at(np.array([1.0, -1.0, 1.0]), np.array([0.0, 10.0, np.nan]), 0.6)).all()


# ---- ieos 10: ientropy 3, the MESA tables' entropy, against Phantom's own eos::entropy ------------------
MESA_TABLES = __import__("pathlib").Path(__file__).parent / "data" / "tabulated" / "tables" / "ieos10"
MESA_ENTROPY = MESA_TABLES.parents[1] / "mesa_entropy.csv"


@pytest.mark.parametrize("config", ["X0.70_Z0.02", "X0.74_Z0.01"])
def test_mesa_entropy_is_phantoms_bit_for_bit(config):
    import csv

    from phantomeos_cli.eos.mesa.model import FLAG_BEYOND, FLAG_EDGE

    with open(MESA_ENTROPY) as fh:
        rows = [r for r in csv.DictReader(fh) if r["config"] == config]
    assert len(rows) > 500
    rho = np.array([float(r["rho"]) for r in rows])
    eint = np.array([float(r["eint"]) for r in rows])
    want = np.array([float(r["entropy"]) for r in rows])
    ierr = np.array([int(r["ierr"]) for r in rows])
    assert 0 < ierr.sum() < ierr.size  # interior (cubic) and edge/extrapolated (bilinear) rows both
    X, Z = float(rows[0]["X"]), float(rows[0]["Z"])
    r = pe.compute(10, rho, u=eint, params={"X": X, "Z": Z}, tables=MESA_TABLES, quantities=["entropy"])
    np.testing.assert_array_equal(r["entropy"], want)  # cgs units: code units of 1
    assert r.flags.get(FLAG_BEYOND, 0) + r.flags.get(FLAG_EDGE, 0) == ierr.sum()  # Phantom's ierr = 1 rows
    # in code units: divided by unit_ergg
    from phantomeos_cli.units import Units

    U = Units.from_dist_mass_G1(6.9595e10, 1.9891e33)
    rc = pe.compute(10, rho / U.unit_density, u=eint / U.unit_ergg, units=U, params={"X": X, "Z": Z},
                    tables=MESA_TABLES, quantities=["entropy", "pressure"])
    np.testing.assert_allclose(rc["entropy"] * U.unit_ergg, want, rtol=1e-14)
    assert list(rc) == ["entropy", "pressure"]


def test_mesa_entropy_bad_inputs_are_nan_and_flagged():
    from phantomeos_cli.eos.mesa.model import FLAG_BAD_INPUT

    r = pe.compute(10, np.array([1e-6, -1.0, 1e-6]), u=np.array([1e13, 1e13, 0.0]), params={"X": 0.7, "Z": 0.02},
                   tables=MESA_TABLES, quantities=["entropy"])
    assert np.isfinite(r["entropy"][0]) and np.isnan(r["entropy"][1:]).all()
    assert sum(r.flags.values()) == 2 and (FLAG_BAD_INPUT in r.flags or any("rho < 0" in k for k in r.flags))
