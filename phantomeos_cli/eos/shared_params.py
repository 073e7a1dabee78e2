"""The parameters many EOS families share (Phantom's names; defaults from eos.f90 module variables), in a
module that imports neither numba nor any family: ``--set mu=...`` is checked against these names without
loading every family (cli/options.set_overrides).  ``eos.common`` re-exports them for the families."""
from __future__ import annotations

from ..params import ParamSpec, note_shared_parameters


def _polyk_from_rk2(rk2: float) -> float:
    """Phantom's read_headeropts_eos: polyk = 2./3.*RK2 (2/3 folded first, as gfortran does)."""
    return (2.0 / 3.0) * float(rk2)


MU = ParamSpec("mu", 2.381, "mean molecular weight (Phantom's gmw); only in the .in file", infile_key="mu",
               minimum=0.0, minimum_exclusive=True, aliases=("gmw",))
GAMMA = ParamSpec("gamma", None, "adiabatic index (header 'gamma')", header_key="gamma")
POLYK = ParamSpec("polyk", None, "sound speed squared / polytropic constant K, code units (header RK2 = 1.5 polyk)",
                  header_key="RK2", header_transform=_polyk_from_rk2)
POLYK2 = ParamSpec("polyk2", 0.0, "second polytropic constant (header 'polyk2')", header_key="polyk2")
QFACDISC = ParamSpec("qfacdisc", 0.75, "power-law index q of cs ~ r^-q (header 'qfacdisc')",
                     header_key="qfacdisc")
QFACDISC2 = ParamSpec("qfacdisc2", 0.75, "power-law index of the second temperature profile (header)",
                      header_key="qfacdisc2")
CS_MIN = ParamSpec("cs_min", 0.0, "sound-speed floor, code units: P/rho >= cs_min^2 (header 'cs_min')",
                   header_key="cs_min")
ISINK = ParamSpec("isink", 0, "sink the temperature profile is centred on (1-based; 0 means 1)",
                  header_key="isink", kind=int)
X_H = ParamSpec("X", 0.74, "hydrogen mass fraction (Phantom's X_in)", infile_key="X", minimum=0.0, maximum=1.0,
                aliases=("X_in",))
Z_METAL = ParamSpec("Z", 0.02, "metallicity (Phantom's Z_in)", infile_key="Z", minimum=0.0, maximum=1.0,
                    aliases=("Z_in",))


#: every spec above
SHARED = (MU, GAMMA, POLYK, POLYK2, QFACDISC, QFACDISC2, CS_MIN, ISINK, X_H, Z_METAL)
note_shared_parameters(SHARED)
