"""`phantom-eos list-eos`: each ieos's block says what the registry knows, tables included."""
import re

from click.testing import CliRunner

from phantomeos_cli.cli import cli
from phantomeos_cli.eos import all_models


def _blocks(text):
    """{ieos: its lines} of list-eos's output."""
    out, cur = {}, None
    for line in text.splitlines():
        m = re.match(r"^\s*(\d+)  ", line)
        if m:
            cur = int(m.group(1))
            out[cur] = []
        out[cur].append(line)
    return {k: "\n".join(v) for k, v in out.items()}


def test_every_ieos_that_reads_tables_says_so():
    res = CliRunner().invoke(cli, ["list-eos"])
    assert res.exit_code == 0, res.output
    blocks = _blocks(res.output)
    models = all_models()
    assert set(blocks) == set(models)
    readers = {i for i, m in models.items() if m.needs_tables}
    assert {10, 15, 16, 24} <= readers  # 16 and 24 declare tables as an optional input: list-eos left them out
    for ieos, text in blocks.items():
        assert ("tables:" in text) == (ieos in readers), text
        assert "--tables DIR" in text or ieos not in readers


def test_optional_inputs_listed_apart_from_needs():
    blocks = _blocks(CliRunner().invoke(cli, ["list-eos"]).output)
    for ieos, m in all_models().items():
        needs = re.search(r"needs ([^;(]+)", blocks[ieos]).group(1).strip()
        assert set(needs.split(", ")) == set(m.needs) - {"tables"}, (ieos, needs)
        opt = sorted(m.optional - m.needs - {"tables"})
        assert (f"(optional {', '.join(opt)})" in blocks[ieos]) == bool(opt), blocks[ieos]
