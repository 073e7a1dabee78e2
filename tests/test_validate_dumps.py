"""End to end against Phantom: real dumps in ../shared/dumps, recomputed and compared with the
per-particle P, cs, T that Phantom's own EOS code computed after reading the same dump."""
import csv
from pathlib import Path

import numpy as np
import pytest
from phantom_reference import DUMPS, relative_error

from phantomeos_cli.eos import supported
from phantomeos_cli.pipeline import recompute_dump


def _cases():
    if not DUMPS.is_dir():
        return []
    out = []
    for ref in sorted(DUMPS.glob("*/*.eosref.csv")):
        stem = ref.name[: -len(".eosref.csv")]
        for dump in (ref.with_name(stem), ref.with_name(stem + ".h5")):
            if dump.exists():
                out.append(pytest.param(dump, ref, id=f"{dump.parent.name}/{dump.name}"))
    return out


def _load_ref(path: Path):
    with open(path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    return {k: np.array([float(r[k]) if r[k] not in ("", "nan") else np.nan for r in rows]) for k in rows[0]}


@pytest.mark.skipif(not DUMPS.is_dir(), reason="../shared/dumps not present")
@pytest.mark.parametrize("dump,ref", _cases())
def test_dump_matches_phantom(dump, ref):
    meta = dict(line.split(" = ", 1) for line in ref.with_name(ref.name.replace(".csv", ".meta.txt"))
                .read_text().splitlines() if " = " in line)
    ieos = int(meta["ieos"])
    if ieos not in supported():
        pytest.skip(f"ieos {ieos} not implemented yet")
    if dump.suffix == ".h5":
        pytest.importorskip("h5py")
    want = _load_ref(ref)
    res = recompute_dump(dump)
    assert res.ieos == ieos
    np.testing.assert_array_equal(res.index, want["index"].astype(int), err_msg="rows do not match the dump's gas")
    tol = max(res.model.tolerance, 1e-14)
    # one-fluid dust: the EOS sees the gas density rho (1 - dustfrac), Phantom's column 'rhogas'
    checks = {"rhogas" if "rhogas" in want else "rho": res.density, "P": res.result["pressure"], "cs": res.result["sound_speed"]}
    if "temperature" in res.result:
        checks["T"] = res.result["temperature"]
    for key in ("gamma", "mu"):
        if key in res.result and f"{key}_eos" in want:
            checks[f"{key}_eos"] = res.result[key]
    for col, ours in checks.items():
        err = relative_error(ours, want[col])
        print(f"{dump.parent.name}/{dump.name} {col}: worst rel err {err.max():.3g}")
        assert err.max() <= tol, f"{col}: worst rel err {err.max():.3g} at row {int(err.argmax())}"
