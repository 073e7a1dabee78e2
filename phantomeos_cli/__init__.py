"""phantom-eos: recompute P, T and cs from Phantom SPH dumps with the run's own EOS.

Python API::

    import phantomeos_cli as pe
    res = pe.compute(3, rho, xyz=xyz, params={"polyk": 2.5e-3, "qfacdisc": 0.25, "mu": 2.381},
                     units={"udist": 1.496e13, "umass": 1.9891e33, "utime": 5.0227e6})
    dump = pe.read_dump("disc_00100")
    out = pe.recompute(dump)             # EOSResult for the dump's gas particles
"""
from __future__ import annotations

__version__ = "0.1.0"

from .api import EOSResult, compute  # noqa: E402
from .errors import PhantomEOSError  # noqa: E402


def read_dump(path, **kwargs):
    """Read a Phantom dump (native or HDF5); see :func:`phantomeos_cli.reader.read_dump`."""
    from .io.read import read_dump as _read

    return _read(path, **kwargs)


def recompute(dump, *, lazy: bool = False, **kwargs):
    """Recompute the EOS for a dump (a path or a :class:`~phantomeos_cli.io.dump.Dump`); see
    :func:`phantomeos_cli.pipeline.recompute_dump`.  ``lazy=True``: a
    :class:`~phantomeos_cli.pipeline.LazyDumpResult` that computes each quantity on first access."""
    from .pipeline import LazyDumpResult, recompute_dump

    if lazy:
        return LazyDumpResult(dump, **kwargs)
    return recompute_dump(dump, **kwargs)


__all__ = ["compute", "read_dump", "recompute", "EOSResult", "PhantomEOSError", "__version__"]
