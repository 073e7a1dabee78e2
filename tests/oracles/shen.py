"""Oracle for ieos 16 (Shen NL3): the numpy re-statement of eos_shen_NL3 and cubic_readeos.

Moved out of the run-time package (phantomeos_cli/eos/shen), whose only path is the numba kernel
``shen/kernels.py``.  The same branches, expressions and operation order, vectorised over particles:
the cell search (searchsorted here, a guess-and-step in the kernel), Catmull-Rom/linear
interpolation of the fixed Y_p slices (:func:`lookup`, :func:`cint`, :func:`lin`), the low-density
extensions, the classical/relativistic sound speeds and the first-failure-wins lookup code.
log10 and 10**x go through the C library (Python's math, as gfortran calls libm), one value at a
time, so tests/test_shen.py can hold the kernel equal to this bit for bit.
"""
from __future__ import annotations

import math

import numpy as np

from phantomeos_cli.eos.shen.constants import (
    AMU,
    AMU_FM3,
    BAD_RHO,
    BAD_T,
    C_LIGHT,
    FM3,
    FM3_AMU,
    KB_SHEN,
    LOG_EDGE1_CGS,
    MEV_FM3,
    MEVTOERG,
    MEVTOK,
    MH_SHEN,
    NO_CELL,
    OK,
    R_EDGE1,
    R_EDGE2,
    R_IDEAL,
    RLOW,
    RUP,
    TLOW,
    TUP,
)
from phantomeos_cli.eos.shen.model import ShenTable


def _log10_scalar(x: float) -> float:
    try:
        return math.log10(x)
    except ValueError:  # 0 -> -inf, negative -> nan, as libm
        return -math.inf if x == 0.0 else math.nan


def _pow10_scalar(x: float) -> float:
    try:
        return 10.0 ** x
    except OverflowError:
        return math.inf


_LOG10 = np.frompyfunc(_log10_scalar, 1, 1)
_POW10 = np.frompyfunc(_pow10_scalar, 1, 1)


def log10(x):
    """libm log10 (gfortran's log10) for arrays."""
    x = np.asarray(x, dtype=float)
    with np.errstate(all="ignore"):  # libm raises the FP flags the results already show
        return _LOG10(x).astype(float) if x.size else np.empty(x.shape)


def pow10(x):
    """libm pow(10, x) (gfortran's 10**x with a real exponent) for arrays."""
    x = np.asarray(x, dtype=float)
    with np.errstate(all="ignore"):
        return _POW10(x).astype(float) if x.size else np.empty(x.shape)


# ------------------------------------------------------------------------------------------------
# interpolation (cubic_interpolator, Cint, linear_interpolator_one_d)
# ------------------------------------------------------------------------------------------------
def cint(v0, v1, v2, v3, u):
    """Phantom's Cint (Catmull-Rom), its operation order kept."""
    a = ((-v0 + 3.0 * v1) - 3.0 * v2) + v3
    b = ((2.0 * v0 - 5.0 * v1) + 4.0 * v2) - v3
    return (0.5 * ((a * u + b) * u + (-v0 + v2))) * u + v1


def lin(v0, v1, u):
    """Phantom's linear_interpolator_one_d."""
    return (1.0 - u) * v0 + u * v1


def _interp(tab: ShenTable, V: np.ndarray, i0, k0, grho, gtem, gye, force_general=False):
    """cubic_interpolator for cells (i0, k0) (0-based) at the fixed Y_p cell of the table."""
    nt, nr = tab.nt, tab.nr
    flat = V.reshape(-1)
    rbnd = (k0 == 0) | (k0 == nr - 2)
    tbnd = (i0 == 0) | (i0 == nt - 2)
    kk = [np.clip(k0 + d, 0, nr - 1) for d in (-1, 0, 1, 2)]
    ii = [np.clip(i0 + d, 0, nt - 1) for d in (-1, 0, 1, 2)]
    if tab.collapsed and not force_general:
        slots = [1]
    else:
        slots = [1, 2] if tab.ybnd else [0, 1, 2, 3]
    tvals = {}
    for s in slots:
        r = []
        for i in ii:
            base = (s * nt + i) * nr
            v = [flat[base + k] for k in kk]
            r.append(np.where(rbnd, lin(v[1], v[2], grho), cint(v[0], v[1], v[2], v[3], grho)))
        tvals[s] = np.where(tbnd, lin(r[1], r[2], gtem), cint(r[0], r[1], r[2], r[3], gtem))
    if len(slots) == 1:
        return tvals[1]
    if tab.ybnd:
        return lin(tvals[1], tvals[2], gye)
    return cint(tvals[0], tvals[1], tvals[2], tvals[3], gye)


def lookup(tab: ShenTable, tin, rin, fields=("p",), force_general=False):
    """cubic_readeos at (T [MeV], Y_p = 0.05, n_B [fm^-3]) for arrays.

    Returns ({field: array}, code) with code OK, BAD_T, BAD_RHO or NO_CELL per point (values NaN
    where code != OK).  ``fields`` from p, f, s, e (e = F + T S)."""
    tin = np.asarray(tin, dtype=float)
    rin = np.broadcast_to(np.asarray(rin, dtype=float), tin.shape)
    code = np.full(tin.shape, OK, dtype=np.int8)
    bad_t = (tin >= TUP) | (tin < TLOW)
    code[bad_t] = BAD_T
    # Y_p = 0.05 always passes Phantom's proton-fraction check
    bad_r = ~bad_t & ((rin >= RUP) | (rin < RLOW))
    code[bad_r] = BAD_RHO
    i0 = np.searchsorted(tab.t_axis, tin, side="right") - 1
    k0 = np.searchsorted(tab.d_axis, rin, side="right") - 1
    no_cell = (i0 < 0) | (i0 > tab.nt - 2) | (k0 < 0) | (k0 > tab.nr - 2) | (tab.j0 < 0)
    code[(code == OK) & no_cell] = NO_CELL
    good = code == OK
    out = {f: np.full(tin.shape, np.nan) for f in fields}
    if not np.any(good):
        return out, code
    t, r = tin[good], rin[good]
    i0, k0 = i0[good], k0[good]
    nr, nt = tab.nr, tab.nt
    c0 = (1 * nt + i0) * nr + k0  # cell (kff, iff, jff)
    D2 = tab.D2.reshape(-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        grho = (log10(r) - D2[c0]) / (D2[c0 + 1] - D2[c0])
        Tf, T2 = tab.T.reshape(-1), tab.T2.reshape(-1)
        first = i0 == 0
        gtem = np.where(first, (t - Tf[c0]) / (Tf[c0 + nr] - Tf[c0]),
                        (log10(t) - T2[c0]) / (T2[c0 + nr] - T2[c0]))
    gye = tab.gye.reshape(-1)[i0 * nr + k0]
    need = set(fields)
    vals = {}
    for name, arr in (("p", tab.P), ("f", tab.F), ("s", tab.S)):
        if name in need or ("e" in need and name in "fs"):
            vals[name] = _interp(tab, arr, i0, k0, grho, gtem, gye, force_general)
    if "e" in need:
        vals["e"] = vals["f"] + t * vals["s"]
    for f in fields:
        out[f][good] = vals[f]
    return out, code


# ------------------------------------------------------------------------------------------------
# eos_shen_NL3 and its helpers
# ------------------------------------------------------------------------------------------------
class _Codes:
    """Worst lookup code per particle (any failure poisons the particle)."""

    def __init__(self, n):
        self.code = np.zeros(n, dtype=np.int8)

    def add(self, sel, code):
        idx = np.flatnonzero(sel) if sel.dtype == bool else sel
        cur = self.code[idx]
        self.code[idx] = np.where(cur == OK, code, cur)


def _ideal_eos(tab, rin, tin, force_general=False):
    """ideal_eos: ideal gas with the mu that matches the table at n_B = 1.0001e-8 fm^-3."""
    res, code = lookup(tab, tin, np.full(tin.shape, R_IDEAL), ("p",), force_general)
    pre = res["p"]
    mu = (((R_IDEAL * AMU_FM3) * KB_SHEN) * (tin * MEVTOK)) / (((pre * MEVTOERG) / FM3) * MH_SHEN)
    rin_tmp = rin * AMU_FM3
    tin_tmp = tin * MEVTOK
    pre_tmp = ((rin_tmp * KB_SHEN) * tin_tmp) / (mu * MH_SHEN)
    return pre_tmp / MEV_FM3, code


def _sound_speed_clas(tab, rin, tin, force_general=False):
    rin_r1 = rin * 1.0001
    a, ca = lookup(tab, tin, rin, ("p",), force_general)
    b, cb = lookup(tab, tin, rin_r1, ("p",), force_general)
    pa = (a["p"] * MEVTOERG) / FM3
    pb = (b["p"] * MEVTOERG) / FM3
    par = (pa - pb) / (rin * AMU_FM3 - rin_r1 * AMU_FM3)
    return np.sqrt(np.abs(par)), np.maximum(ca, cb)


def _sound_speed_rel(tab, rin, tin, force_general=False):
    rin_r1 = rin * 1.0001
    a, ca = lookup(tab, tin, rin, ("p", "e"), force_general)
    b, cb = lookup(tab, tin, rin_r1, ("p", "e"), force_general)
    pa = (a["p"] * MEVTOERG) / FM3
    pb = (b["p"] * MEVTOERG) / FM3
    ea = (a["e"] * MEVTOERG) / AMU
    eb = (b["e"] * MEVTOERG) / AMU
    c2 = C_LIGHT * C_LIGHT
    e = (rin * AMU_FM3) * (c2 + ea)
    e_r1 = (rin_r1 * AMU_FM3) * (c2 + eb)
    par = (pa - pb) / (e - e_r1)
    return np.sqrt(np.abs(c2 * par)), np.maximum(ca, cb)


def eos_shen_nl3(tab: ShenTable, rho_cgs, temp_K, force_general=False):
    """eos_shen_NL3(rin_cgs, tin_cgs, 0.05): (P [dyn/cm^2], cs [cm/s], code) for arrays, as
    ``phantomeos_cli.eos.shen.model.eos_shen_nl3``.  ``force_general``: the full Y_p interpolation
    even where it collapses to one slot (the kernel always takes the shortcut)."""
    rho_cgs = np.asarray(rho_cgs, dtype=float)
    temp_K = np.asarray(temp_K, dtype=float)
    n = rho_cgs.shape[0]
    codes = _Codes(n)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        rin = rho_cgs / AMU_FM3
        tin = temp_K / MEVTOK
        p = np.zeros(n)
        inside = rin > 1.0e-8
        if np.any(inside):
            res, c = lookup(tab, tin[inside], rin[inside], ("p",), force_general)
            p[inside] = res["p"]
            codes.add(inside, c)
        low = rin <= 1.0e-8  # NaN is neither: p stays 0 (and the sound speed fails)
        if np.any(low):
            il = np.flatnonzero(low)
            rl, tl = rin[il], tin[il]
            logr = log10(rl * AMU_FM3)
            tp = (log10(tl) + 2.373) / 0.331 + 2
            c1 = (logr < tp) & (LOG_EDGE1_CGS < tp)
            c2 = ~c1 & (logr < tp)
            c3 = ~c1 & ~c2
            if np.any(c1):
                t1 = tl[c1]
                a, ca = lookup(tab, t1, np.full(t1.shape, R_EDGE1), ("p",), force_general)
                b, cb = lookup(tab, t1, np.full(t1.shape, R_EDGE2), ("p",), force_general)
                dp = (a["p"] - b["p"]) / (R_EDGE1 - R_EDGE2)
                p[il[c1]] = a["p"] + (rl[c1] - R_EDGE1) * dp
                codes.add(il[c1], np.maximum(ca, cb))
            if np.any(c2):
                t2, tp2 = tl[c2], tp[c2]
                x = pow10(tp2)
                pa, ca = _ideal_eos(tab, x * FM3_AMU, t2, force_general)
                pb, _ = _ideal_eos(tab, (x * FM3_AMU) * 1.000001, t2, force_general)  # same lookup
                dp = (pb - pa) / ((x * 1.000001) - x) * 0.9
                p[il[c2]] = pa - (x - rl[c2] * AMU_FM3) * dp
                codes.add(il[c2], ca)
            if np.any(c3):
                pc, cc = _ideal_eos(tab, rl[c3], tl[c3], force_general)
                p[il[c3]] = pc
                codes.add(il[c3], cc)
        # sound_speed_comb (its turning point has no +2)
        cs = np.full(n, np.nan)
        tp0 = (log10(tin) + 2.373) / 0.331
        rel = rin > 1.0e-1
        clas = ~rel & (log10(rin * AMU_FM3) > tp0)
        clas_tp = ~rel & ~clas
        if np.any(rel):
            cs[rel], c = _sound_speed_rel(tab, rin[rel], tin[rel], force_general)
            codes.add(rel, c)
        if np.any(clas):
            cs[clas], c = _sound_speed_clas(tab, rin[clas], tin[clas], force_general)
            codes.add(clas, c)
        if np.any(clas_tp):
            r_tp = pow10(tp0[clas_tp]) * FM3_AMU
            cs[clas_tp], c = _sound_speed_clas(tab, r_tp, tin[clas_tp], force_general)
            codes.add(clas_tp, c)
        p_cgs = (p * MEVTOERG) / FM3
    bad = codes.code != OK
    p_cgs[bad] = np.nan
    cs[bad] = np.nan
    return p_cgs, cs, codes.code
