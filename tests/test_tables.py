"""Where table files are looked for, in which order, and the error when they are missing."""
import pytest

from phantomeos_cli.eos import tables
from phantomeos_cli.errors import TableNotFoundError


def _make(d, name="t.dat"):
    d.mkdir(parents=True, exist_ok=True)
    (d / name).write_text("x")
    return d


def test_layouts_and_priority(tmp_path, monkeypatch):
    monkeypatch.delenv("PHANTOM_EOS_TABLES", raising=False)
    monkeypatch.delenv("PHANTOM_DIR", raising=False)
    checkout = tmp_path / "phantom"
    _make(checkout / "data" / "eos" / "mesa")
    assert tables.find_tables(10, ["t.dat"], "mesa", tables_dir=checkout) == checkout / "data/eos/mesa"
    assert tables.find_tables(10, ["t.dat"], "mesa", tables_dir=checkout / "data/eos") == checkout / "data/eos/mesa"
    flat = _make(tmp_path / "flat")
    assert tables.find_tables(10, ["t.dat"], "mesa", tables_dir=flat) == flat
    env = _make(tmp_path / "env")
    monkeypatch.setenv("PHANTOM_EOS_TABLES", str(env))
    assert tables.find_tables(10, ["t.dat"], "mesa", tables_dir=flat) == flat  # explicit beats env
    assert tables.find_tables(10, ["t.dat"], "mesa") == env
    monkeypatch.delenv("PHANTOM_EOS_TABLES")
    run = _make(tmp_path / "run")
    with tables.run_directories([run]):
        assert tables.find_tables(10, ["t.dat"], "mesa") == run
    monkeypatch.setenv("PHANTOM_DIR", str(checkout))
    assert tables.find_tables(10, ["t.dat"], "mesa") == checkout / "data/eos/mesa"


def test_missing_tables_error_names_files_folders_and_fix(tmp_path, monkeypatch):
    monkeypatch.delenv("PHANTOM_EOS_TABLES", raising=False)
    monkeypatch.delenv("PHANTOM_DIR", raising=False)
    with pytest.raises(TableNotFoundError) as e:
        tables.find_tables(15, ["helm_data.tab"], "helmholtz", tables_dir=tmp_path)
    msg = str(e.value)
    assert "helm_data.tab" in msg and str(tmp_path) in msg and "--tables" in msg and "\n" not in msg


def test_cache_loads_once(tmp_path):
    f = tmp_path / "t.dat"
    f.write_text("1")
    calls = []

    def loader(p):
        calls.append(p)
        return p.read_text()

    tables.clear_cache()
    assert tables.cached(f, loader) == "1" and tables.cached(f, loader) == "1"
    assert len(calls) == 1
