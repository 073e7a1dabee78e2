"""issue 18 item 8: the package's front door has docstrings the API reference can use: numpydoc
Parameters and Returns sections naming every parameter, and references to modules that exist."""
import importlib
import inspect
import re

import pytest

import phantomeos_cli as pe
from phantomeos_cli import pipeline

FRONT_DOOR = [pe.compute, pe.recompute, pe.recompute_run, pe.read_dump, pe.add_columns, pipeline.recompute_dump]


def _section(doc: str, title: str) -> str:
    m = re.search(rf"^{title}\n-+\n(.*?)(?=^\w[\w ]*\n-+\n|\Z)", doc, re.M | re.S)
    return m.group(1) if m else ""


@pytest.mark.parametrize("func", FRONT_DOOR, ids=lambda f: f.__name__)
def test_public_functions_have_parameters_and_returns(func):
    doc = inspect.cleandoc(func.__doc__ or "")
    params, returns = _section(doc, "Parameters"), _section(doc, "Returns")
    assert params and returns, func.__name__
    named = set(re.findall(r"^(\*{0,2}\w+)(?:, (\w+))?(?: :|$)", params, re.M))
    named = {n for pair in named for n in pair if n}
    for p in inspect.signature(func).parameters.values():
        star = "**" if p.kind is p.VAR_KEYWORD else ("*" if p.kind is p.VAR_POSITIONAL else "")
        assert star + p.name in named, (func.__name__, p.name)


@pytest.mark.parametrize("func", FRONT_DOOR, ids=lambda f: f.__name__)
def test_the_docstrings_point_at_what_exists(func):
    for target in re.findall(r":(?:func|mod|class|meth):`~?([\w.]+)`", func.__doc__ or ""):
        if not target.startswith("phantomeos_cli."):
            continue
        parts = target.split(".")
        for i in range(len(parts), 0, -1):
            try:
                obj = importlib.import_module(".".join(parts[:i]))
            except ImportError:
                continue
            for attr in parts[i:]:
                obj = getattr(obj, attr)
            break
        else:
            pytest.fail(f"{func.__name__}: {target} does not exist")
