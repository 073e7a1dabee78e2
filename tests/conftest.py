"""Test options: ``--fuzz-cases N`` (or $PHANTOM_EOS_FUZZ_CASES) sets how many mutated dumps
tests/test_fuzz.py tries (default 200, a few seconds per hundred); ``--fuzz-seed S`` (or
$PHANTOM_EOS_FUZZ_SEED) its seed.  The fuzz outcome counts are printed at the end of the run."""
from __future__ import annotations

import os


def pytest_addoption(parser):
    g = parser.getgroup("phantom-eos fuzz")
    g.addoption("--fuzz-cases", type=int, default=None,
                help="mutated dumps the fuzz test tries (default $PHANTOM_EOS_FUZZ_CASES or 200)")
    g.addoption("--fuzz-seed", type=int, default=None,
                help="seed of the fuzz test (default $PHANTOM_EOS_FUZZ_SEED or 11)")


def fuzz_settings(config) -> tuple[int, int]:
    cases = config.getoption("--fuzz-cases")
    if cases is None:
        cases = int(os.environ.get("PHANTOM_EOS_FUZZ_CASES", "200"))
    seed = config.getoption("--fuzz-seed")
    if seed is None:
        seed = int(os.environ.get("PHANTOM_EOS_FUZZ_SEED", "11"))
    return cases, seed


def pytest_terminal_summary(terminalreporter, exitstatus, config):
    import sys

    mod = sys.modules.get("test_fuzz")
    outcomes = getattr(mod, "OUTCOMES", None)
    if outcomes:
        terminalreporter.section("phantom-eos fuzz outcomes")
        for line in mod.summary_lines():
            terminalreporter.write_line(line)
