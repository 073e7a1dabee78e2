"""The kernels of ieos 16, the only run-time path: eos_shen_NL3 one particle at a time (P, cs, lookup
code), and libm's log10 for arrays (the table reader's log10 T, log10 n_B).

The cell search, Catmull-Rom/linear interpolation of the fixed Y_p slices, the low-density
extensions, the classical/relativistic sound speeds and the first-failure-wins lookup code follow
eos_shen.f90 (see :mod:`.model`).  math.log10 and ``10.0 ** x`` compile to libm calls, as gfortran's
do.  Each lookup is a few dozen loads; the numpy re-statement, which gathers 16 table values per field
into temporaries for every lookup, is the tests' oracle (tests/oracles/shen.py), held bit-identical
to this by tests/test_shen.py.  Compiled once and cached on disk.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from ..backend import kernel
from ..registry import read_only
from .constants import (
    AMU,
    AMU_FM3,
    BAD_RHO,
    BAD_T,
    C_LIGHT,
    FM3,
    FM3_AMU,
    LOG_EDGE1_CGS,
    MEV_FM3,
    MEVTOERG,
    MEVTOK,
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
from .constants import KB_SHEN as KB
from .constants import MH_SHEN as MH

if TYPE_CHECKING:
    # ShenTable lives in .model, which imports this module: named in full through this module's own
    # package, so that not even this type-checking-only import closes a cycle (tests/test_layout.py)
    import phantomeos_cli.eos.shen


@kernel
def _log10_kernel(x, out):
    # libm's values at 0 (-inf) and below (NaN) spelled out, so that NUMBA_DISABLE_JIT=1 (Python's
    # math.log10 raises there) can still read Shen's table, whose T axis starts at 0
    for i in range(x.size):
        v = x[i]
        if v > 0.0:
            out[i] = math.log10(v)
        elif v == 0.0:
            out[i] = -math.inf
        elif v != v:
            out[i] = v
        else:
            out[i] = math.nan


def log10(x: ArrayLike) -> np.ndarray:
    """libm log10 (gfortran's log10) for an array of any shape: -inf at 0, NaN below."""
    x = np.ascontiguousarray(x, dtype=np.float64)
    out = np.empty(x.shape)
    _log10_kernel(x.reshape(-1), out.reshape(-1))
    return out


@kernel
def _cint(v0, v1, v2, v3, u):
    a = ((-v0 + 3.0 * v1) - 3.0 * v2) + v3
    b = ((2.0 * v0 - 5.0 * v1) + 4.0 * v2) - v3
    return (0.5 * ((a * u + b) * u + (-v0 + v2))) * u + v1


@kernel
def _lin(v0, v1, u):
    return (1.0 - u) * v0 + u * v1


@kernel
def _kernel(t_axis, d_axis, dl0, dinv, G, V, mode, j0, rho_cgs, temp_K, p_out, cs_out, code_out):
    """One function, no helper taking an array: numba increfs/decrefs every array argument of a
    call (atomic operations), which cost more than the interpolation when done per lookup.

    G[0..3] = T, log10 T, log10 n_B (Y_p slot 1) and the Y_p weight; V[f, s] = P, F, S on slot s.
    Each particle's lookups (at most four, all at its own T) are listed first, then done in one loop."""
    nt, nr = G.shape[1], G.shape[2]
    nan = math.nan
    req_r = np.empty(4)
    req_e = np.zeros(4, dtype=np.bool_)
    res_p = np.empty(4)
    res_e = np.empty(4)
    res_c = np.zeros(4, dtype=np.int64)
    tv = np.empty(4)
    for n in range(rho_cgs.shape[0]):
        rin = rho_cgs[n] / AMU_FM3
        tin = temp_K[n] / MEVTOK
        lt = math.log10(tin)
        lrc = math.log10(rin * AMU_FM3)
        tp = (lt + 2.373) / 0.331 + 2
        tp0 = (lt + 2.373) / 0.331
        # -- which lookups: the pressure's (branch pb), then the sound speed's two (branch cb)
        nq = 0
        pb = 0  # 0: none (NaN rin), 1: inside, 2: edge extrapolation, 3: ideal at the turning point, 4: ideal
        if rin > 1.0e-8:
            pb = 1
            req_r[0] = rin
            nq = 1
        elif rin <= 1.0e-8:
            if lrc < tp and LOG_EDGE1_CGS < tp:
                pb = 2
                req_r[0] = R_EDGE1
                req_r[1] = R_EDGE2
                nq = 2
            else:
                pb = 3 if lrc < tp else 4
                req_r[0] = R_IDEAL
                nq = 1
        q0 = nq
        if rin > 1.0e-1:
            rs = rin
            want_e = True
        elif lrc > tp0:
            rs = rin
            want_e = False
        else:
            rs = (10.0 ** tp0) * FM3_AMU
            want_e = False
        req_r[nq] = rs
        req_r[nq + 1] = rs * 1.0001
        for q in range(nq):
            req_e[q] = False
        req_e[nq] = want_e
        req_e[nq + 1] = want_e
        nq += 2
        # -- the lookups (cubic_readeos at tin, Y_p = 0.05)
        i0 = -1
        if tin >= t_axis[0] and tin < t_axis[t_axis.shape[0] - 1]:
            lo, hi = 0, t_axis.shape[0] - 1
            while hi - lo > 1:
                mid = (lo + hi) // 2
                if t_axis[mid] <= tin:
                    lo = mid
                else:
                    hi = mid
            i0 = lo
        for q in range(nq):
            r = req_r[q]
            res_p[q] = nan
            res_e[q] = nan
            if tin >= TUP or tin < TLOW:
                res_c[q] = BAD_T
                continue
            if r >= RUP or r < RLOW:
                res_c[q] = BAD_RHO
                continue
            lr = math.log10(r)
            k0 = -1
            if r >= d_axis[0] and r < d_axis[nr - 1]:
                # the cell with d_axis[k0] <= r < d_axis[k0+1]: a guess from a log-uniform axis (Shen's
                # is), corrected by stepping; the stepping enforces the bracket, so any increasing axis
                # gives the same cell as a search
                g = (lr - dl0) * dinv
                k0 = int(g) if g > 0.0 else 0
                if k0 > nr - 2:
                    k0 = nr - 2
                while d_axis[k0] > r:
                    k0 -= 1
                while d_axis[k0 + 1] <= r:
                    k0 += 1
            if i0 < 0 or k0 < 0 or j0 < 0:
                res_c[q] = NO_CELL
                continue
            res_c[q] = OK
            grho = (lr - G[2, i0, k0]) / (G[2, i0, k0 + 1] - G[2, i0, k0])
            if i0 == 0:
                gtem = (tin - G[0, i0, k0]) / (G[0, i0 + 1, k0] - G[0, i0, k0])
            else:
                gtem = (lt - G[1, i0, k0]) / (G[1, i0 + 1, k0] - G[1, i0, k0])
            gye = G[3, i0, k0]
            rb = k0 == 0 or k0 == nr - 2
            tb = i0 == 0 or i0 == nt - 2
            nf = 3 if req_e[q] else 1
            for f in range(nf):
                if mode == 0:
                    s_lo, s_hi = 1, 2
                elif mode == 1:
                    s_lo, s_hi = 1, 3
                else:
                    s_lo, s_hi = 0, 4
                for s in range(s_lo, s_hi):
                    r0 = r1 = r2 = r3 = 0.0
                    for ii in range(4):
                        i = i0 - 1 + ii
                        if tb and (ii == 0 or ii == 3):
                            continue
                        if rb:
                            v = _lin(V[f, s, i, k0], V[f, s, i, k0 + 1], grho)
                        else:
                            v = _cint(V[f, s, i, k0 - 1], V[f, s, i, k0], V[f, s, i, k0 + 1], V[f, s, i, k0 + 2], grho)
                        if ii == 0:
                            r0 = v
                        elif ii == 1:
                            r1 = v
                        elif ii == 2:
                            r2 = v
                        else:
                            r3 = v
                    tv[s] = _lin(r1, r2, gtem) if tb else _cint(r0, r1, r2, r3, gtem)
                if mode == 0:
                    val = tv[1]
                elif mode == 1:
                    val = _lin(tv[1], tv[2], gye)
                else:
                    val = _cint(tv[0], tv[1], tv[2], tv[3], gye)
                if f == 0:
                    res_p[q] = val
                elif f == 1:
                    fe = val
                else:
                    res_e[q] = fe + tin * val
        # -- pressure (eos_shen_NL3)
        p = 0.0
        code = OK
        if pb == 1:
            p = res_p[0]
            code = res_c[0]
        elif pb == 2:
            a, b = res_p[0], res_p[1]
            dp = (a - b) / (R_EDGE1 - R_EDGE2)
            p = a + (rin - R_EDGE1) * dp
            code = max(res_c[0], res_c[1])
        elif pb >= 3:
            pre = res_p[0]  # ideal_eos: mu from the table at (tin, R_IDEAL)
            mu = (((R_IDEAL * AMU_FM3) * KB) * (tin * MEVTOK)) / (((pre * MEVTOERG) / FM3) * MH)
            code = res_c[0]
            if pb == 3:
                x = 10.0 ** tp
                ra = x * FM3_AMU
                rb_ = (x * FM3_AMU) * 1.000001
                pa = ((((ra * AMU_FM3) * KB) * (tin * MEVTOK)) / (mu * MH)) / MEV_FM3
                pb_ = ((((rb_ * AMU_FM3) * KB) * (tin * MEVTOK)) / (mu * MH)) / MEV_FM3
                dp = (pb_ - pa) / ((x * 1.000001) - x) * 0.9
                p = pa - (x - rin * AMU_FM3) * dp
            else:
                p = ((((rin * AMU_FM3) * KB) * (tin * MEVTOK)) / (mu * MH)) / MEV_FM3
        # -- sound speed (sound_speed_comb)
        r1s = req_r[q0 + 1]
        pa = (res_p[q0] * MEVTOERG) / FM3
        pb2 = (res_p[q0 + 1] * MEVTOERG) / FM3
        if want_e:
            ea = (res_e[q0] * MEVTOERG) / AMU
            eb = (res_e[q0 + 1] * MEVTOERG) / AMU
            c2 = C_LIGHT * C_LIGHT
            e = (rs * AMU_FM3) * (c2 + ea)
            e_r1 = (r1s * AMU_FM3) * (c2 + eb)
            par = (pa - pb2) / (e - e_r1)
            cs = math.sqrt(abs(c2 * par))
        else:
            par = (pa - pb2) / (rs * AMU_FM3 - r1s * AMU_FM3)
            cs = math.sqrt(abs(par))
        if code == OK:
            code = max(res_c[q0], res_c[q0 + 1])
        p_cgs = (p * MEVTOERG) / FM3
        if code != OK:
            p_cgs = nan
            cs = nan
        p_out[n] = p_cgs
        cs_out[n] = cs
        code_out[n] = code


_PACKED = {}


def _packed(tab):
    """(G, V) for the kernel, built once per table object."""
    key = id(tab)
    hit = _PACKED.get(key)
    if hit is None or hit[0] is not tab:
        G = np.ascontiguousarray(np.stack([tab.T[1], tab.T2[1], tab.D2[1], tab.gye]))
        V = np.ascontiguousarray(np.stack([tab.P, tab.F, tab.S]))
        hit = (tab, G, V)
        _PACKED.clear()
        _PACKED[key] = hit
    return hit[1], hit[2]


def eos_shen_nl3(tab: phantomeos_cli.eos.shen.model.ShenTable, rho_cgs: ArrayLike,
                 temp_K: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(P [dyn/cm^2], cs [cm/s], code) for arrays (broadcast against each other), as model.eos_shen_nl3."""
    rho, T = np.broadcast_arrays(np.asarray(rho_cgs, dtype=np.float64), np.asarray(temp_K, dtype=np.float64))
    shape = rho.shape
    # read-only whoever made them: one compiled specialisation (registry.EOSState.read_only)
    rho = read_only(np.ascontiguousarray(rho).reshape(-1))
    T = read_only(np.ascontiguousarray(T).reshape(-1))
    n = rho.shape[0]
    mode = 0 if tab.collapsed else (1 if tab.ybnd else 2)
    G, V = _packed(tab)
    p, cs = np.empty(n), np.empty(n)
    code = np.empty(n, dtype=np.int8)
    dl0 = math.log10(tab.d_axis[0])
    dinv = (tab.nr - 1) / (math.log10(tab.d_axis[-1]) - dl0)
    _kernel(read_only(tab.t_axis), read_only(tab.d_axis), dl0, dinv, G, V, mode, tab.j0, rho, T, p, cs, code)
    return p.reshape(shape), cs.reshape(shape), code.reshape(shape)
