"""ieos 12: ideal gas plus radiation.  The model is in :mod:`.model`; its compiled kernels, the only
run-time path, in :mod:`.kernels`; the numpy oracle the tests check them against in
``tests/oracles/idealplusrad.py``."""
from . import model  # noqa: F401  (registers ieos 12)
