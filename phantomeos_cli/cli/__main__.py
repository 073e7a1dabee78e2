"""``python -m phantomeos_cli.cli ARGS``: the same as the ``phantom-eos`` command."""
import sys

from .main import main

if __name__ == "__main__":
    sys.exit(main())
