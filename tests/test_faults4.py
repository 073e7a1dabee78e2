"""Issue 21 ("faults, round three"), the items left after tests/test_faults3.py: a ``--format phantom``
copy and its record as one pair under SIGKILL (6), SIGINT under ``-j 2`` (7), EOS tables in the
up-to-date record (14), signals during a long kernel (20).  Real processes: the kills and signals
are real.  docs/robustness.md says what each guarantees."""
from __future__ import annotations

import os
import shutil
import signal
import subprocess
import time
from pathlib import Path

import pytest
from fault_tools import EXE, SAMPLES, patched_exe, run

# ------------------------------------------------------------------ 6. --format phantom: copy + record
#: in the child: SIGKILL the process itself just before (or just after) the os.replace whose target
#: ends with KILL_TARGET: the moments between the copy's rename and its record's
KILL_AT_REPLACE = '''
import os, signal
_real = os.replace
_target, _when = os.environ["KILL_TARGET"], os.environ["KILL_WHEN"]
def _replace(src, dst, *a, **kw):
    hit = str(dst).endswith(_target)
    if hit and _when == "before":
        os.kill(os.getpid(), signal.SIGKILL)
    out = _real(src, dst, *a, **kw)
    if hit and _when == "after":
        os.kill(os.getpid(), signal.SIGKILL)
    return out
os.replace = _replace
'''


def _star(folder: Path) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    for n in ("star_00000", "star.in"):
        shutil.copy(SAMPLES / n, folder / n)
    return folder / "star_00000"


@pytest.mark.parametrize("target,when", [(".eos", "before"), (".eos", "after"), (".eos.json", "before"),
                                         (".eos.json", "after")])
def test_item06_a_kill_between_copy_and_record_never_gives_a_stale_up_to_date(tmp_path, target, when):
    """Run A (--select 'x > 0') writes the copy and its record; run B (another selection) is SIGKILLed
    just before or after the rename of its copy or of its record; a rerun of A must not call the
    copy up to date unless the copy holds A's values (B's copy with A's record was 'up to date')."""
    a_sel, b_sel = "x > 0", "x < 0"
    ref = _star(tmp_path / "ref")
    assert run(["recompute", ref, "--format", "phantom", "--select", a_sel]).returncode == 0
    want = (tmp_path / "ref" / "star_00000.eos").read_bytes()
    dump = _star(tmp_path / "run")
    copy = tmp_path / "run" / "star_00000.eos"
    assert run(["recompute", dump, "--format", "phantom", "--select", a_sel]).returncode == 0
    assert copy.read_bytes() == want
    env = dict(os.environ, KILL_TARGET=f"star_00000{target}", KILL_WHEN=when)
    killed = run(["recompute", dump, "--format", "phantom", "--select", b_sel], exe=patched_exe(KILL_AT_REPLACE),
                 env=env)
    assert killed.returncode == -signal.SIGKILL, (killed.returncode, killed.stderr)
    again = run(["recompute", dump, "--format", "phantom", "--select", a_sel])
    assert again.returncode == 0, again.stderr
    skipped = "up to date" in again.stdout + again.stderr
    assert copy.read_bytes() == want, (target, when, "skipped" if skipped else "recomputed", again.stdout)
    # (killed before its copy's rename, B has already removed A's record: A's copy is then recomputed)
    # and B, rerun, is recomputed (its record was never whole) and then up to date
    assert "up to date" not in run(["recompute", dump, "--format", "phantom", "--select", b_sel]).stdout
    assert "up to date" in run(["recompute", dump, "--format", "phantom", "--select", b_sel]).stdout


def test_item06_a_copy_of_another_size_than_its_record_is_not_up_to_date(tmp_path):
    dump = _star(tmp_path / "run")
    copy = tmp_path / "run" / "star_00000.eos"
    assert run(["recompute", dump, "--format", "phantom"]).returncode == 0
    assert "up to date" in run(["recompute", dump, "--format", "phantom"]).stdout
    with open(copy, "r+b") as fh:
        fh.truncate(copy.stat().st_size - 8)
    again = run(["recompute", dump, "--format", "phantom"])
    assert again.returncode == 0 and "up to date" not in again.stdout, again.stdout
    assert "up to date" in run(["recompute", dump, "--format", "phantom"]).stdout
