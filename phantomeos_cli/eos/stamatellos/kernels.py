"""The kernels of ieos 24, the only run-time path: getopac_opdep (:func:`getopac`) and its inverse
getintenerg_opdep (:func:`getintenerg`), one particle at a time.

Phantom's steps and expressions, in its order: the bisection of search_table with its equality
shortcut, the slope/intercept interpolations in u (or T) on the two bracketing density rows, then in
rho.  The numpy re-statement is the tests' oracle (tests/oracles/stamatellos.py); it runs ~log2(n)
masked passes over all particles per search and builds gathered temporaries for every
interpolation, where this keeps each particle in registers.  tests/test_stamatellos.py holds the two
bit-identical.  Compiled once and cached on disk.
"""
from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from ..backend import kernel


@kernel
def _bisect(D, row, col, n, x, along_rho):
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


@kernel
def getopac(D, fast, lu0, luinv, u, rho, T, mu, kbar, kpart, irho_out):
    """Fill T, mu, kappa_bar, kappa_part and the density index for every particle.

    One function body (no helper taking an array on the common path: numba increfs/decrefs the
    array arguments of every call).  ``fast`` (all u rows and the rho column strictly increasing and
    positive, checked by the caller): the u searches start from a guess from a log-uniform row (row r
    spans 10**lu0[r] .. with (ny-1)*luinv[r] cells per decade) and step to the bracket u[k] <= x <
    u[k+1].  For strictly increasing rows that is exactly search_table's answer, including its
    equality shortcut (x on a node returns that node), x below the row (0), x at or above the last node
    and NaN (ny-2).  Otherwise Phantom's bisection itself."""
    nx, ny = D.shape[0], D.shape[1]
    for n in range(u.shape[0]):
        ui, ri = u[n], rho[n]
        irho = _bisect(D, 0, 0, nx, ri, True)
        if fast:
            lx = math.log10(ui) if ui > 0.0 else 0.0
            iu1 = 0
            iu2 = 0
            for m in range(2):
                r = irho + m
                if not (ui >= D[r, 0, 2]):
                    k = 0 if ui < D[r, 0, 2] else ny - 2
                elif ui >= D[r, ny - 1, 2]:
                    k = ny - 2
                else:
                    g = (lx - lu0[r]) * luinv[r]
                    k = int(g) if g > 0.0 else 0
                    if k > ny - 2:
                        k = ny - 2
                    while D[r, k, 2] > ui:
                        k -= 1
                    while D[r, k + 1, 2] <= ui:
                        k += 1
                if m == 0:
                    iu1 = k
                else:
                    iu2 = k
        else:
            iu1 = _bisect(D, irho, 2, ny, ui, False)
            iu2 = _bisect(D, irho + 1, 2, ny, ui, False)
        r0 = D[irho, 0, 0]
        r1 = D[irho + 1, 0, 0]
        for col in (4, 5, 1, 3):
            m = (D[irho, iu1, col] - D[irho, iu1 + 1, col]) / (D[irho, iu1, 2] - D[irho, iu1 + 1, 2])
            c = D[irho, iu1 + 1, col] - m * D[irho, iu1 + 1, 2]
            v1 = m * ui + c
            m = (D[irho + 1, iu2, col] - D[irho + 1, iu2 + 1, col]) / (D[irho + 1, iu2, 2] - D[irho + 1, iu2 + 1, 2])
            c = D[irho + 1, iu2 + 1, col] - m * D[irho + 1, iu2 + 1, 2]
            v2 = m * ui + c
            m = (v2 - v1) / (r1 - r0)
            c = v2 - m * r1
            v = m * ri + c
            if col == 4:
                kbar[n] = v
            elif col == 5:
                kpart[n] = v
            elif col == 1:
                T[n] = v
            else:
                mu[n] = v
        irho_out[n] = irho


_GUESS = {}


def _guess(data: np.ndarray):
    """(fast, lu0, luinv) for a table, computed once per table array."""
    hit = _GUESS.get(id(data))
    if hit is None or hit[0] is not data:
        U = data[:, :, 2]
        fast = bool(np.all(U[:, 0] > 0) and np.all(np.diff(U, axis=1) > 0) and np.all(np.diff(data[:, 0, 0]) > 0))
        with np.errstate(divide="ignore", invalid="ignore"):
            lu0 = np.log10(U[:, 0]) if fast else np.zeros(U.shape[0])
            luinv = (U.shape[1] - 1) / (np.log10(U[:, -1]) - lu0) if fast else np.zeros(U.shape[0])
        hit = (data, fast, np.ascontiguousarray(lu0), np.ascontiguousarray(luinv))
        _GUESS.clear()
        _GUESS[id(data)] = hit
    return hit[1:]


def interpolate(data: np.ndarray, u: ArrayLike,
                rho: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(T, mu, kappa_bar, kappa_part, irho) arrays for u, rho (cgs)."""
    u = np.ascontiguousarray(u, dtype=np.float64)
    rho = np.ascontiguousarray(rho, dtype=np.float64)
    n = u.shape[0]
    T, mu, kb, kp = (np.empty(n) for _ in range(4))
    irho = np.empty(n, dtype=np.int64)
    fast, lu0, luinv = _guess(data)
    getopac(data, fast, lu0, luinv, u, rho, T, mu, kb, kp, irho)
    return T, mu, kb, kp, irho


@kernel
def getintenerg(D, T, rho, u):
    """u[n] from (T[n], rho[n]): getintenerg_opdep, with Phantom's bisection on the T column of rows
    irho and irho+1 (no guess: the inverse lookup is not on the per-step path)."""
    nx, ny = D.shape[0], D.shape[1]
    for n in range(T.shape[0]):
        ti, ri = T[n], rho[n]
        irho = _bisect(D, 0, 0, nx, ri, True)
        it1 = _bisect(D, irho, 1, ny, ti, False)
        it2 = _bisect(D, irho + 1, 1, ny, ti, False)
        m = (D[irho, it1, 2] - D[irho, it1 + 1, 2]) / (D[irho, it1, 1] - D[irho, it1 + 1, 1])
        c = D[irho, it1 + 1, 2] - m * D[irho, it1 + 1, 1]
        u1 = m * ti + c
        m = (D[irho + 1, it2, 2] - D[irho + 1, it2 + 1, 2]) / (D[irho + 1, it2, 1] - D[irho + 1, it2 + 1, 1])
        c = D[irho + 1, it2 + 1, 2] - m * D[irho + 1, it2 + 1, 1]
        u2 = m * ti + c
        r0 = D[irho, 0, 0]
        r1 = D[irho + 1, 0, 0]
        m = (u2 - u1) / (r1 - r0)
        c = u2 - m * r1
        u[n] = m * ri + c


def intenerg(data: np.ndarray, T: ArrayLike, rho: ArrayLike) -> np.ndarray:
    """u for 1-D arrays T [K], rho (cgs)."""
    T = np.ascontiguousarray(T, dtype=np.float64)
    rho = np.ascontiguousarray(rho, dtype=np.float64)
    u = np.empty(T.shape[0])
    getintenerg(np.ascontiguousarray(data), T, rho, u)
    return u
