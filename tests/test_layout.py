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


def _type_checking_nodes(tree: ast.AST) -> set:
    """ids of the nodes inside ``if TYPE_CHECKING:`` blocks (never executed: annotations only)."""
    out = set()
    for node in ast.walk(tree):
        t = getattr(node, "test", None)
        if isinstance(node, ast.If) and ((isinstance(t, ast.Name) and t.id == "TYPE_CHECKING")
                                         or (isinstance(t, ast.Attribute) and t.attr == "TYPE_CHECKING")):
            out.update(id(x) for stmt in node.body for x in ast.walk(stmt))
    return out


def _imports(name: str, path: Path, modules: dict) -> set:
    """Every module of the package that ``name`` imports when it runs: module-level and lazy
    (function-level) imports alike, package ``__init__`` files included (``from .. import x`` where
    ``x`` is a name defined in the parent's ``__init__`` is an edge to that ``__init__``).  Importing
    a parent package itself (``from .. import eos``) is no edge: Python has already loaded it.
    ``if TYPE_CHECKING:`` blocks never run and are not counted."""
    is_pkg = path.name == "__init__.py"
    tree = ast.parse(path.read_text(), str(path))
    skip = _type_checking_nodes(tree)
    found = set()
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        targets = []  # (module, whether a name of its namespace is used)
        if isinstance(node, ast.Import):
            targets = [(a.name, True) for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = name.split(".") if is_pkg else name.split(".")[:-1]
                base = base[: len(base) - (node.level - 1)]
                mod = ".".join(base + (node.module.split(".") if node.module else []))
            else:
                mod = node.module or ""
            targets = [(f"{mod}.{a.name}", False) if f"{mod}.{a.name}" in modules else (mod, True)
                       for a in node.names]
        for t, uses_namespace in targets:
            while t and t not in modules:
                t, uses_namespace = t.rpartition(".")[0], True
            if not t or t == name or (name.startswith(t + ".") and not uses_namespace):
                continue
            found.add(t)
            # importing pkg.sub.mod runs pkg.sub's __init__ first (unless it is a parent of this module)
            parts = t.split(".")
            found.update(p for p in (".".join(parts[:i]) for i in range(1, len(parts)))
                         if p in modules and not name.startswith(p + ".") and p != name)
    return found


def _graph() -> dict:
    modules = _modules()
    return {m: _imports(m, f, modules) for m, f in modules.items()}


def _cycles(graph: dict) -> list:
    """The strongly connected components of more than one module (Tarjan)."""
    index, low, stack, on, out = {}, {}, [], set(), []

    def strong(v):
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                strong(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            strong(v)
    return out


def test_no_import_cycle():
    """No cycle among the package's modules, through package ``__init__`` files and lazy imports too
    (the version once closed a cycle through the package root: ``__init__`` -> batch -> ``__init__``)."""
    cycles = _cycles(_graph())
    assert not cycles, f"modules in an import cycle: {cycles}"


def test_the_cycle_finder_sees_init_edges_and_lazy_imports(tmp_path):
    """The graph counts a function-level import, the ``__init__`` it runs, and a name imported from a
    parent ``__init__``; and finds the cycle they close."""
    pkg = tmp_path / "pkg"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("VERSION = 1\ndef run():\n    from .sub import leaf\n")
    (pkg / "sub" / "__init__.py").write_text("")
    (pkg / "sub" / "leaf.py").write_text("from .. import VERSION\nfrom .. import sub\n")
    modules = {"pkg": pkg / "__init__.py", "pkg.sub": pkg / "sub" / "__init__.py",
               "pkg.sub.leaf": pkg / "sub" / "leaf.py"}
    graph = {m: _imports(m, f, modules) for m, f in modules.items()}
    assert graph["pkg"] == {"pkg.sub", "pkg.sub.leaf"}  # the lazy import, and the __init__ it runs first
    assert graph["pkg.sub.leaf"] == {"pkg"}  # the name from pkg's __init__; not the parent package sub
    assert _cycles(graph) == [["pkg", "pkg.sub.leaf"]]


def test_params_sits_below_the_registry():
    """docs/DEVELOPING.md: eos -> {params, units, errors}; nothing of eos/ is imported by those."""
    graph = _graph()
    for low in ("phantomeos_cli.params", "phantomeos_cli.units", "phantomeos_cli.errors",
                "phantomeos_cli._version"):
        assert not {m for m in graph[low] if m.startswith("phantomeos_cli.eos")}, low
    assert graph["phantomeos_cli._version"] == set()


#: the longest a module of the package may be (issue 18: rooms of one purpose)
MAX_MODULE_LINES = 500
#: compiled kernels (numba, eos/backend.kernel): one solver's per-particle arithmetic, long by nature and
#: held to its oracle bit for bit; exempt from MAX_MODULE_LINES, by name
KERNEL_FILES = frozenset({
    "eos/gasradrec/kernels.py",
    "eos/helmholtz/kernels.py",
    "eos/idealplusrad/kernels.py",
    "eos/mesa/kernels.py",
    "eos/shen/kernels.py",
    "eos/stamatellos/kernels.py",
})


def _long_modules(pkg: Path, limit: int, exempt: frozenset) -> dict:
    """{path relative to ``pkg``: lines} of every ``.py`` file under ``pkg`` longer than ``limit``
    lines (counted as ``wc -l`` does), the ``exempt`` ones aside."""
    out = {}
    for f in sorted(pkg.rglob("*.py")):
        rel = f.relative_to(pkg).as_posix()
        lines = f.read_bytes().count(b"\n")
        if rel not in exempt and lines > limit:
            out[rel] = lines
    return out


def test_no_module_outside_the_kernels_is_over_500_lines():
    """issue 18 item 4: split a module that grows past MAX_MODULE_LINES by purpose (docs/DEVELOPING.md
    lists the rooms); only the compiled kernel files named in KERNEL_FILES may be longer."""
    assert {f for f in KERNEL_FILES if not (PKG / f).is_file()} == set()  # a renamed kernel leaves the list
    long = _long_modules(PKG, MAX_MODULE_LINES, KERNEL_FILES)
    assert not long, f"modules over {MAX_MODULE_LINES} lines (split them by purpose): {long}"


def test_the_line_count_sees_a_long_module_and_its_exemption(tmp_path):
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "long.py").write_text("x = 1\n" * 501)
    (tmp_path / "sub" / "kernels.py").write_text("x = 1\n" * 900)
    (tmp_path / "short.py").write_text("x = 1\n" * 500)
    assert _long_modules(tmp_path, 500, frozenset({"sub/kernels.py"})) == {"sub/long.py": 501}
    assert _long_modules(tmp_path, 500, frozenset()) == {"sub/kernels.py": 900, "sub/long.py": 501}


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


def test_a_family_law_and_its_extra_outputs_are_registry_fields():
    """issue 18 item 2: the cs(R) law and the extra outputs' dimensions reach check, plots and writers
    through the registry entry only (no attributes on model functions, no table in the writer)."""
    from phantomeos_cli.eos import all_models, get_model
    from phantomeos_cli.eos.registry import register, supported, unsupported_ieos
    from phantomeos_cli.errors import UnsupportedEOSError

    for m in all_models().values():
        assert not hasattr(m.func, "prescribed_cs2") and not hasattr(m.func, "law_text"), m.ieos
        assert (m.cs2_law is None) == (m.law_text == ""), m.ieos
    assert {i for i, m in all_models().items() if m.cs2_law is not None} == {3, 6, 7, 13, 14}
    assert get_model(24).extra_dimensions == {"kappa_bar": "opacity", "kappa_part": "opacity"}
    bad = unsupported_ieos()
    assert bad not in supported()
    with pytest.raises(UnsupportedEOSError, match="not a supported"):
        get_model(bad)
    with pytest.raises(ValueError, match="dimension 'furlongs'"):
        register(bad, "toy", extra_outputs={"k": "furlongs"})
    with pytest.raises(ValueError, match="cs2_law"):
        register(bad, "toy", cs2_law=lambda xyz, sinks, p: xyz[:, 0])
    assert bad not in supported()
