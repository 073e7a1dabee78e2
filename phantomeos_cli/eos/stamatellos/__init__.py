"""ieos 24: Stamatellos/Lombardi tables.  The model is in :mod:`.model`; compiled kernels in :mod:`.kernels`."""
from . import model  # noqa: F401  (registers ieos 24)
