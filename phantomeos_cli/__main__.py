"""``python -m phantomeos_cli ARGS``: the same as the ``phantom-eos`` command."""
import sys

from .cli.main import main

if __name__ == "__main__":
    sys.exit(main())
