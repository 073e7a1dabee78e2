"""ieos 20: gas + radiation + recombination (HORMONE).  The model is in :mod:`.model`; compiled kernels in :mod:`.kernels`."""
from . import model  # noqa: F401  (registers ieos 20)
