"""Type hints on every public function (issue 8): every public function of a module of the package,
and every public method of its public classes, annotates each parameter and its return."""
from __future__ import annotations

import importlib
import inspect
import pkgutil

import click
import pytest

import phantomeos_cli
from phantomeos_cli.eos.backend import compiled_kernels

# Modules not checked: none (every module of the package is; keep it so)
EXEMPT_MODULES: frozenset = frozenset()

SKIPPED_PARAMS = (inspect.Parameter.VAR_POSITIONAL, inspect.Parameter.VAR_KEYWORD)


def _module_names() -> list[str]:
    names = [phantomeos_cli.__name__]
    for info in pkgutil.walk_packages(phantomeos_cli.__path__, phantomeos_cli.__name__ + "."):
        names.append(info.name)
    return sorted(names)


def _is_kernel(obj: object) -> bool:
    """numba kernels (eos/backend.kernel) are exempt: numba infers their types.  Compiled, they are
    dispatchers, not functions; under NUMBA_DISABLE_JIT=1 they are the plain functions themselves,
    which backend keeps in its list of kernels."""
    return any(obj is k for k in compiled_kernels())


def _is_checked_function(obj: object) -> bool:
    """A plain function, or a decorated one (functools.wraps, functools.lru_cache) wrapping one; not a
    kernel (numba's dispatchers carry ``__wrapped__`` too) nor a click command (click passes the
    arguments of the commands of cli/)."""
    if _is_kernel(obj) or isinstance(obj, click.Command):
        return False
    return inspect.isfunction(inspect.unwrap(obj))


def _functions_of_class(cls: type, qual: str):
    for name, attr in vars(cls).items():
        if name.startswith("_"):
            continue
        if isinstance(attr, staticmethod):
            yield f"{qual}.{name}", attr.__func__, False
        elif isinstance(attr, classmethod):
            yield f"{qual}.{name}", attr.__func__, True
        elif isinstance(attr, property):
            for part, f in (("fget", attr.fget), ("fset", attr.fset), ("fdel", attr.fdel)):
                if inspect.isfunction(f):
                    yield f"{qual}.{name}.{part}", f, True
        elif _is_checked_function(attr):
            yield f"{qual}.{name}", attr, True
        elif inspect.isclass(attr) and attr.__qualname__ == f"{cls.__qualname__}.{name}":
            yield from _functions_of_class(attr, f"{qual}.{name}")


def _public_functions(modname: str):
    """(qualified name, function, is_method) of every public function and public method defined in
    ``modname`` (names imported from elsewhere are checked where they are defined); kernels and click
    commands are not listed."""
    mod = importlib.import_module(modname)
    for name, obj in vars(mod).items():
        if name.startswith("_") or getattr(obj, "__module__", None) != modname:
            continue
        if _is_checked_function(obj):
            yield f"{modname}.{name}", obj, False
        elif inspect.isclass(obj):
            yield from _functions_of_class(obj, f"{modname}.{name}")


def _missing(func, is_method: bool) -> list[str]:
    # a decorated function (contextlib.contextmanager, functools.wraps) is checked as written: the
    # wrapper's (*args, **kwargs) would hide unannotated parameters
    func = inspect.unwrap(func)
    params = list(inspect.signature(func).parameters.values())
    if is_method and params and params[0].name in ("self", "cls"):
        params = params[1:]
    out = [p.name for p in params if p.kind not in SKIPPED_PARAMS and p.annotation is inspect.Parameter.empty]
    if "return" not in func.__annotations__:
        out.append("return")
    return out


CHECKED = [m for m in _module_names() if m not in EXEMPT_MODULES]


def test_the_exempt_modules_exist():
    """A renamed or removed module must leave the exempt set too (or it exempts nothing)."""
    assert EXEMPT_MODULES <= set(_module_names())


def test_the_walk_finds_functions():
    """Guard against a walk that silently checks nothing."""
    found = [q for m in CHECKED for q, _, _ in _public_functions(m)]
    assert len(found) > 100
    assert "phantomeos_cli.planning.plan" in found  # plan() moved from pipeline.py (issue 18)
    assert "phantomeos_cli.io.dump.Dump.chunks" in found
    assert "phantomeos_cli.io.guarded_file.GuardedFile.seek" in found  # moved from io/write_h5.py (issue 18)
    assert "phantomeos_cli.io.atomic.atomic_output" in found  # decorated (contextlib)


@pytest.mark.parametrize("modname", CHECKED)
def test_public_functions_are_annotated(modname):
    missing = {}
    for qual, func, is_method in _public_functions(modname):
        m = _missing(func, is_method)
        if m:
            missing[qual] = m
    assert not missing, "public functions without annotations (parameter names, or 'return'): " + "; ".join(
        f"{q}: {', '.join(m)}" for q, m in missing.items())
