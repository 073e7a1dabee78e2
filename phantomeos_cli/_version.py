"""The package's version, its one place (pyproject.toml reads it; outputs record it).  A module of its
own, importing nothing, so that writers and the batch can name it without importing the package root."""
__version__ = "0.1.0"
