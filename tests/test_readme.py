"""The README (issue 12): its first two commands are the set-up the brief asks for and what CI runs,
its Python lines are the tested quickstart, the links it gives exist, and every speed figure it quotes
is in a benchmark script's output under docs/perf (so no number is typed by hand)."""
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()


def _blocks(lang: str) -> list[list[str]]:
    return [b.strip("\n").splitlines() for b in re.findall(rf"^```{lang}\n(.*?)^```", README, flags=re.S | re.M)]


def test_first_two_commands_install_in_a_venv_then_run_the_tests():
    first = _blocks("bash")[0]
    assert first == ["python3 -m venv .venv && . .venv/bin/activate && pip install -e '.[dev]' && "
                     "phantom-eos recompute sample_dumps/disc_00000",
                     "python -m pytest -q"]
    # the install command is the getting-started page's, which tests/test_docs.py runs after the install
    assert first[0] in (ROOT / "docs" / "getting-started.md").read_text()
    assert (ROOT / "sample_dumps" / "disc_00000").is_file()
    # CI runs exactly the README's test command
    ci = (ROOT / ".ci" / "run").read_text().splitlines()
    assert first[1] in ci


def test_python_lines_are_the_tested_quickstart():
    snippet = (ROOT / "docs" / "snippets" / "quickstart.py").read_text().strip().splitlines()
    assert _blocks("python")[0] == snippet


def test_python_section_runs_as_written(tmp_path):
    """The README's second Python block, in a folder holding a copy of sample_dumps/."""
    import shutil
    import subprocess
    import sys

    shutil.copytree(ROOT / "sample_dumps", tmp_path / "sample_dumps", ignore=shutil.ignore_patterns("*.eos*", "*.png"))
    before = {p.relative_to(tmp_path) for p in tmp_path.rglob("*")}
    block = "\n".join(_blocks("python")[1])
    assert "pe.compute(" in block and "pe.recompute_run(" in block
    res = subprocess.run([sys.executable, "-c", block + "\nprint('OUT=' + str(out))"], cwd=tmp_path,
                         capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr[-3000:]
    out = Path(res.stdout.strip().splitlines()[-1].removeprefix("OUT="))
    try:
        assert sorted(p.name for p in out.glob("*.eos.h5")) == [
            "cbdisc_00000.eos.h5", "disc_00000.eos.h5", "star_00000.eos.h5"]
        assert tmp_path not in out.parents  # outside the checkout
    finally:
        shutil.rmtree(out, ignore_errors=True)
    # nothing left in the checkout that git would show as untracked (an eos/ folder was)
    new = sorted(str(p) for p in {p.relative_to(tmp_path) for p in tmp_path.rglob("*")} - before)
    shown = [p for p in new if subprocess.run(["git", "-C", str(ROOT), "check-ignore", "--no-index", "-q", p]).returncode]
    assert not shown, shown


def test_links_point_at_files_that_exist():
    links = re.findall(r"\]\(((?!https?:)[^)#]+)\)", README)
    assert links
    missing = [link for link in links if not (ROOT / link).exists()]
    assert not missing, missing


def test_speed_figures_come_from_benchmark_output():
    """Every ratio ('4.23x'), time ('10.763 s'), ns/particle and MB figure of the README appears in a
    docs/perf/*.md file (the benchmark scripts' output)."""
    perf = "\n".join(p.read_text() for p in sorted((ROOT / "docs" / "perf").glob("*.md")))
    figures = re.findall(r"(\d+\.\d+|\d+)(?:x\b|\s*ns\b|\s*MB\b|\s+s\b)", README)
    assert len(figures) >= 10, figures
    for fig in figures:  # as a whole number: 1.6 is not 1.63
        assert re.search(rf"(?<![\d.]){re.escape(fig)}(?![\d])", perf), \
            f"README quotes {fig} that no docs/perf/*.md holds"


def test_accuracy_figures_come_from_the_validation_page():
    """Every e-notation figure of the README's prose (outside code blocks) is on docs/validation.md,
    the page docs/make_validation.py generates from Phantom's numbers."""
    prose = re.sub(r"^```.*?^```", "", README, flags=re.S | re.M)
    figures = re.findall(r"\b\d+(?:\.\d+)?e-\d+\b", prose)
    assert figures, "the README quotes no accuracy figure"
    validation = (ROOT / "docs" / "validation.md").read_text()
    for fig in figures:
        assert re.search(rf"\| {re.escape(fig)} \|", validation), f"README's {fig} is not in docs/validation.md"
