"""SWIFT's layout of an output file, beside our own (swiftsimio loads the file as it is; docs/output.md):
SWIFT's unit attributes on each dataset, and groups ``Header``, ``Units`` and ``PartType0``, the last
holding hard links to the root datasets under SWIFT's names (the same data, no extra space)."""
from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from ..units import Units

#: SWIFT's unit convention (read by swiftsimio; docs/output.md): exponents of (U_M, U_L, U_t, U_T) per dimension
SWIFT_EXPONENTS = {"density": (1, -3, 0, 0), "pressure": (1, -1, -2, 0), "velocity": (0, 1, -1, 0),
                   "temperature": (0, 0, 0, 1), "dimensionless": (0, 0, 0, 0), "opacity": (-1, 2, 0, 0),
                   "energy_per_mass": (0, 2, -2, 0), "specific_entropy": (0, 2, -2, -1)}
#: our dataset -> its name in the SWIFT-style PartType0 group (hard links: the same data, no extra space)
SWIFT_NAMES = {"density": "Densities", "pressure": "Pressures", "sound_speed": "SoundSpeeds",
               "temperature": "Temperatures", "gamma": "AdiabaticIndices", "mu": "MeanMolecularWeights",
               "index": "DumpIndices", "iorig": "ParticleIDs", "iterations": "SolverIterations"}
SWIFT_CGS_ATTR = "Conversion factor to CGS (not including cosmological corrections)"
SWIFT_PHYS_ATTR = "Conversion factor to physical CGS (including cosmological corrections)"
#: unique id of each row when the dump has no iorig (SWIFT readers expect ParticleIDs)
ID_FALLBACK = "index"


def swift_attrs(dimension: str, factor: float, description: str) -> dict:
    """SWIFT's attributes of a dataset of ``dimension`` whose values times ``factor`` are cgs; {} for a
    dimension the convention cannot express here."""
    exps = SWIFT_EXPONENTS.get(dimension)
    if exps is None:
        return {}
    m, length, t, temp = (np.array([float(e)]) for e in exps)
    return {SWIFT_CGS_ATTR: np.array([float(factor)]), SWIFT_PHYS_ATTR: np.array([float(factor)]),
            "U_M exponent": m, "U_L exponent": length, "U_t exponent": t, "U_T exponent": temp,
            "U_I exponent": np.array([0.0]), "a-scale exponent": np.array([0.0]), "h-scale exponent": np.array([0.0]),
            "Description": description}


def write_swift_groups(f: Any, attrs: Mapping, *, rows: int, system: str, units: Units, linked: Mapping,
                       datasets: Mapping) -> None:
    """SWIFT's ``Header``, ``Units`` and ``PartType0`` groups in the open h5py file ``f``: ``linked`` maps
    our dataset names to the datasets linked into PartType0; ``datasets`` are all of the file's (for the
    ParticleIDs fallback)."""
    code = system == "code"
    t_file = float(attrs.get("time", np.nan)) * (1.0 if code else units.utime)
    h = f.create_group("Header")
    counts = np.array([rows, 0, 0, 0, 0, 0, 0], dtype=np.uint64)
    for k, v in {"NumPart_Total": counts, "NumPart_ThisFile": counts,
                 "NumPart_Total_HighWord": np.zeros(7, dtype=np.uint64), "NumFilesPerSnapshot": np.array([1]),
                 "Dimension": np.array([3]), "BoxSize": np.zeros(3), "Scale-factor": np.array([1.0]),
                 "Redshift": np.array([0.0]), "Time": np.array([t_file])}.items():
        h.attrs[k] = v
    u = f.create_group("Units")
    for k, v in {"Unit mass in cgs (U_M)": units.umass if code else 1.0,
                 "Unit length in cgs (U_L)": units.udist if code else 1.0,
                 "Unit time in cgs (U_t)": units.utime if code else 1.0,
                 "Unit current in cgs (U_I)": 1.0, "Unit temperature in cgs (U_T)": 1.0}.items():
        u.attrs[k] = np.array([float(v)])
    g = f.create_group("PartType0")
    for name, ds in linked.items():
        g[SWIFT_NAMES.get(name, "".join(w.capitalize() for w in name.split("_")))] = ds
    if "ParticleIDs" not in g and ID_FALLBACK in datasets:
        g["ParticleIDs"] = datasets[ID_FALLBACK]
