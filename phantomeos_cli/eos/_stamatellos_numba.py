"""Compiled (numba) per-particle version of :func:`.stamatellos.getopac_opdep`.

Same steps and the same expressions, in the same order, as the numpy reference (the bisection of
Phantom's search_table with its equality shortcut, the slope/intercept interpolations in u on the two
bracketing density rows, then in rho); tests/test_stamatellos.py holds the two bit-identical.  What it
saves: the numpy bisection runs ~log2(n) masked passes over all particles per search (three searches),
and every interpolation builds its own gathered temporaries; here each particle is done in registers.
Compiled once and cached on disk.
"""
from __future__ import annotations

import numba as nb
import numpy as np


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _search(D, row, col, n, x, along_rho):
    """search_table on D[:, 0, 0] (along_rho) or on D[row, :, col]; 0-based."""
    left = 0
    right = n - 1
    while True:
        if right - left == 1 or right == left:
            return left
        mid = (right - left) // 2 + left
        a = D[mid, 0, 0] if along_rho else D[row, mid, col]
        if x == a:
            return mid
        if x < a:
            right = mid
        else:
            left = mid


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _row(D, irho, iu, x, col, xcol):
    m = (D[irho, iu, col] - D[irho, iu + 1, col]) / (D[irho, iu, xcol] - D[irho, iu + 1, xcol])
    c = D[irho, iu + 1, col] - m * D[irho, iu + 1, xcol]
    return m * x + c


@nb.njit(cache=True, nogil=True, error_model="numpy")
def _in_rho(D, irho, v1, v2, rho):
    m = (v2 - v1) / (D[irho + 1, 0, 0] - D[irho, 0, 0])
    c = v2 - m * D[irho + 1, 0, 0]
    return m * rho + c


@nb.njit(cache=True, nogil=True, error_model="numpy")
def getopac(D, u, rho, T, mu, kbar, kpart, irho_out):
    """Fill T, mu, kappa_bar, kappa_part and the density index for every particle."""
    nx, ny = D.shape[0], D.shape[1]
    for n in range(u.shape[0]):
        ui, ri = u[n], rho[n]
        irho = _search(D, 0, 0, nx, ri, True)
        iu1 = _search(D, irho, 2, ny, ui, False)
        iu2 = _search(D, irho + 1, 2, ny, ui, False)
        kbar[n] = _in_rho(D, irho, _row(D, irho, iu1, ui, 4, 2), _row(D, irho + 1, iu2, ui, 4, 2), ri)
        kpart[n] = _in_rho(D, irho, _row(D, irho, iu1, ui, 5, 2), _row(D, irho + 1, iu2, ui, 5, 2), ri)
        T[n] = _in_rho(D, irho, _row(D, irho, iu1, ui, 1, 2), _row(D, irho + 1, iu2, ui, 1, 2), ri)
        mu[n] = _in_rho(D, irho, _row(D, irho, iu1, ui, 3, 2), _row(D, irho + 1, iu2, ui, 3, 2), ri)
        irho_out[n] = irho


def interpolate(data: np.ndarray, u, rho):
    """(T, mu, kappa_bar, kappa_part, irho) arrays for u, rho (cgs)."""
    u = np.ascontiguousarray(u, dtype=np.float64)
    rho = np.ascontiguousarray(rho, dtype=np.float64)
    n = u.shape[0]
    T, mu, kb, kp = (np.empty(n) for _ in range(4))
    irho = np.empty(n, dtype=np.int64)
    getopac(data, u, rho, T, mu, kb, kp, irho)
    return T, mu, kb, kp, irho
