"""The documentation site (issue 12): the getting-started page runs as written (every command and
Python block, in a copy of sample_dumps/), no page holds an untested Python block, the generated
pages (EOS families, validation) come from their scripts, the performance page types no number,
and ``mkdocs build --strict`` passes."""
import importlib.util
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
SAMPLES = ROOT / "sample_dumps"
INCLUDE = re.compile(r'^--8<-- "([^"]+)"\s*$')
FENCE = re.compile(r"^```(\w*)\s*$")


def _load(name: str):
    spec = importlib.util.spec_from_file_location(name, DOCS / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _blocks(page: Path):
    """(language, body lines) of every fenced block of a page."""
    out, lang, body = [], None, []
    for line in page.read_text().splitlines():
        m = FENCE.match(line)
        if m and lang is None:
            lang, body = m.group(1), []
        elif line.strip() == "```" and lang is not None:
            out.append((lang, body))
            lang = None
        elif lang is not None:
            body.append(line)
    return out


def _includes(page: Path) -> list:
    return [INCLUDE.match(b[0]).group(1) for _lang, b in _blocks(page) if len(b) == 1 and INCLUDE.match(b[0])]


def _env() -> dict:
    env = dict(os.environ)
    env["PATH"] = f"{Path(sys.executable).parent}{os.pathsep}{env.get('PATH', '')}"
    env["MPLBACKEND"] = "Agg"
    return env


def test_getting_started_runs_as_written(tmp_path):
    """Every included snippet of the tutorial, in order, in a folder holding a copy of sample_dumps/,
    each Python block in a fresh interpreter (as a reader pasting it would)."""
    shutil.copytree(SAMPLES, tmp_path / "sample_dumps", ignore=shutil.ignore_patterns("*.eos*", "*.png"))
    page = DOCS / "getting-started.md"
    snippets = _includes(page)
    assert [Path(s).name for s in snippets] == ["recompute.sh", "quickstart.py", "join.py", "check.sh", "plot.sh",
                                                 "batch.sh", "batch.py"]
    # the install block is the README's first command, the one command not run here (it installs)
    installs = [b for lang, b in _blocks(page) if lang == "bash" and b and "python3 -m venv" in b[0]]
    assert installs == [["python3 -m venv .venv && . .venv/bin/activate && pip install -e '.[dev]' && "
                         "phantom-eos recompute sample_dumps/disc_00000"]]
    for rel in snippets:
        path = ROOT / rel
        cmd = ["bash", "-euo", "pipefail", str(path)] if path.suffix == ".sh" else [sys.executable, str(path)]
        run = subprocess.run(cmd, cwd=tmp_path, env=_env(), capture_output=True, text=True, timeout=600)
        assert run.returncode == 0, f"{rel}:\n{run.stdout[-3000:]}\n{run.stderr[-3000:]}"
    for made in ("sample_dumps/disc_00000.eos.h5", "disc_T_R.png", "sample_dumps/disc_00000.temperature.profile.png",
                 "eos/phantom-eos-run.csv", "eos/star_00000.eos.h5", "eos/star_00002.eos.h5"):
        assert (tmp_path / made).is_file(), made
    import pandas as pd

    hist = pd.read_csv(tmp_path / "eos" / "phantom-eos-run.csv")
    assert list(hist["dump"]) == ["star_00000", "star_00001", "star_00002"]


def test_quickstart_is_three_lines_and_gives_p_cs_t(tmp_path):
    """The three documented lines: a sarracen DataFrame with P, cs, T equal to recompute()'s."""
    import phantomeos_cli as pe

    lines = [ln for ln in (DOCS / "snippets" / "quickstart.py").read_text().splitlines() if ln.strip()]
    assert len(lines) == 3
    shutil.copytree(SAMPLES, tmp_path / "sample_dumps", ignore=shutil.ignore_patterns("*.eos*", "*.png"))
    ns: dict = {}
    cwd = os.getcwd()
    os.chdir(tmp_path)
    try:
        import matplotlib

        matplotlib.use("Agg")
        exec(compile("\n".join(lines), "quickstart.py", "exec"), ns)
    finally:
        os.chdir(cwd)
    sdf = ns["sdf"]
    dr = pe.recompute(SAMPLES / "disc_00000")
    np.testing.assert_array_equal(np.asarray(sdf.index), dr.index - 1)
    for col, q in (("P", "pressure"), ("cs", "sound_speed"), ("T", "temperature")):
        np.testing.assert_array_equal(sdf[col].to_numpy(), dr.result[q])
    assert (tmp_path / "disc_T_R.png").stat().st_size > 1000


def test_every_python_block_of_the_docs_is_a_tested_snippet():
    """A Python block on a page is an include of docs/snippets/*.py, each of which a test runs."""
    tested = {"docs/snippets/" + n for n in ("quickstart.py", "join.py", "batch.py", "read_output.py",
                                             "slurm_cluster.py")}
    used = set()
    for page in DOCS.glob("*.md"):
        for lang, body in _blocks(page):
            if lang in ("python", "py", "pycon"):
                assert len(body) == 1 and INCLUDE.match(body[0]), f"{page.name}: a Python block not from a snippet"
                used.add(INCLUDE.match(body[0]).group(1))
        used |= set(_includes(page))
    for rel in used:
        assert (ROOT / rel).is_file(), rel
    on_disk = {f"docs/snippets/{p.name}" for p in (DOCS / "snippets").iterdir() if p.suffix in (".py", ".sh")}
    assert on_disk == used, f"snippets no page includes: {sorted(on_disk - used)}"
    assert {u for u in used if u.endswith(".py")} == tested


@pytest.mark.parametrize("page", ["performance.md", "benchmarks.md"])
def test_performance_page_types_no_number(page):
    text = (DOCS / page).read_text()
    text = re.sub(r"```.*?```", "", text, flags=re.S)
    text = re.sub(r"`[^`]*`", "", text)
    text = re.sub(r"<!--.*?-->", "", text, flags=re.S)
    text = re.sub(r"\[[^\]]*\]\([^)]*\)", "", text)
    assert not re.search(r"\d", text), re.findall(r".{0,30}\d.{0,30}", text)
    assert len(re.findall(r"<!-- benchmark: bench_\w+ -->", (DOCS / page).read_text())) >= 2


def test_eos_family_pages_cover_the_registry():
    from phantomeos_cli.eos import all_models

    gen = _load("make_eos_reference")
    pages = gen.family_pages()
    seen = []
    for rel, (title, text) in pages.items():
        family = Path(rel).stem
        models = [m for m in all_models().values() if m.func.__module__.split(".")[2] == family]
        assert models, rel
        for m in models:
            seen.append(m.ieos)
            assert f"## ieos {m.ieos}: {m.name}" in text
            assert m.phantom_routine in text
            for s in m.parameters:
                assert f"| `{s.name}` |" in text, (rel, s.name)
        assert title.startswith(", ".join(str(m.ieos) for m in models))
        assert "## Departures from Phantom" in text
    assert sorted(seen) == sorted(all_models())
    assert gen.reference_markdown() == (DOCS / "eos_reference.md").read_text(), \
        "docs/eos_reference.md is stale: run python docs/make_eos_reference.py"


def test_validation_page_without_shared_says_so(tmp_path):
    gen = _load("make_validation")
    text = gen.make_page(tmp_path / "no-shared")
    assert "Reference data absent" in text and "no reference grid was compared" in text
    assert re.search(r"Generated by `python docs/make_validation.py` on \d{4}-\d\d-\d\d", text)
    rows = [ln for ln in text.splitlines() if ln.startswith("| tests/data/")]
    assert len(rows) == len(list((ROOT / "tests" / "data").glob("*/*.eosref.csv")))
    assert all(ln.endswith("| yes |") for ln in rows), rows
    assert "shared/dumps" not in text.replace("`shared/dumps` rows", "")
    # the committed page holds the same tests/data rows (rerun the script after changing a model)
    committed = (DOCS / "validation.md").read_text()
    assert committed.startswith("# Validation against Phantom")
    for ln in rows:
        assert ln in committed, f"docs/validation.md is stale (rerun python docs/make_validation.py): {ln}"


def test_mkdocs_build_strict(tmp_path):
    pytest.importorskip("mkdocs")
    pytest.importorskip("mkdocstrings")
    pytest.importorskip("mkdocs_click")
    run = subprocess.run([sys.executable, "-m", "mkdocs", "build", "--strict", "-q", "-d", str(tmp_path / "site")],
                         cwd=ROOT, env=_env(), capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stdout[-3000:] + run.stderr[-3000:]
    site = tmp_path / "site"
    for page in ("getting-started.html", "cli.html", "api.html", "validation.html", "performance.html",
                 "eos/idealplusrad.html", "output.html"):
        assert (site / page).is_file(), page
    cli = (site / "cli.html").read_text()
    for command in ("recompute", "info", "list-eos", "plot", "check"):
        assert f"phantom-eos {command}" in cli, command
    assert "def add_columns" not in (site / "api.html").read_text()
    assert "add_columns" in (site / "api.html").read_text()
    tutorial = (site / "getting-started.html").read_text()
    assert "pe.add_columns" in tutorial and "--8&lt;--" not in tutorial


def test_slurm_snippet_builds_the_job_script_it_describes():
    """docs/batch.md's SLURM cluster: the dask-jobqueue calls are real (the cluster object is made
    and its job script checked; no job is submitted)."""
    pytest.importorskip("dask_jobqueue")
    import importlib.util

    spec = importlib.util.spec_from_file_location("slurm_cluster", DOCS / "snippets" / "slurm_cluster.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    cluster = mod.make_cluster(host="127.0.0.1", dashboard_address=None)
    try:
        script = cluster.job_script()
        assert "#SBATCH --account=myproject" in script and "--nthreads 1" in script
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:") and cluster.scheduler_address in script
    finally:
        cluster.close()
