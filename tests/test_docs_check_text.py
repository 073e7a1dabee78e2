"""What getting-started says check prints is what check prints (issue 24 item 6: it said 'OK / WARN')."""
import re
import shutil
from pathlib import Path

from click.testing import CliRunner

from phantomeos_cli.analysis import check
from phantomeos_cli.cli import cli

ROOT = Path(__file__).resolve().parents[1]


def test_getting_started_describes_checks_output(tmp_path):
    page = (ROOT / "docs" / "getting-started.md").read_text()
    section = page[page.index("## 5. Check"):page.index("## 6.")]
    snippet = (ROOT / "docs" / "snippets" / "check.sh").read_text()
    words = {s.upper() for s in (check.PASS, check.WARN, check.FAIL, check.ERROR)}
    said = set(re.findall(r"`([A-Z]{2,})`", section))
    assert said == words, said
    assert "OK" not in re.findall(r"\b[A-Z]{2,}\b", section + snippet)
    for mark in re.findall(r"`(\[[^\]]+\])`", section) or ["missing"]:
        assert mark.strip("[]").strip() in {check.PASS, check.WARN, check.FAIL, check.NA}, mark
    for name in ("disc_00000", "disc.in", "star_00000", "star.in"):
        shutil.copy(ROOT / "sample_dumps" / name, tmp_path / name)
    res = CliRunner().invoke(cli, ["check", str(tmp_path / "disc_00000"), str(tmp_path / "star_00000")])
    assert res.exit_code == 0, res.output
    lines = res.output.splitlines()
    assert lines[0].startswith("disc_00000: PASS  ieos 3") and lines[1].startswith("star_00000: PASS  ieos 2")
    assert "  [pass] finite" in res.output and "  status: PASS" in res.output
    brief = CliRunner().invoke(cli, ["check", "--brief", str(tmp_path / "disc_00000")])
    assert brief.output.splitlines() == [lines[0]]
