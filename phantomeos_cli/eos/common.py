"""Pieces shared by the EOS families: Phantom's common parameters, small numeric helpers, and what the
closed-form kernels share (density from h, per-particle parameters, status codes)."""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ..errors import MissingInputError, ParameterError
from ..params import Params
from .backend import kernel
from .registry import EOSState, read_only

# re-exported: the families import the shared parameters from here
from .shared_params import CS_MIN, GAMMA, ISINK, MU, POLYK, POLYK2, QFACDISC, QFACDISC2, X_H, Z_METAL  # noqa: F401


def sqrt_nowarn(x: ArrayLike) -> np.ndarray:
    """sqrt giving nan for negative arguments without a RuntimeWarning (Fortran semantics)."""
    with np.errstate(invalid="ignore"):
        return np.sqrt(x)


# -- the closed-form kernels' shared pieces -----------------------------------------------------------
#
# Every closed-form family (isothermal, ideal, disc, stratified, barotropic, piecewise, hiir, tillotson,
# zerotemp) evaluates its particles in one compiled pass that also forms rho from h when the state
# carries h instead of rho (registry ``from_h``).  The pieces they share:
#
# * :func:`density_args` turns a state into the kernel's density arguments: ``from_h`` and the tuple
#   ``d = (rho, h, itype, istride, massoftype, hfact)``, and the ``density`` output array;
# * :func:`density_block` (inlined into each loop) forms rho for a block of particles,
#   ``massoftype[itype-1] * (x*x*x)`` with ``x = hfact/|float64(h)|``, the operations of
#   ``density.rho_from_h`` in its order, so bit for bit the same; :func:`density_of` reads it (or the
#   given rho) in the EOS loop;
# * :func:`per_particle` turns a parameter that may be per particle (mu, gamma) into an array and a
#   stride (0: one value for all), :func:`scalar` one that may not into a float.
#
# The status codes the kernels return are uint8, 0 = nothing to report, in an array made with np.zeros
# (calloc'd pages cost nothing until written) that the kernels write only where the code is not 0; each
# family maps its codes to its flag reasons with :func:`flags_from_status`.

# (read-only, as the inputs they stand for: registry.EOSState.read_only)
_NO_RHO = read_only(np.empty(0, dtype=np.float64))
_NO_H = read_only(np.empty(0, dtype=np.float32))
_ONE_TYPE = read_only(np.ones(1, dtype=np.int8))
_ONE_MASS = read_only(np.ones(1, dtype=np.float64))
_NO_DENSITY = np.empty(0, dtype=np.float64)


def _native(a: np.ndarray, dtype=None) -> np.ndarray:
    """C-contiguous, native byte order (numba takes nothing else); no copy when it already is."""
    a = np.asarray(a) if dtype is None else np.asarray(a, dtype=dtype)
    if not a.dtype.isnative:
        a = a.astype(a.dtype.newbyteorder("="))
    return np.ascontiguousarray(a)


def density_args(state: EOSState) -> tuple:
    """``(n, from_h, d, density)``: the particle count, whether rho is formed from h, the kernel's density
    tuple ``d = (rho, h, itype, istride, massoftype, hfact)`` (unused members are small placeholders of
    fixed types, so that rho given and float32 h with int8 itype share one compiled specialisation) and
    the array the kernel writes the density into (length n when formed from h, else length 0)."""
    if state.rho is not None:
        rho = _native(state.rho, np.float64)
        return rho.shape[0], False, (read_only(rho), _NO_H, _ONE_TYPE, 0, _ONE_MASS, 1.0), _NO_DENSITY
    if state.h is None or state.massoftype is None or state.hfact is None:
        raise MissingInputError("a state without rho needs h, massoftype and hfact to form the density")
    h = np.asarray(state.h)
    h = _native(h if h.dtype in (np.float32, np.float64) else h.astype(np.float64))
    mot = _native(np.atleast_1d(state.massoftype), np.float64)
    if mot.size == 0:
        raise MissingInputError("massoftype is empty: no particle mass to form the density from h")
    if state.itype is None:
        itype, istride = _ONE_TYPE, 0
    else:
        itype = np.asarray(state.itype)
        if itype.dtype.kind not in "iu":
            itype = itype.astype(np.int64)
        itype, istride = _native(itype), 1
        if itype.shape != h.shape:
            raise MissingInputError(f"itype has shape {itype.shape} but h has {h.shape}")
    n = h.shape[0]
    return n, True, (_NO_RHO, read_only(h), read_only(itype), istride, read_only(mot), float(state.hfact)), np.empty(n)


def check_types(bad_types: int, state: EOSState) -> None:
    """A one-line error when the kernel met particle types outside 1..len(massoftype)."""
    if bad_types:
        raise ParameterError(f"{bad_types} particle(s) have a type outside 1..{len(state.massoftype)} "
                             f"(massoftype has {len(state.massoftype)} entries); cannot form their density")


def per_particle(value: ArrayLike, n: int) -> tuple:
    """(array, stride) of a parameter that may be per particle: stride 0 for a single value.  Read-only
    either way (a per-particle array is a broadcast view, read-only; a single value is made so), so that
    one compiled specialisation serves both (registry.EOSState.read_only)."""
    a = np.asarray(value, dtype=np.float64)
    if a.ndim == 0 or a.size == 1:
        return read_only(np.ascontiguousarray(a.reshape(1))), 0
    return read_only(_native(np.broadcast_to(a, (n,)))), 1


def scalar(p: Params, name: str, ieos: int) -> float:
    """A parameter Phantom holds as one module value, as a float (a clear error for an array)."""
    v = p[name]
    if isinstance(v, np.ndarray) and v.size != 1:
        raise ParameterError(f"ieos={ieos}: {name} is a single value in Phantom (a module variable), not per "
                             f"particle; only mu and gamma may be given per particle")
    return float(v)


def flags_from_status(status: np.ndarray, nflagged: int, reasons: dict) -> dict:
    """{reason: status == code} in the order of ``reasons`` ({code: reason}); {} when the kernel
    counted nothing (no pass over the particles then)."""
    if not nflagged:
        return {}
    return {reason: status == code for code, reason in reasons.items()}


#: what the closed-form kernels' first outputs are, in order (:func:`outputs`)
_OUTPUT_ORDER = ("pressure", "sound_speed", "temperature")


def outputs(n: int, k: int, state: EOSState | None = None) -> list:
    """The k output arrays of length n a kernel fills every element of, in the order pressure, sound
    speed, temperature: the state's destination (``state.out``, views of compute()'s output arrays)
    where it has one of that quantity, else uninitialised float64 arrays."""
    dest = (state.out or {}) if state is not None else {}
    res = []
    for q in _OUTPUT_ORDER[:k]:
        a = dest.get(q)
        res.append(a if a is not None and a.shape == (n,) else np.empty(n))
    return res


#: particles per block of the kernels' loops when rho comes from h: it is formed for a block in a loop of
#: its own (that loop vectorises, and its division and type lookup stay out of the EOS's latency chain,
#: which costs up to ~40 ns/particle on the transcendental-heavy EOS otherwise), then the EOS loop reads
#: it back from the density output while it is in L1.  With rho given there is one block: blocking a
#: plain loop was measured to slow some of them down.
BLOCK = 256


@kernel(inline=True)
def block_size(from_h, n):
    """The kernels' block length: BLOCK from h, all particles (at least 1) with rho given."""
    return BLOCK if from_h else max(n, 1)


@kernel(inline=True)
def density_block(from_h, d, dens, b0, m):
    """From h (``from_h``): rho of particles b0 .. b0+m-1 into ``dens``, rho = m (hfact/|h|)^3 with the cube
    as x*x*x, as density.rho_from_h does it; a type outside 1..len(massoftype) gives NaN.  Returns the
    number of such particles (the caller raises).  ``d``: the tuple of :func:`density_args`.

    Loops here and in the kernels run ``for blk in range(blocks)`` / ``for j in range(m)`` with
    ``i = blk*step + j``: a ``range(b0, b1)`` inner loop with b0 from a strided range was measured ~2x
    slower (LLVM keeps the negative-index checks there)."""
    if not from_h:
        return 0
    rho, h, itype, istride, mot, hfact = d
    nt = mot.shape[0]
    nbad = 0
    for j in range(m):
        i = b0 + j
        x = hfact / abs(np.float64(h[i]))
        t = np.int64(itype[i * istride])
        bad = (t < 1) | (t > nt)
        mass = mot[min(max(t, 1), nt) - 1]
        dens[i] = (np.nan if bad else mass) * (x * x * x)
        nbad += bad
    return nbad


@kernel(inline=True)
def first(a):
    """``a[0]`` (0.0 for an empty array), read once before a loop.  A per-particle parameter with stride
    0 (one mu, one gamma) is then used as ``a0 if s == 0 else a[i * s]``: a load of ``a[0]`` inside the
    loop is repeated every iteration, since LLVM cannot rule out that an output store changed it, and
    with that many pointers it gives up vectorising the loop (ieos 21 at 1e7: 7.2 -> 1.6 ns/particle
    in a standalone copy of its loop).  Where ``s`` is the literal 0 the select folds away."""
    return a[0] if a.shape[0] > 0 else 0.0


@kernel(inline=True)
def density_of(i, from_h, d, dens):
    """Particle i's rho: from the block :func:`density_block` filled, or the given rho."""
    return dens[i] if from_h else d[0][i]


# -- the result checks of api.evaluate, compiled: one pass per array, no temporaries ------------------
@kernel
def count_not_positive_finite(rho, u, has_u):
    """Particles with rho not in (0, inf) (NaN, inf, <= 0) or, when ``has_u``, u NaN or inf."""
    n = 0
    for i in range(rho.shape[0]):
        r = rho[i]
        ok = (r > 0.0) & (r - r == 0.0)  # x - x == 0 is False for NaN and +-inf
        if has_u:
            v = u[i]
            ok = ok & (v - v == 0.0)
        n += not ok
    return n


@kernel
def count_nonfinite(a):
    """Elements of ``a`` that are NaN or +-inf."""
    n = 0
    for i in range(a.shape[0]):
        v = a[i]
        n += not (v - v == 0.0)
    return n


@kernel(inline=True)
def unclean(r, st, a, b, c):
    """1 unless rho is finite and > 0, a, b and c (outputs) are finite and the status is 0, else 0.  A
    kernel that counts no unclean particle returns ``nothing_to_flag`` = True: api.evaluate's generic
    rules would find nothing (it then skips its own passes over every array)."""
    ok = (r > 0.0) & (r - r == 0.0) & (a - a == 0.0) & (b - b == 0.0) & (c - c == 0.0) & (st == 0)
    return 0 if ok else 1
