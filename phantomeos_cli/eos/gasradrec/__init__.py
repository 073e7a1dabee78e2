"""ieos 20: gas + radiation + recombination (HORMONE).  The model is in :mod:`.model`; its compiled
kernels, the only run-time path, in :mod:`.kernels` (the fit's constants in :mod:`.ionization`); the
numpy oracle the tests check them against in ``tests/oracles/gasradrec.py``."""
from . import model  # noqa: F401  (registers ieos 20)
