"""The regeneration of the generated docs (benchmarks/make_perf_docs.py), on tiny cases: a failing benchmark
case fails the regeneration (non-zero exit, the case named, nothing written), every file of one run carries
one commit, a dirty tree is refused, and every generated page the docs show has a job.  Nothing is timed."""
from __future__ import annotations

import importlib.util
import re
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BENCH_EOS = ROOT / "benchmarks" / "bench_eos.py"

GOOD_CASES = """
import numpy as np

def cases(n, rng):
    rho, u = np.full(n, 1e-3), np.full(n, 2.0)
    return [{"label": "tiny ideal gas", "ieos": 2, "kwargs": {"rho": rho, "u": u, "params": {"gamma": 5 / 3}},
             "reference": {"pressure": (2 / 3) * rho * u}}]
"""
BAD_CASES = """
import numpy as np

def cases(n, rng):
    return [{"label": "an ieos nobody has", "ieos": 987654, "kwargs": {"rho": np.ones(n)}}]
"""


@pytest.fixture(scope="module")
def mpd():
    spec = importlib.util.spec_from_file_location("make_perf_docs", ROOT / "benchmarks" / "make_perf_docs.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules["make_perf_docs"] = mod  # dataclasses look their module up there
    try:
        spec.loader.exec_module(mod)
        yield mod
    finally:
        sys.modules.pop("make_perf_docs", None)


def _cases_dir(path: Path, *texts: str) -> Path:
    path.mkdir()
    for i, text in enumerate(texts):
        (path / f"cases_{i}.py").write_text(textwrap.dedent(text))
    return path


def test_bench_eos_exits_1_naming_a_failing_case(tmp_path):
    cases = _cases_dir(tmp_path / "cases", GOOD_CASES, BAD_CASES)
    res = subprocess.run([sys.executable, str(BENCH_EOS), "--n", "4", "--repeat", "1", "--cases-dir", str(cases)],
                         capture_output=True, text=True, timeout=600)
    assert res.returncode == 1, res.stderr
    assert "tiny ideal gas" in res.stdout  # the other cases still ran
    assert "1 case(s) failed: an ieos nobody has" in res.stderr


def test_bench_eos_of_good_cases_exits_0(tmp_path):
    cases = _cases_dir(tmp_path / "cases", GOOD_CASES)
    res = subprocess.run([sys.executable, str(BENCH_EOS), "--n", "4", "--repeat", "1", "--cases-dir", str(cases)],
                         capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    row = next(ln for ln in res.stdout.splitlines() if ln.startswith("tiny ideal gas"))
    assert float(row.split()[-1]) < 1e-14  # worst error against the case's reference: P = (gamma-1) rho u


def _jobs(mpd, tmp_path):
    writer = tmp_path / "writer.py"
    writer.write_text(textwrap.dedent("""
        import argparse, pathlib
        ap = argparse.ArgumentParser(); ap.add_argument("--out"); ap.add_argument("--commit")
        a = ap.parse_args()
        pathlib.Path(a.out).write_text(f"# a page (commit {a.commit})\\n")
    """))
    good = _cases_dir(tmp_path / "good", GOOD_CASES)
    bad = _cases_dir(tmp_path / "bad", GOOD_CASES, BAD_CASES)
    quick = ("--n", "4", "--repeat", "1", "--cases-dir")
    return {"tiny": mpd.Job(str(BENCH_EOS), quick=(*quick, str(good))),
            "page": mpd.Job(str(writer), markdown=True, target="docs/page.md", writes_file=True),
            "broken": mpd.Job(str(BENCH_EOS), quick=(*quick, str(bad)))}


def test_regeneration_stamps_one_commit_and_a_failing_case_fails_it(mpd, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(mpd, "JOBS", _jobs(mpd, tmp_path))
    out = tmp_path / "out"
    assert mpd.regenerate(["tiny", "page"], quick=True, out=out) == 0
    tiny, page = (out / "tiny.md").read_text(), (out / "page.md").read_text()
    commit = re.search(r"at commit `([^`]+)`", tiny).group(1)
    assert commit.split()[0] == mpd.head_commit()
    assert page == f"# a page (commit {commit})\n"
    assert tiny.startswith(f"*`python {BENCH_EOS} --n 4 --repeat 1 --cases-dir ")
    assert "```text\n" in tiny and "tiny ideal gas" in tiny
    assert sorted(p.name for p in out.iterdir()) == ["page.md", "tiny.md"]  # no staging folder left
    capsys.readouterr()

    out2 = tmp_path / "out2"
    assert mpd.regenerate(["tiny", "broken", "page"], quick=True, out=out2) == 1
    err = capsys.readouterr().err
    assert "broken: FAILED: exit 1" in err and "an ieos nobody has" in err
    assert "make_perf_docs: FAILED: broken; nothing written" in err
    assert not list(out2.glob("*.md"))  # not even the jobs that succeeded: one run, one commit, or nothing
    staging = [p for p in out2.iterdir() if p.name.startswith(".staging-")]
    assert len(staging) == 1 and (staging[0] / "tiny.md").is_file()  # kept for a look


def test_a_dirty_tree_is_refused_and_generated_files_do_not_count(mpd, tmp_path, monkeypatch, capsys):
    monkeypatch.setattr(mpd, "JOBS", _jobs(mpd, tmp_path))
    repo = tmp_path / "repo"
    (repo / "docs" / "perf").mkdir(parents=True)
    (repo / "code.py").write_text("x = 1\n")
    (repo / "docs" / "perf" / "tiny.md").write_text("old\n")
    git = ["git", "-C", str(repo), "-c", "user.email=t@t", "-c", "user.name=t"]
    subprocess.run([*git, "init", "-q"], check=True)
    subprocess.run([*git, "add", "."], check=True)
    subprocess.run([*git, "commit", "-qm", "x"], check=True)
    (repo / "docs" / "perf" / "tiny.md").write_text("regenerated\n")
    assert mpd.dirty_files(repo) == []
    (repo / "code.py").write_text("x = 2\n")
    (repo / "new.py").write_text("")
    assert sorted(mpd.dirty_files(repo)) == ["code.py", "new.py"]
    assert mpd.regenerate(["tiny"], root=repo) == 2
    assert "refusing: the tree has uncommitted changes (code.py, new.py)" in capsys.readouterr().err
    assert (repo / "docs" / "perf" / "tiny.md").read_text() == "regenerated\n"


def test_every_generated_page_has_a_job_with_a_quick_command(mpd):
    """Every docs/perf file and every <!-- benchmark: NAME --> the pages paste in is a job; each job
    has a --quick command of its own; the validation page is one of the jobs."""
    names = set(mpd.JOBS)
    files = {p.stem for p in (ROOT / "docs" / "perf").glob("*.md")}
    pasted = set(re.findall(r"<!-- benchmark: (\S+) -->", "\n".join(p.read_text() for p in (ROOT / "docs").glob("*.md"))))
    assert files <= names and pasted <= names, (files - names, pasted - names)
    assert mpd.target("validation") == "docs/validation.md"
    for name, job in mpd.JOBS.items():
        assert (ROOT / job.script).is_file(), name
        assert job.quick != job.args or job.writes_file, f"{name}: --quick would run the full benchmark"
    assert len({mpd.target(n) for n in names}) == len(names)


def test_jobs_import_the_checkout_being_regenerated_not_an_installed_copy(mpd, tmp_path):
    """A job runs with the regenerated root first on PYTHONPATH: a benchmark that imports the package
    gets that checkout's code even where an editable install points at another checkout (the
    regeneration of a clone once timed the installed checkout's code in three benchmarks)."""
    root = tmp_path / "clone"
    (root / "phantomeos_cli").mkdir(parents=True)
    (root / "phantomeos_cli" / "__init__.py").write_text("WHICH = 'the clone'\n")
    probe = "import phantomeos_cli; print(getattr(phantomeos_cli, 'WHICH', phantomeos_cli.__file__))"
    res = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, cwd=tmp_path,
                         env=mpd.job_env(root), timeout=120)
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == "the clone"


def test_bench_gasradrec_runs_with_its_default_tolerances(mpd):
    """Its default --rtol list stays inside eos_rtol's range (1e-14 to 1e-3): a value below it made the
    benchmark, and with it the whole regeneration, fail."""
    res = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "bench_gasradrec.py"), "--n", "50", "--repeat",
                          "1", "--solvers", "kernel"], capture_output=True, text=True, timeout=600,
                         env=mpd.job_env(ROOT))
    assert res.returncode == 0, res.stderr[-1500:]
    assert "1e-14" in res.stdout and "1e-06" in res.stdout
