"""MkDocs hooks (mkdocs.yml ``hooks:``): the pages generated at build time, so they cannot drift.

* ``eos_reference.md`` and one page per EOS family (``eos/<family>.md``) are made from the registry
  (docs/make_eos_reference.py) and added to the nav under "Equations of state";
* ``<!-- benchmark: NAME -->`` in a page is replaced by ``docs/perf/NAME.md`` (the Markdown a
  benchmark script writes), or by a visible note saying which command makes it;
* Sphinx roles left in docstrings (``:func:`x```) are shown as code in the API reference.
"""
from __future__ import annotations

import importlib.util
import re
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
EOS_SECTION = "Equations of state"

_BENCH = re.compile(r"<!--\s*benchmark:\s*([\w.-]+)\s*(?:\|\s*(.*?))?\s*-->")
_ROLE = re.compile(r":(?:py:)?(?:func|class|meth|mod|data|attr|exc|obj):<code>~?([\w.]+?)</code>")


def _generator():
    if str(ROOT) not in sys.path:
        sys.path.insert(0, str(ROOT))
    spec = importlib.util.spec_from_file_location("make_eos_reference", DOCS / "make_eos_reference.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


_PAGES: dict = {}


def _pages() -> dict:
    if not _PAGES:
        gen = _generator()
        _PAGES["eos_reference.md"] = ("Every ieos", gen.reference_markdown())
        _PAGES.update(gen.family_pages())
    return _PAGES


def on_config(config, **kwargs):
    """Add the family pages to the nav section "Equations of state"."""
    for entry in config["nav"] or []:
        if isinstance(entry, dict) and EOS_SECTION in entry:
            section = entry[EOS_SECTION]
            listed = {next(iter(e.values())) if isinstance(e, dict) else e for e in section}
            for path, (title, _text) in _pages().items():
                if path not in listed:
                    section.append({f"ieos {title}": path})
    return config


def on_files(files, config, **kwargs):
    from mkdocs.structure.files import File

    for path, (_title, text) in _pages().items():
        old = files.get_file_from_path(path)
        if old is not None:
            files.remove(old)
        files.append(File.generated(config, path, content=text))
    return files


def on_page_markdown(markdown, page, config, files, **kwargs):
    def bench(m):
        name, command = m.group(1), (m.group(2) or f"python benchmarks/{m.group(1)}.py --markdown")
        f = DOCS / "perf" / f"{name}.md"
        if f.is_file():
            return f.read_text()
        return (f"!!! note \"Not generated yet\"\n    This section is the output of `{command}`, written to "
                f"`docs/perf/{name}.md`; it is not in this build.\n")

    return _BENCH.sub(bench, markdown)


def on_page_content(html, page, config, files, **kwargs):
    return _ROLE.sub(lambda m: f"<code>{m.group(1).rsplit('.', 1)[-1] if '~' in m.group(0) else m.group(1)}</code>",
                     html)
