"""The command line (``phantom-eos``): thin wrappers that parse, call the library and report."""
from .main import cli, main

__all__ = ["cli", "main"]
