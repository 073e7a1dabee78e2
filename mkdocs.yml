# The documentation site: pip install -e '.[docs]' && mkdocs build --strict   (-> site/)
site_name: phantom-eos
site_description: Recompute P, T and cs of Phantom SPH dumps exactly as Phantom does
docs_dir: docs
site_dir: site
use_directory_urls: false
theme:
  name: mkdocs
  # the theme's code highlighting is loaded from a CDN when the site is viewed; the build needs no network
  highlightjs: true
  navigation_depth: 3

# scripts and the tested snippets live in docs/ but are not pages
exclude_docs: |
  *.py
  snippets/
  perf/

hooks:
  - docs/hooks.py

nav:
  - Home: index.md
  - Getting started: getting-started.md
  - The output file: output.md
  - Viewing in splash: splash.md
  - A whole run: batch.md
  - Checking a run: check.md
  - Plots: plots.md
  - Derived quantities: derived.md
  - Equations of state:
      - Every ieos: eos_reference.md
  - Validation: validation.md
  - Faults and hostile input: robustness.md
  - Performance:
      - Performance: performance.md
      - Side by side with Phantom: benchmarks.md
  - CLI reference: cli.md
  - Python API: api.md
  - Developing:
      - Layout and data flow: DEVELOPING.md
      - Adding an EOS: adding_an_eos.md

markdown_extensions:
  - toc:
      permalink: true
  - tables
  - admonition
  - attr_list
  - md_in_html
  - mkdocs-click
  - pymdownx.snippets:
      base_path: ["."]
      check_paths: true
  - pymdownx.superfences

plugins:
  - search
  - mkdocstrings:
      handlers:
        python:
          paths: ["."]
          options:
            docstring_style: numpy
            show_source: false
            show_root_heading: true
            show_root_full_path: true
            heading_level: 3
            members_order: source
            filters: ["!^_"]

validation:
  nav:
    omitted_files: warn
    not_found: warn
  links:
    not_found: warn
    anchors: warn
