"""Unit-aware results: unyt arrays, as yt and swiftsimio use (optional: ``pip install 'phantom-eos[units]'``).

``system='cgs'`` (default): each array is the code-unit value times the factor to cgs that the HDF5
output writes as ``unit_cgs`` (:func:`phantomeos_cli.units.dataset_units`), so the numbers are
bit for bit those of ``phantom-eos recompute --units cgs``, with their units attached (g/cm**3,
dyn/cm**2, cm/s, K, dimensionless).  ``system='code'``: the arrays as computed, in a unit registry
that defines the dump's ``code_length``, ``code_mass`` and ``code_time`` (udist cm, umass g, utime s),
as yt names code units; ``.to('dyn/cm**2')`` then converts with unyt's own arithmetic (within an
ulp or two of the cgs factors).  Temperature is K in both.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from .errors import MissingInputError, ParameterError
from .io.write_h5 import extra_dimensions
from .quantities import dimensions
from .units import Units, dataset_units

if TYPE_CHECKING:
    import unyt

    # EOSResult lives in phantomeos_cli.api, which imports this module: named in full from the package
    # root, so that not even this type-checking-only import closes a cycle (tests/test_layout.py)
    import phantomeos_cli

#: unyt unit expression of each dimension, in cgs and in code units
CGS_UNYT = {"density": "g/cm**3", "pressure": "dyn/cm**2", "velocity": "cm/s", "specific_energy": "erg/g",
            "length": "cm", "mass": "g", "time": "s", "temperature": "K", "dimensionless": "dimensionless",
            "opacity": "cm**2/g", "specific_entropy": "erg/(g*K)"}
CODE_UNYT = {"density": "code_mass/code_length**3", "pressure": "code_mass/(code_length*code_time**2)",
             "velocity": "code_length/code_time", "specific_energy": "code_length**2/code_time**2",
             "length": "code_length", "mass": "code_mass", "time": "code_time", "temperature": "K",
             "dimensionless": "dimensionless", "opacity": "cm**2/g",
             "specific_entropy": "code_length**2/(code_time**2*K)"}


def _unyt():
    try:
        import unyt
    except ImportError:
        raise MissingInputError("unit-aware results need unyt: pip install 'phantom-eos[units]' "
                                "(or pip install unyt)") from None
    return unyt


def code_registry(units: Units) -> unyt.UnitRegistry:
    """A unyt UnitRegistry with code_length, code_mass, code_time of the dump (cm, g, s)."""
    unyt = _unyt()
    from unyt import dimensions

    reg = unyt.UnitRegistry()
    # a unit's base value is in unyt's base units (m, kg, s), not cgs
    for name, value, unit, dim in (("code_length", units.udist, "cm", dimensions.length),
                                   ("code_mass", units.umass, "g", dimensions.mass),
                                   ("code_time", units.utime, "s", dimensions.time)):
        base = float(unyt.unyt_quantity(float(value), unit).in_base("mks").v)
        reg.add(name, base, dim, tex_repr=r"\rm{" + name.replace("_", r"\ ") + "}")
    return reg


def array(values: ArrayLike, dimension: str, units: Units, system: str = "cgs",
          registry: unyt.UnitRegistry | None = None) -> unyt.unyt_array:
    """One unyt array of ``values`` (code units; T in K) of ``dimension`` in ``system``."""
    unyt = _unyt()
    values = np.asarray(values, dtype=np.float64)
    if system == "cgs":
        _, factor = dataset_units(dimension, units, "code")  # the output's unit_cgs
        return unyt.unyt_array(values * factor, CGS_UNYT[dimension])
    if system == "code":
        reg = registry if registry is not None else code_registry(units)
        return unyt.unyt_array(values, CODE_UNYT[dimension], registry=reg)
    raise ParameterError(f"system={system!r}: choose 'cgs' or 'code'")


def with_units(result: phantomeos_cli.api.EOSResult, density: ArrayLike | None = None, units: Units | None = None, *,
               system: str = "cgs") -> dict:
    """{name: unyt array} of an :class:`~phantomeos_cli.api.EOSResult`: ``density`` (the gas density
    the EOS used; default ``result.density``), every output, and extra outputs of known dimension
    (others dimensionless), in ``system`` ('cgs' or 'code'); ``units`` default ``result.units``."""
    units = units if units is not None else result.units
    density = density if density is not None else getattr(result, "density", None)
    reg = code_registry(units) if system == "code" else None
    out = {}
    n = None
    if density is not None:
        out["density"] = array(density, "density", units, system, reg)
        n = np.shape(density)[0]
    for q, arr in result.items():
        out[q] = array(arr, dimensions()[q], units, system, reg)
        n = np.shape(arr)[0] if n is None else n
    extra_dims = extra_dimensions(result)
    for name, arr in (getattr(result, "extra", None) or {}).items():
        arr = np.asarray(arr)
        if arr.ndim == 1 and (n is None or arr.shape[0] == n):
            out[name] = array(arr, extra_dims.get(name, "dimensionless"), units, system, reg)
    return out
