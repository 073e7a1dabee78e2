"""Twin dumps (issue 22): a native dump and its phantom2hdf5 ``.h5`` twin are one dump for every
command (one rule, :mod:`phantomeos_cli.io.discover`), and no output made from one replaces the
output made from the other."""
import json
import shutil
from pathlib import Path

import pytest
from click.testing import CliRunner

from phantomeos_cli.cli.main import cli
from phantomeos_cli.errors import OutputError
from phantomeos_cli.io.discover import expand_paths, find_dumps
from phantomeos_cli.pipeline import recompute_to_file

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared" / "dumps" / "disc_ieos3"
needs_shared = pytest.mark.skipif(not (SHARED / "disc_00002.h5").is_file(),
                                  reason="needs ../shared (real dumps with phantom2hdf5 twins)")


def _names(paths) -> list:
    return [Path(p).name for p in paths]


def test_one_rule_for_folders_and_named_files(tmp_path):
    for n in ("disc_00000", "disc_00000.h5", "disc_00002", "disc_00002.h5", "disc_00004.h5", "disc.in",
              "disc_00000.eos.h5", "disc_00000.cols", "disc_00000.eos"):
        (tmp_path / n).write_bytes(b"x")
    assert _names(find_dumps(tmp_path).dumps) == ["disc_00000", "disc_00002", "disc_00004.h5"]
    f = expand_paths([tmp_path])
    assert _names(f.dumps) == ["disc_00000", "disc_00002", "disc_00004.h5"]
    assert sorted(f.twins_skipped) == ["disc_00000.h5", "disc_00002.h5"] and "2 .h5 twin(s)" in f.twin_warning()
    # named on the command line: the same rule (the twin of a named native dump is left out)
    f = expand_paths([tmp_path / "disc_00002", tmp_path / "disc_00002.h5", tmp_path / "disc_00004.h5"])
    assert _names(f.dumps) == ["disc_00002", "disc_00004.h5"] and f.twins_skipped == ["disc_00002.h5"]
    # a folder and one of its dumps: each dump once
    f = expand_paths([tmp_path, tmp_path / "disc_00002"])
    assert _names(f.dumps) == ["disc_00000", "disc_00002", "disc_00004.h5"]
    # a twin alone is a dump
    assert _names(expand_paths([tmp_path / "disc_00000.h5"]).dumps) == ["disc_00000.h5"]


@pytest.fixture
def run(tmp_path):
    for n in ("disc.in", "disc_00000", "disc_00000.h5", "disc_00002", "disc_00002.h5"):
        shutil.copy(SHARED / n, tmp_path / n)
    return tmp_path


@needs_shared
def test_a_twins_output_does_not_replace_the_native_dumps(run):
    s = recompute_to_file(run / "disc_00002")
    before = s.out.read_bytes()
    with pytest.raises(OutputError, match=r"holds the results of disc_00002, not of disc_00002\.h5.*-o"):
        recompute_to_file(run / "disc_00002.h5")
    assert s.out.read_bytes() == before
    assert not list(run.glob(".*.tmp"))
    # the CLI: one line, non-zero exit, --force does not override it; -o elsewhere works
    r = CliRunner().invoke(cli, ["recompute", str(run / "disc_00002.h5"), "--force"])
    assert r.exit_code != 0 and "holds the results of disc_00002" in r.output
    r = CliRunner().invoke(cli, ["recompute", str(run / "disc_00002.h5"), "-o", str(run / "twin.eos.h5")])
    assert r.exit_code == 0, r.output
    assert s.out.read_bytes() == before
    # the same dump again replaces its own output (a rerun)
    recompute_to_file(run / "disc_00002")


@needs_shared
def test_recompute_check_and_history_count_each_dump_once(run):
    r = CliRunner().invoke(cli, ["recompute", str(run), "--no-history"])
    assert r.exit_code == 0, r.output
    assert "2 dump(s)" in r.output and "twin(s) of native dumps left out" in r.output
    r = CliRunner().invoke(cli, ["check", str(run), "--json"])
    assert sorted(d["name"] for d in json.loads(r.stdout)["dumps"]) == ["disc_00000", "disc_00002"]
    assert "twin(s) of native dumps left out" in r.stderr
    png = run / "h.png"
    r = CliRunner().invoke(cli, ["plot", str(run), "--kind", "history", "-o", str(png)])
    assert r.exit_code == 0, r.output
    assert "of 2 dump(s)" in r.output and "twin(s) of native dumps left out" in r.output
