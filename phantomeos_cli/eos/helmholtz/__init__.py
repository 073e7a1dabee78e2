"""ieos 15: Helmholtz free-energy tables.  The model is in :mod:`.model`; compiled kernels in :mod:`.kernels`."""
from . import model  # noqa: F401  (registers ieos 15)
