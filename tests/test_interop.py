"""Outputs other tools read without phantom-eos (issue 12): the HDF5 file with plain h5py (the snippet
docs/output.md shows, run with phantomeos_cli unimportable), every dataset and attribute written
documented in docs/output.md and nothing documented that is never written, and ``--format phantom``
copies read by splash (``splash to ascii`` lists the new columns with our values)."""
import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest

import phantomeos_cli as pe
from phantomeos_cli.batch import recompute_run
from phantomeos_cli.io.dump import Dump
from phantomeos_cli.pipeline import recompute_to_file
from phantomeos_cli.units import Units

ROOT = Path(__file__).resolve().parents[1]
SAMPLES = ROOT / "sample_dumps"
DATA = ROOT / "tests" / "data"
DOCS = ROOT / "docs"


def _copy_samples(tmp_path: Path) -> Path:
    shutil.copytree(SAMPLES, tmp_path / "sample_dumps", ignore=shutil.ignore_patterns("*.eos*", "*.png"))
    return tmp_path


# ------------------------------------------------------------------ plain h5py, as docs/output.md shows
def test_the_documented_h5py_snippet_reads_cgs_values_without_phantom_eos(tmp_path):
    pytest.importorskip("unyt")
    snippet = DOCS / "snippets" / "read_output.py"
    assert "phantomeos_cli" not in snippet.read_text()
    assert '--8<-- "docs/snippets/read_output.py"' in (DOCS / "output.md").read_text()
    work = _copy_samples(tmp_path)
    dump = work / "sample_dumps" / "star_00000"
    recompute_to_file(dump)  # code units: the snippet must apply unit_cgs itself
    out = tmp_path / "values.npz"
    code = ("import sys, numpy as np\n"
            "sys.modules['phantomeos_cli'] = None  # unimportable: the snippet needs h5py only\n"
            f"ns = {{}}\nexec(compile(open({str(snippet)!r}).read(), 'read_output.py', 'exec'), ns)\n"
            f"np.savez({str(out)!r}, T=ns['T'], index=ns['index'], P_unyt=ns['P'].v, **ns['cgs'])\n")
    run = subprocess.run([sys.executable, "-c", code], cwd=work, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    got = np.load(out)
    dr = pe.recompute(dump)
    u = dr.dump.units
    np.testing.assert_array_equal(got["density"], dr.density * u.unit_density)
    np.testing.assert_array_equal(got["pressure"], dr.result["pressure"] * u.unit_pressure)
    np.testing.assert_array_equal(got["sound_speed"], dr.result["sound_speed"] * u.unit_velocity)
    np.testing.assert_array_equal(got["P_unyt"], got["pressure"])
    np.testing.assert_array_equal(got["T"], dr.result["temperature"])
    np.testing.assert_array_equal(got["index"], dr.index)
    # the same numbers as phantom-eos's own unit-aware arrays
    np.testing.assert_array_equal(dr.with_units()["pressure"].v, got["pressure"])


# ------------------------------------------------------------------ docs/output.md against the writer
def _documented(section_title: str) -> set:
    """Names in the first column of the tables under a docs/output.md heading."""
    text = (DOCS / "output.md").read_text()
    m = re.search(rf"^#+ {re.escape(section_title)}\s*$(.*?)(?=^#+ |\Z)", text, re.M | re.S)
    assert m, section_title
    names = set()
    for line in m.group(1).splitlines():
        if line.startswith("| `"):
            names |= set(re.findall(r"`([\w]+)`", line.split("|")[1]))
    return names


def _written(tmp_path: Path):
    """(root attributes, dataset names, dataset attribute names) of outputs covering every case: a
    batch run (provenance, history_row), iterative EOS with stored columns and a selection."""
    attrs, datasets, ds_attrs = set(), set(), set()
    work = _copy_samples(tmp_path)
    rep = recompute_run([work / "sample_dumps" / "star_00000"], f"{tmp_path / 'eos'}/", jobs=1)
    outs = [tmp_path / "eos" / "star_00000.eos.h5"]
    assert outs[0].is_file(), rep
    mpi = DATA / "mpistar2_ieos2"  # a dump with iorig
    (tmp_path / "mpi").mkdir()
    for name in ("star_00000", "star.in"):
        shutil.copy(mpi / name, tmp_path / "mpi" / name)
    outs.append(recompute_to_file(tmp_path / "mpi" / "star_00000").out)
    rng = np.random.default_rng(3)
    n = 40
    units = Units.from_dist_mass_G1(6.9595e10, 1.9891e33)
    for ieos in (12, 20):
        header = {"ieos": ieos, "hfact": 1.2, "massoftype": np.array([1e-6]), "gamma": 5 / 3,
                  "udist": units.udist, "umass": units.umass, "utime": units.utime}
        cols = {"h": (0.02 + 0.1 * rng.random(n)).astype(np.float32), "u": 0.1 + rng.random(n),
                "x": rng.normal(size=n), "y": rng.normal(size=n), "z": rng.normal(size=n),
                "temperature": 1e6 * (1 + rng.random(n))}
        d = Dump(tmp_path / f"star{ieos}_00000", "phantom", header, units, columns=cols)
        out = tmp_path / f"star{ieos}.eos.h5"
        recompute_to_file(d, out, infile=False, select="x > 0")
        outs.append(out)
    for out in outs:
        with h5py.File(out) as f:
            attrs |= set(f.attrs)
            for k in f:
                if isinstance(f[k], h5py.Dataset):
                    datasets.add(k)
                    ds_attrs |= set(f[k].attrs)
    return attrs, datasets, ds_attrs


def test_every_attribute_and_dataset_is_documented_and_nothing_else(tmp_path):
    attrs, datasets, ds_attrs = _written(tmp_path)
    doc_attrs = _documented("Root attributes")
    doc_datasets = _documented("Datasets")
    assert {"selection", "stored_comparison", "provenance", "history_row"} <= attrs
    assert {"gamma", "mu", "iterations", "converged"} <= datasets
    assert attrs <= doc_attrs, f"written but not in docs/output.md: {sorted(attrs - doc_attrs)}"
    assert doc_attrs <= attrs, f"in docs/output.md but never written: {sorted(doc_attrs - attrs)}"
    # datasets: every one written is documented; documented extras are the writer's known extra outputs
    assert datasets <= doc_datasets, f"written but not in docs/output.md: {sorted(datasets - doc_datasets)}"
    from phantomeos_cli.eos import all_models

    extras = {n for m in all_models().values() for n in m.extra_dimensions}  # registry extra_outputs
    from phantomeos_cli.quantities import derived_outputs

    # documented but not written here: extra outputs of other EOS, and derived quantities (written when asked)
    assert doc_datasets - datasets <= extras | set(derived_outputs()), sorted(doc_datasets - datasets)
    assert extras <= doc_datasets
    assert _documented("Dataset attributes") == {"units", "unit_cgs"}
    swift = ds_attrs - {"units", "unit_cgs"}
    assert swift, "SWIFT's unit attributes are written"
    text = (DOCS / "output.md").read_text()
    assert all(f"`{a}`" in text for a in swift), sorted(a for a in swift if f"`{a}`" not in text)


def test_documented_json_attributes_are_json(tmp_path):
    work = _copy_samples(tmp_path)
    out = tmp_path / "o.eos.h5"
    recompute_to_file(work / "sample_dumps" / "star_00000", out)
    with h5py.File(out) as f:
        params = json.loads(f.attrs["parameters"])
        assert params["mu"] == {"value": 0.6, "source": ".in"}
        assert json.loads(f.attrs["flags"]) == {} and isinstance(json.loads(f.attrs["warnings"]), list)
        assert f.attrs["units_system"] == "code" and f.attrs["dump_format"] == "phantom"


# ------------------------------------------------------------------ splash reads --format phantom copies
SPLASH = shutil.which("splash")


def _splash_ascii(path: Path) -> tuple[list, np.ndarray]:
    run = subprocess.run([SPLASH, "to", "ascii", "--codeunits", path.name], cwd=path.parent, capture_output=True,
                         text=True, timeout=300)
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
    ascii_file = path.with_name(path.name + ".ascii")
    assert ascii_file.is_file(), run.stdout[-2000:]
    lines = ascii_file.read_text().splitlines()
    header = [ln for ln in lines if ln.startswith("#")][-1]
    names = [c.strip() for c in re.split(r"\s{2,}", header.lstrip("#").strip())]
    rows = [[float("nan") if v == "*" else float(v) for v in ln.split()] for ln in lines if not ln.startswith("#")]
    return names, np.array(rows)


@pytest.mark.skipif(SPLASH is None, reason="splash is not installed (Debian: apt-get install splash); "
                                           "the --format phantom copy is not checked against splash")
@pytest.mark.parametrize("case", ["mpidisc_ieos3/disc_00002", "subrecords_ieos2/star_00002",
                                  "mpistar2_ieos2/star_00000"])
def test_splash_to_ascii_lists_the_new_columns(case, tmp_path):
    """Real Phantom dumps (MPI blocks, subrecords, accreted particles): splash lists pressure, cs and
    temperature beside the dump's own columns, with our values at each particle's row."""
    src = DATA / case
    for f in src.parent.iterdir():
        if f.name.endswith(".in") or f.name == src.name:
            shutil.copy(f, tmp_path / f.name)
    dump = tmp_path / src.name
    s = recompute_to_file(dump, fmt="phantom")
    names, rows = _splash_ascii(s.out)
    dr = pe.recompute(dump)
    for q, tag in (("pressure", "pressure"), ("sound_speed", "csound"), ("temperature", "temperature")):
        assert tag in names, f"splash lists {names}"
        col = rows[: dr.dump.n_rows, names.index(tag)]
        np.testing.assert_allclose(col[dr.index - 1], dr.result[q], rtol=1e-15, atol=0, err_msg=tag)
        rest = np.setdiff1d(np.arange(dr.dump.n_rows), dr.index - 1)
        assert np.isnan(col[rest]).all()
