"""The ``phantom-eos`` program: the console script's module (``phantomeos_cli.__main__:main``), and
``python -m phantomeos_cli ARGS``.  Before the command line (and numpy) is imported, the process is set up as
phantom-eos's own (:mod:`phantomeos_cli.own_process`): one BLAS thread (:mod:`phantomeos_cli.blas` says why); then
:func:`phantomeos_cli.cli.main.main` runs."""
import sys

from .blas import single_threaded_blas
from .own_process import claim

claim()  # the process is the program's (own_process.py): numba is imported with two of its modules lazy
single_threaded_blas()

from .cli.main import main  # noqa: E402 - after the BLAS setting, which must precede numpy's import

__all__ = ["main"]

if __name__ == "__main__":
    sys.exit(main())
