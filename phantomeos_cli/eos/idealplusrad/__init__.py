"""ieos 12: ideal gas plus radiation.  The model is in :mod:`.model`; compiled kernels in :mod:`.kernels`."""
from . import model  # noqa: F401  (registers ieos 12)
