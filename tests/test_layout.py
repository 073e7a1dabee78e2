"""The package's layout (issue 8): no import cycle anywhere, no ieos lists outside the registry,
the runtime never imports the test oracles, and every EOS is one module or subpackage."""
import ast
import re
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "phantomeos_cli"


def _modules() -> dict:
    out = {}
    for f in PKG.rglob("*.py"):
        rel = f.relative_to(PKG.parent).with_suffix("")
        parts = rel.parts[:-1] if rel.name == "__init__" else rel.parts
        out[".".join(parts)] = f
    return out


def _imports(name: str, path: Path, modules: dict) -> set:
    """Every module of the package that ``name`` imports, at any depth of the file (static)."""
    is_pkg = path.name == "__init__.py"
    found = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        targets = []
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = name.split(".") if is_pkg else name.split(".")[:-1]
                base = base[: len(base) - (node.level - 1)]
                mod = ".".join(base + (node.module.split(".") if node.module else []))
            else:
                mod = node.module or ""
            targets = [mod] + [f"{mod}.{a.name}" for a in node.names]
        for t in targets:
            while t and t not in modules:
                t = t.rpartition(".")[0]
            if t and t != name and not name.startswith(t + "."):
                found.add(t)
    return found


def test_no_import_cycle():
    modules = _modules()
    graph = {m: _imports(m, f, modules) for m, f in modules.items()}
    # a package __init__ re-exporting its own submodules is not a cycle of files: drop __init__ nodes
    files = {m for m, f in modules.items() if f.name != "__init__.py"}
    reach: dict = {}

    def closure(m, seen):
        for n in graph[m]:
            if n not in seen:
                seen.add(n)
                if n in files:
                    closure(n, seen)
        return seen

    cycles = []
    for m in files:
        reach[m] = closure(m, set())
        if m in reach[m]:
            cycles.append(m)
    assert not cycles, f"modules in an import cycle: {sorted(cycles)}"


def test_the_runtime_never_imports_the_oracles():
    for f in PKG.rglob("*.py"):
        text = f.read_text()
        assert "oracles" not in re.findall(r"^\s*(?:from|import)\s+([\w.]+)", text, re.M), f


IEOS_LIST = re.compile(r"\{\s*3\s*,\s*6\s*,\s*7|\(\s*3\s*,\s*6\s*,\s*7|\bieos\s+in\s+[\[{(]"
                       r"|(?<!len\()\b(?:\w+\.)?ieos\)?\s*(?:==|!=)\s*\d")


@pytest.mark.parametrize("sub", ["analysis", "cli", "io"])
def test_no_ieos_lists_outside_the_registry(sub):
    """check, plots, CLI and readers read what they know of an EOS from its registry entry."""
    for f in (PKG / sub).rglob("*.py"):
        for i, line in enumerate(f.read_text().splitlines(), 1):
            code = line.split("#", 1)[0]
            assert not IEOS_LIST.search(code), f"{f.relative_to(PKG)}:{i}: {line.strip()}"


def test_every_ieos_lives_in_one_family_module():
    from phantomeos_cli.eos import all_models

    for ieos, m in all_models().items():
        mod = m.func.__module__
        assert mod.startswith("phantomeos_cli.eos."), (ieos, mod)
        top = mod.split(".")[2]
        assert (PKG / "eos" / f"{top}.py").is_file() or (PKG / "eos" / top / "__init__.py").is_file()
