"""Reading native dumps: sample dumps, Phantom's density from float32 h, bad files."""
import hashlib
from pathlib import Path

import numpy as np
import pytest

from phantomeos_cli.errors import DumpReadError
from phantomeos_cli.io.read import read_dump
from phantomeos_cli.pipeline import density_from_h, gas_mask, recompute_dump

SAMPLES = Path(__file__).resolve().parents[1] / "sample_dumps"


@pytest.mark.parametrize("name,ieos,nsink", [("disc_00000", 3, 1), ("cbdisc_00000", 14, 2), ("star_00000", 2, 0)])
def test_sample_dumps_read(name, ieos, nsink):
    d = read_dump(SAMPLES / name)
    assert d.n == 3000 and d.nsink == nsink and int(d.header["ieos"]) == ieos
    assert d.columns["h"].dtype == np.float32  # as Phantom stores it
    assert (d.index == np.arange(1, 3001)).all()
    assert ("u" in d.columns) == (ieos == 2)


def test_density_from_float32_h():
    d = read_dump(SAMPLES / "disc_00000")
    h32 = d.columns["h"]
    rho = density_from_h(d, gas_mask(d))
    m = d.header["massoftype"][0]
    want = m * (d.header["hfact"] / h32.astype(np.float64)) ** 3
    np.testing.assert_allclose(rho, want, rtol=2e-16 * 4)
    # using the float32 h in float32 arithmetic would be visibly different
    assert np.abs(rho / (m * (np.float32(d.header["hfact"]) / h32) ** 3) - 1).max() > 1e-9


def test_missing_truncated_and_foreign_files(tmp_path):
    with pytest.raises(DumpReadError, match="no such file"):
        read_dump(tmp_path / "nothere_00001")
    raw = (SAMPLES / "disc_00000").read_bytes()
    trunc = tmp_path / "trunc_00000"
    trunc.write_bytes(raw[: len(raw) // 2])
    with pytest.raises(DumpReadError, match="trunc_00000"):
        read_dump(trunc)
    foreign = tmp_path / "notes.txt"
    foreign.write_text("hello, this is not a dump at all\n" * 10)
    with pytest.raises(DumpReadError, match="not a Phantom dump"):
        read_dump(foreign)
    empty = tmp_path / "empty_00000"
    empty.write_bytes(b"")
    with pytest.raises(DumpReadError, match="empty or truncated"):
        read_dump(empty)


def test_recompute_sample_does_not_touch_dump():
    path = SAMPLES / "cbdisc_00000"
    before = hashlib.sha256(path.read_bytes()).hexdigest()
    dr = recompute_dump(path)
    assert dr.ieos == 14 and dr.params.sources["mu"] == ".in"
    assert np.isfinite(dr.result["temperature"]).all()
    assert hashlib.sha256(path.read_bytes()).hexdigest() == before
