"""Constants of the Shen EOS (ieos 16) shared by :mod:`.model` and :mod:`.kernels`: eos_shen.f90's
unit conversions, cubic_readeos' bounds, the densities of the low-density extension, ideal_eos' own
constants, and the lookup status codes.
"""
from __future__ import annotations

import math

YP = 0.05  # eos.f90 case 16 passes yin = 0.05

MEVTOK = 1.1604 * 1.0e10
AMU = 1.660538921 * 1.0e-24
FMTOCM = 1.0e-13
MEVTOERG = 1.60217733 * 1.0e-6
FM3 = FMTOCM * FMTOCM * FMTOCM  # gfortran folds fmtocm**3 correctly rounded; this product is the same double
AMU_FM3 = AMU / FM3  # amu/(fmtocm**3): g/cm^3 per fm^-3
FM3_AMU = FM3 / AMU  # (fmtocm**3)/amu
MEV_FM3 = MEVTOERG / FM3  # Mevtoerg/(fmtocm**3)
# bounds of cubic_readeos
TUP, TLOW, YUP, YLOW, RUP, RLOW = 74.989, 0.0, 0.56, 0.0, 1.496, 0.00000001
# densities of the low-density extension (constant products, folded by the compiler)
R_EDGE1 = 1.000001 * 1.0e-8
R_EDGE2 = 1.000002 * 1.0e-8
R_IDEAL = 1.0001 * 1.0e-8
KB_SHEN = 1.38 * 1.0e-16  # ideal_eos's own kb and mh
MH_SHEN = 1.67 * 1.0e-24
C_LIGHT = 3.0e10
#: log10(1.000001e-8*(amu/fm^3)) through libm, as gfortran
LOG_EDGE1_CGS = math.log10(R_EDGE1 * AMU_FM3)

#: lookup status, worst first-failure wins per particle (the flags of :mod:`.model`)
OK, BAD_T, BAD_RHO, NO_CELL = 0, 1, 3, 4
