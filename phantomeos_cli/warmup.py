"""Imported by the batch's fork server before it forks workers: numba's one-off set-up (about 0.4 s
per process the first time any compiled kernel is called) and the loading of the kernels every dump
needs happen once there, and every worker starts with them done.  Nothing here has side effects
beyond numba's caches."""
import numpy as np

from .analysis.stats import RunningStats
from .api import compute

RunningStats().update(np.ones(4))
compute(2, np.ones(4), u=np.ones(4), params={"gamma": 5.0 / 3.0})
