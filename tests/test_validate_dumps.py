"""End to end against Phantom: real dumps recomputed and compared with the per-particle P, cs, T that
Phantom's own EOS code computed after reading the same dump.

With ../shared present, every dump of ../shared/dumps and all its particles.  Without it (a fresh
clone), the in-repo subset tests/data/reference/dumps (tests/data/make_reference_subset.py): for every
case and dump, about 70 of Phantom's per-particle rows; the dumps copied whole there are recomputed
end to end (reader + EOS) and compared on those rows, the others are recomputed from the inputs Phantom
recorded in the row (rho, x, y, z, u; parameters, sinks and units from the .meta.txt) so every real
case is compared with Phantom on a fresh clone too.
"""
import csv
from pathlib import Path

import numpy as np
import pytest
from phantom_reference import DUMP_REFERENCE, DUMPS, relative_error

from phantomeos_cli import compute
from phantomeos_cli.eos import supported
from phantomeos_cli.pipeline import recompute_dump
from phantomeos_cli.units import Units

FULL = DUMP_REFERENCE == DUMPS


def _refs():
    return sorted(DUMP_REFERENCE.glob("*/*.eosref.csv"))


def _cases():
    out = []
    for ref in _refs():
        stem = ref.name[: -len(".eosref.csv")]
        for dump in (ref.with_name(stem), ref.with_name(stem + ".h5")):
            if dump.exists():
                out.append(pytest.param(dump, ref, id=f"{dump.parent.name}/{dump.name}"))
    return out


def _load_ref(path: Path):
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    return {k: np.array([float(r[k]) if r[k] not in ("", "nan") else np.nan for r in rows]) for k in rows[0]}


def _meta(ref: Path) -> dict:
    return dict((k.strip(), v.strip()) for k, v in (line.split(" = ", 1) for line in
                ref.with_name(ref.name.replace(".csv", ".meta.txt")).read_text().splitlines() if " = " in line))


def _checks(want, density, result):
    # one-fluid dust: the EOS sees the gas density rho (1 - dustfrac), Phantom's column 'rhogas'
    checks = {"rhogas" if "rhogas" in want else "rho": density, "P": result["pressure"], "cs": result["sound_speed"]}
    if "temperature" in result:
        checks["T"] = result["temperature"]
    for key in ("gamma", "mu"):
        if key in result and f"{key}_eos" in want:
            checks[f"{key}_eos"] = result[key]
    return checks


def test_every_shared_case_is_in_the_subset():
    """The in-repo subset covers every real case and dump (so a fresh clone compares all of them)."""
    subset = Path(__file__).parent / "data" / "reference" / "dumps"
    have = {p.relative_to(subset) for p in subset.glob("*/*.eosref.csv")}
    assert len(have) >= 18
    if DUMPS.is_dir():
        assert have == {p.relative_to(DUMPS) for p in DUMPS.glob("*/*.eosref.csv")}


@pytest.mark.parametrize("dump,ref", _cases())
def test_dump_matches_phantom(dump, ref):
    ieos = int(_meta(ref)["ieos"])
    if ieos not in supported():
        pytest.skip(f"ieos {ieos} not implemented yet")
    if dump.suffix == ".h5":
        pytest.importorskip("h5py")
    want = _load_ref(ref)
    res = recompute_dump(dump)
    assert res.ieos == ieos
    index = want["index"].astype(int)
    if FULL:
        np.testing.assert_array_equal(res.index, index, err_msg="rows do not match the dump's gas")
        rows = np.arange(res.index.size)
    else:  # the subset: Phantom's rows are some of the dump's gas rows
        pos = {int(i): k for k, i in enumerate(res.index)}
        assert all(int(i) in pos for i in index), "a reference row is not among the dump's gas rows"
        rows = np.array([pos[int(i)] for i in index])
    tol = max(res.model.tolerance, 1e-14)
    res_rows = {k: np.asarray(v)[rows] for k, v in res.result.items()}
    for col, ours in _checks(want, np.asarray(res.density)[rows], res_rows).items():
        err = relative_error(ours, want[col])
        print(f"{dump.parent.name}/{dump.name} {col}: worst rel err {err.max():.3g} over {err.size} rows")
        assert err.max() <= tol, f"{col}: worst rel err {err.max():.3g} at row {int(err.argmax())}"


def _params_from_meta(meta: dict, ieos: int) -> dict:
    p = {"polyk": float(meta["polyk"]), "gamma": float(meta["gamma"]), "qfacdisc": float(meta["qfacdisc"]),
         "cs_min": float(meta["cs_min"]), "isink": int(meta["isink"]), "mu": float(meta["mu(gmw)"]),
         "X": float(meta["X"]), "Z": float(meta["Z"])}
    return p


@pytest.mark.parametrize("ref", _refs(), ids=lambda r: f"{r.parent.name}/{r.name}")
def test_particle_rows_match_phantom(ref):
    """Phantom's per-particle values recomputed from the inputs recorded with them (rho, x, y, z, u; the
    .meta.txt's parameters, sinks and units): the EOS and its parameters, without the reader."""
    meta = _meta(ref)
    ieos = int(meta["ieos"])
    if ieos not in supported():
        pytest.skip(f"ieos {ieos} not implemented yet")
    want = _load_ref(ref)
    sinks = np.array([[float(v) for v in meta[k].split()[:4]] for k in sorted(meta) if k.startswith("sink ")]
                     ).reshape(-1, 4)
    assert sinks.shape[0] == int(meta["nptmass"])
    rho = want["rhogas"] if "rhogas" in want else want["rho"]
    u = want["u"] if int(meta["maxvxyzu"]) >= 4 else None
    units = Units(float(meta["udist"]), float(meta["umass"]), float(meta["utime"]))
    res = compute(ieos, rho, u=u, xyz=np.column_stack([want["x"], want["y"], want["z"]]), sinks=sinks,
                  params=_params_from_meta(meta, ieos), units=units)
    from phantomeos_cli.eos import get_model
    tol = max(get_model(ieos).tolerance, 1e-14)
    checks = _checks(want, rho, res)
    checks.pop("rhogas", None)
    checks.pop("rho", None)
    for col, ours in checks.items():
        err = relative_error(ours, want[col])
        print(f"{ref.parent.name}/{ref.name} {col}: worst rel err {err.max():.3g} over {err.size} rows")
        assert err.max() <= tol, f"{col}: worst rel err {err.max():.3g} at row {int(err.argmax())}"
