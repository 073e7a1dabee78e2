"""Oracle for ieos 24 (Stamatellos/Lombardi): the numpy re-statement of getopac_opdep and
getintenerg_opdep.

Moved out of the run-time package (phantomeos_cli/eos/stamatellos), whose only path is the numba
kernels in ``stamatellos/kernels.py``.  Phantom's search_table (bisection with its equality
shortcut) step by step for all particles at once, then the slope/intercept interpolations in u (or
T) on the two bracketing density rows and in rho.  tests/test_stamatellos.py holds the kernels equal
to this bit for bit.
"""
from __future__ import annotations

import numpy as np

from phantomeos_cli.eos.stamatellos.model import FLAG_RHO_ABOVE, FLAG_RHO_BELOW, FLAG_U_OUT, FLAG_U_ROWS, LombardiTable


# ------------------------------------------------------------------------------------------------
# search_table and the interpolations (numpy)
# ------------------------------------------------------------------------------------------------
def search_table(arr: np.ndarray, x: np.ndarray, rows=None) -> np.ndarray:
    """search_table (0-based result) for every x at once: Phantom's bisection, step by step.

    ``arr`` is 1-D (one array for all) or 2-D with ``rows`` giving each point's row of it."""
    x = np.asarray(x, dtype=float)
    n = arr.shape[-1]
    left = np.zeros(x.shape, dtype=np.int64)
    right = np.full(x.shape, n - 1, dtype=np.int64)
    out = np.empty(x.shape, dtype=np.int64)
    active = np.arange(x.size)
    flat = arr.reshape(-1)
    while active.size:
        lo, hi = left[active], right[active]
        done = (hi - lo == 1) | (hi == lo)
        out[active[done]] = lo[done]
        active, lo, hi = active[~done], lo[~done], hi[~done]
        if not active.size:
            break
        mid = (hi - lo) // 2 + lo
        a = flat[mid] if rows is None else flat[rows[active] * n + mid]
        xv = x[active]
        eq = xv == a
        out[active[eq]] = mid[eq]
        lt = xv < a
        right[active] = np.where(lt, mid, hi)
        left[active] = np.where(lt, lo, mid)
        active = active[~eq]
    return out


def _row_interp(tab: LombardiTable, irho, iu, xv, col, xcol):
    """m*x + c along row irho between iu and iu+1 (Phantom's slope/intercept form)."""
    d = tab.data.reshape(-1)
    ny = tab.ny
    a = (irho * ny + iu) * 6
    b = a + 6
    m = (d[a + col] - d[b + col]) / (d[a + xcol] - d[b + xcol])
    c = d[b + col] - m * d[b + xcol]
    return m * xv + c


def _rho_interp(tab: LombardiTable, irho, v1, v2, rho):
    r = tab.rho
    m = (v2 - v1) / (r[irho + 1] - r[irho])
    c = v2 - m * r[irho + 1]
    return m * rho + c


def getopac_opdep(tab: LombardiTable, u_cgs, rho_cgs) -> dict:
    """getopac_opdep for arrays: {'T', 'mu', 'kappa_bar', 'kappa_part', 'flags'} (cgs), as
    ``phantomeos_cli.eos.stamatellos.model.getopac_opdep``."""
    u = np.asarray(u_cgs, dtype=float)
    rho = np.asarray(rho_cgs, dtype=float)
    D = tab.data
    above = rho > D[tab.nx - 1, 0, 0]
    below = ~above & (rho < D[0, 0, 0])
    u_out = ~above & ~below & ((u > D[0, tab.ny - 1, 2]) | (u < D[0, 0, 2]))
    U = np.ascontiguousarray(D[:, :, 2])
    irho = search_table(tab.rho, rho)
    iu1 = search_table(U, u, rows=irho)
    iu2 = search_table(U, u, rows=irho + 1)
    out = {}
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for name, col in (("kappa_bar", 4), ("kappa_part", 5), ("T", 1), ("mu", 3)):
            v1 = _row_interp(tab, irho, iu1, u, col, 2)
            v2 = _row_interp(tab, irho + 1, iu2, u, col, 2)
            out[name] = _rho_interp(tab, irho, v1, v2, rho)
    rows_lo = np.minimum(U[irho, 0], U[irho + 1, 0])
    rows_hi = np.maximum(U[irho, -1], U[irho + 1, -1])
    u_rows = ~above & ~below & ((u < rows_lo) | (u > rows_hi))
    out["flags"] = {FLAG_RHO_ABOVE: above, FLAG_RHO_BELOW: below, FLAG_U_OUT: u_out, FLAG_U_ROWS: u_rows}
    return out


def getintenerg_opdep(tab: LombardiTable, T, rho_cgs) -> np.ndarray:
    """getintenerg_opdep for arrays: u [erg/g] from (T [K], rho), the inverse lookup Phantom uses in
    calc_temp_and_ene (search in T on rows irho and irho+1, linear in T, then linear in rho)."""
    T = np.asarray(T, dtype=float)
    rho = np.asarray(rho_cgs, dtype=float)
    Tt = np.ascontiguousarray(tab.data[:, :, 1])
    irho = search_table(tab.rho, rho)
    it1 = search_table(Tt, T, rows=irho)
    it2 = search_table(Tt, T, rows=irho + 1)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        u1 = _row_interp(tab, irho, it1, T, 2, 1)
        u2 = _row_interp(tab, irho + 1, it2, T, 2, 1)
        return _rho_interp(tab, irho, u1, u2, rho)
