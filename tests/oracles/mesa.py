"""Oracle for ieos 10 (MESA tables): the numpy re-statement of Phantom's getvalue_mesa lookup.

Moved out of the run-time package (phantomeos_cli/eos/mesa), whose only path is the numba kernel
``mesa/kernels.py: lookup_kernel``.  Same cell search, two-stage cubic (cubic_spline_mesa) strictly
inside the table and bilinear in the outermost cells and beyond, vectorised over particles in
chunks.  numpy's log10 and power may differ from the kernel's libm calls by an ulp, so
tests/test_mesa.py holds kernel and oracle equal to 4e-16 relative (and identical in the branch
taken).
"""
from __future__ import annotations

import numpy as np

from phantomeos_cli.eos.mesa.model import COLUMNS, MesaTable

CHUNK = 1 << 16

_INT_MIN = -2147483648.0


def _cell_index(x: np.ndarray, n: int) -> np.ndarray:
    """1 + int(x) clamped to [1, n-1] (1-based).  gfortran's int() of NaN or of |x| >= 2^31 gives
    INT_MIN on x86-64, which the clamp turns into 1."""
    t = np.trunc(x)
    t = np.where((t > _INT_MIN - 1.0) & (t < -_INT_MIN), t, _INT_MIN)
    i = 1 + t.astype(np.int64)
    return np.clip(i, 1, n - 1)


def _spline(y0, y1, y2, y3, x0, x1, x2, x3, tt):
    """One cubic_spline_mesa + evaluation: Hermite cubic on [x1, x2] with centred-difference slopes."""
    k2 = (y3 - y1) / (x3 - x1)
    k1 = (y2 - y0) / (x2 - x0)
    h = x2 - x1
    dy = y2 - y1
    as_ = k1 * h - dy
    bs = -(k2 * h) + dy
    omt = 1.0 - tt
    return (omt * y1 + tt * y2) + (tt * omt) * (as_ * omt + bs * tt)


def _lookup_chunk(tab: MesaTable, loge: np.ndarray, logv: np.ndarray):
    """(values (n, 4) still logged for P, Pgas, T; interior mask) for one chunk."""
    logE, logV = tab.logE, tab.logV
    NE, NV = logE.size, logV.size
    dE = logE[1] - logE[0]
    dV = logV[1] - logV[0]
    ne = _cell_index((loge - logE[0]) / dE, NE)
    nv = _cell_index((logv - logV[0]) / dV, NV)
    interior = (ne > 1) & (nv > 1) & (ne < NE - 1) & (nv < NV - 1)
    out = np.empty((loge.size, len(COLUMNS)))
    flat = tab.data.reshape(-1, len(COLUMNS))
    i0 = ne - 1  # 0-based E node of the cell's lower corner
    j0 = nv - 1
    if np.any(interior):
        sel = np.flatnonzero(interior) if not np.all(interior) else slice(None)
        i, j = i0[sel], j0[sel]
        le, lv = loge[sel], logv[sel]
        base = i * NV + j
        xe = [logE[i + a][:, None] for a in (-1, 0, 1, 2)]
        tte = ((le - logE[i]) / dE)[:, None]
        yy = []
        for b in (-1, 0, 1, 2):  # the four V rows
            ys = [flat[base + a * NV + b] for a in (-1, 0, 1, 2)]
            yy.append(_spline(*ys, *xe, tte))
        xv = [logV[j + b][:, None] for b in (-1, 0, 1, 2)]
        ttv = ((lv - logV[j]) / dV)[:, None]
        out[sel] = _spline(*yy, *xv, ttv)
    edge = ~interior
    if np.any(edge):
        sel = np.flatnonzero(edge)
        i, j = i0[sel], j0[sel]
        de = ((loge[sel] - logE[i]) / dE)[:, None]
        dv = ((logv[sel] - logV[j]) / dV)[:, None]
        base = i * NV + j
        a, b, c, d = flat[base], flat[base + NV], flat[base + 1], flat[base + NV + 1]
        out[sel] = ((((1.0 - de) * (1.0 - dv)) * a + (de * (1.0 - dv)) * b) + ((1.0 - de) * dv) * c) + (de * dv) * d
    return out, interior


def lookup(tab: MesaTable, rho_cgs: np.ndarray, u_cgs: np.ndarray) -> dict:
    """P, Pgas, T [cgs, K], Gamma1 and the lookup's diagnostics at (rho, u) in cgs (the same outputs
    as ``phantomeos_cli.eos.mesa.model.lookup``)."""
    rho_cgs = np.ascontiguousarray(rho_cgs, dtype=float)
    u_cgs = np.ascontiguousarray(u_cgs, dtype=float)
    n = rho_cgs.size
    vals = np.empty((n, len(COLUMNS)))
    interior = np.empty(n, dtype=bool)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        loge = np.log10(u_cgs)
        logv = (20.0 + np.log10(rho_cgs)) - 0.7 * loge
        for s in range(0, n, CHUNK):
            e = min(n, s + CHUNK)
            vals[s:e], interior[s:e] = _lookup_chunk(tab, loge[s:e], logv[s:e])
        v3 = np.power(10.0, vals[:, :3])
    beyond = ((loge < tab.logE[0]) | (loge > tab.logE[-1]) | (logv < tab.logV[0]) | (logv > tab.logV[-1]))
    return {"P": v3[:, 0], "Pgas": v3[:, 1], "T": v3[:, 2], "Gamma1": vals[:, 3].copy(),
            "interior": interior, "beyond": beyond}
