"""Writing recomputed EOS columns as a splash sidecar (``--format splash``): ``DUMP.cols`` beside the
untouched native dump.

splash (v4, built from its public source; see docs/splash.md) looks beside a native Phantom dump for
extra columns, first in ``DUMP.cols`` (then ``DUMP.comp``, ``PREFIX.comp``, and ``DUMP.h5`` in HDF5
builds), and appends them to the dump's own columns.  Its rules for the text file, which this writer
follows (splash's src/read_composition.F90 and asciiutils.f90):

* one header line of labels, then exactly one row per particle slot of the dump, in file order
  (every MPI block in turn; dead and accreted slots included; sinks not), else splash rejects the
  file ("nrows /= nparticles"); a trailing blank line counts as a row, so none is written;
* the header is told from the data by its column count (it must not read as numbers), so labels
  start with a letter; values are read as 8-byte reals, ``NaN`` included.

Rows without an EOS value (dust, accreted particles with h <= 0, flagged particles) are ``NaN``.
Every row has the same width (fixed-width fields, ``DIGITS`` significant digits), so the file's size
is known before anything is written (checked against the free space) and rows are formatted by a
compiled kernel in blocks of :data:`BLOCK_ROWS`: memory is bounded by the chunk.  The file is written
to a temporary file in the output folder and renamed on success (removed on any error).
"""
from __future__ import annotations

import math
import os
from collections.abc import Iterable
from pathlib import Path
from typing import TYPE_CHECKING

import numba
import numpy as np
from numpy.typing import ArrayLike

from ..errors import OutputError, ParameterError
from ..quantities import QUANTITY_DIMENSIONS
from .atomic import atomic_output, check_free_space, raise_if_stopped, reserve_space

if TYPE_CHECKING:
    import phantomeos_cli

    from ..api import EOSResult

#: file name suffix (splash looks for DUMP.cols first)
SPLASH_SUFFIX = ".cols"
#: significant digits written: 9 round-trips float32 and puts the rounding (<= 5e-9 relative) far below
#: what the dump's float32 h leaves of every value (rho ~ h^-3: ~2e-7)
DIGITS = 9
#: splash 4.0.0 (commit cff16462) stops on any sidecar beside a dump of several MPI blocks (docs/splash.md)
MPI_WARNING = ("{name}: the dump has {n} MPI blocks; splash 4.0.0 stops on any sidecar beside such a dump "
               "(\"Attempting to allocate already allocated variable 'iorig'\", a splash bug): DUMP.cols is written "
               "by splash's rules for a splash that reads it; meanwhile use --format phantom for this dump")
#: rows formatted at once
BLOCK_ROWS = 1 << 16
#: column labels per quantity (one word each: splash splits the header line on spaces)
LABELS = {"pressure": "pressure", "sound_speed": "sound_speed", "temperature": "temperature", "gamma": "gamma",
          "mu": "mu"}


#: 10**(i - 400), each the float nearest the exact power (Python's float parsing rounds correctly)
POW10 = np.array([float(f"1e{i - 400}") for i in range(801)])


def field_width(digits: int) -> int:
    """Characters of one value: sign, d.ddd (``digits``), 'e', exponent sign, 3 exponent digits."""
    return digits + 7


@numba.njit(cache=True, nogil=True)
def _scaled(a: float, p: int, pow10: np.ndarray) -> float:  # pragma: no cover - compiled
    """a * 10**p (in two steps where 10**p alone would overflow or be subnormal)."""
    if -300 < p < 300:
        return a * pow10[p + 400]
    return (a * pow10[p // 2 + 400]) * pow10[p - p // 2 + 400]


@numba.njit(cache=True, nogil=True)
def format_rows(values: np.ndarray, digits: int, pow10: np.ndarray,
                out: np.ndarray) -> None:  # pragma: no cover - compiled (tested through its output)
    """Fixed-width text rows of ``values`` (n, k) into ``out`` (uint8, n * row bytes): each field a space
    and ``digits + 7`` characters, right-aligned scientific notation ``-d.ddddddddde-05`` (3 exponent
    digits from 100 on), ``NaN``, ``Infinity``; each row ends in a newline.  ``pow10[i]`` is 10**(i - 400)."""
    n, k = values.shape
    w = digits + 7
    row = k * (w + 1) + 1
    tmp = np.empty(w, dtype=np.uint8)
    lo = 10.0 ** (digits - 1)
    hi = 10.0 ** digits
    for i in range(n):
        base = i * row
        for j in range(k):
            x = values[i, j]
            m = 0  # characters of the value, built right to left in tmp
            if x != x:
                for c in (78, 97, 78):  # "NaN" (a palindrome: written right to left as the rest)
                    tmp[m] = c
                    m += 1
            elif x == np.inf or x == -np.inf:
                for c in (121, 116, 105, 110, 105, 102, 110, 73):  # "Infinity", right to left
                    tmp[m] = c
                    m += 1
                if x < 0:
                    tmp[m] = 45
                    m += 1
            else:
                a = abs(x)
                e = 0
                mant = 0
                if a > 0.0:
                    e = int(math.floor(math.log10(a)))
                    p = digits - 1 - e
                    f = _scaled(a, p, pow10)
                    mant = int(round(f))
                    if mant >= hi:
                        e += 1
                        p -= 1
                        f = _scaled(a, p, pow10)
                        mant = int(round(f))
                    elif mant < lo:
                        e -= 1
                        p += 1
                        f = _scaled(a, p, pow10)
                        mant = int(round(f))
                    if mant >= hi:  # 9.99...95 rounding up again
                        mant = int(lo)
                        e += 1
                # exponent, right to left
                ae = abs(e)
                nd = 3 if ae >= 100 else 2
                for _q in range(nd):
                    tmp[m] = 48 + ae % 10
                    ae //= 10
                    m += 1
                tmp[m] = 45 if e < 0 else 43
                m += 1
                tmp[m] = 101  # e
                m += 1
                for q in range(digits - 1):
                    tmp[m] = 48 + mant % 10
                    mant //= 10
                    m += 1
                    if q == digits - 2:
                        tmp[m] = 46  # .
                        m += 1
                tmp[m] = 48 + mant % 10
                m += 1
                if x < 0 or (x == 0.0 and math.copysign(1.0, x) < 0):
                    tmp[m] = 45
                    m += 1
            start = base + j * (w + 1)
            pad = w + 1 - m
            for q in range(pad):
                out[start + q] = 32
            for q in range(m):
                out[start + pad + q] = tmp[m - 1 - q]
        out[base + row - 1] = 10


def format_block(values: np.ndarray, digits: int = DIGITS) -> bytes:
    """The text rows of ``values`` (n, k), as :func:`format_rows` lays them out."""
    values = np.ascontiguousarray(values, dtype=np.float64)
    n, k = values.shape
    out = np.empty(n * (k * (field_width(digits) + 1) + 1), dtype=np.uint8)
    format_rows(values, digits, POW10, out)
    return out.tobytes()


def header_line(labels: Iterable[str], digits: int = DIGITS) -> bytes:
    """The label line, each label right-aligned over its column (a label wider than the field widens
    only the header line)."""
    w = field_width(digits)
    return ("".join(" " + lab.rjust(w) for lab in labels) + "\n").encode("ascii")


def column_labels(quantities: Iterable[str], system: str) -> list:
    """One word per column (splash splits the header on spaces), its units in brackets with no spaces:
    ``pressure[code]``, ``temperature[K]``, ``sound_speed[cm/s]``."""
    out = []
    for q in quantities:
        dim = QUANTITY_DIMENSIONS.get(q, "dimensionless")
        if dim == "temperature":
            unit = "K"
        elif dim == "dimensionless":
            unit = ""
        elif system == "cgs":
            unit = {"pressure": "dyn/cm^2", "velocity": "cm/s", "density": "g/cm^3"}.get(dim, "cgs")
        else:
            unit = "code"
        out.append(LABELS.get(q, q) + (f"[{unit}]" if unit else ""))
    return out


class SplashWriter:
    """``DUMP.cols`` for splash, written row block by row block in file order:
    ``with SplashWriter(path, dump, quantities) as w: w.write(result, index)`` (chunks in file order,
    as :meth:`phantomeos_cli.pipeline.Plan.results` yields them); rows no chunk gave are NaN."""

    def __init__(self, path, dump, quantities, *, system: str = "code", inputs=(), digits: int = DIGITS):
        from .native import NativeLayout

        if system not in ("code", "cgs"):
            raise ParameterError(f"--units {system!r}: choose code or cgs")
        src = Path(dump.path)
        layout = getattr(dump, "layout", None)
        if dump.format != "phantom" or not isinstance(layout, NativeLayout):
            raise OutputError(f"{src}: --format splash writes DUMP.cols for splash to read beside a native dump; "
                              f"this is {'an HDF5 file' if dump.format == 'hdf5' else 'not a native dump file'}: "
                              f"give the native dump, or use --format h5")
        if not 3 <= digits <= 15:
            raise ParameterError(f"digits={digits}: choose 3 to 15 significant digits")
        self.target = path
        self.path, self.src = Path(path), src
        self.inputs = [p for p in inputs if p is not None]
        self.quantities = list(quantities)
        self.system = system
        self.units = dump.units
        self.digits = digits
        self.n_rows = int(layout.n_particles)
        self.labels = column_labels(self.quantities, system)
        self.tags = dict(zip(self.quantities, self.labels))
        self.factors = np.array([self._factor(q) for q in self.quantities], dtype=np.float64)
        self._header = header_line(self.labels, digits)
        self.row_bytes = len(self.quantities) * (field_width(digits) + 1) + 1
        self.size = len(self._header) + self.n_rows * self.row_bytes
        self.next_row = 0
        self._fh = None
        self.warnings = []
        if len(layout.mpi_blocks) > 1:
            self.warnings.append(MPI_WARNING.format(name=src.name, n=len(layout.mpi_blocks)))

    def _factor(self, q: str) -> float:
        dim = QUANTITY_DIMENSIONS.get(q, "dimensionless")
        if self.system == "cgs" and dim not in ("temperature", "dimensionless"):
            return float(self.units.cgs_factor(dim))
        return 1.0

    def __enter__(self) -> SplashWriter:
        check_free_space(self.path, self.size)
        self._atomic = atomic_output(self.target, [self.src] + self.inputs)
        tmp = self._atomic.__enter__()
        try:
            self._fh = open(tmp, "wb", buffering=0)
            reserve_space(self._fh.fileno(), self.size, self.path)
            self._fh.write(self._header)
        except BaseException as exc:
            import sys

            if self._fh is not None:
                self._fh.close()
            if isinstance(exc, OSError):
                try:
                    raise self._oserror(exc) from None
                except OutputError:
                    self._atomic.__exit__(*sys.exc_info())
                    raise
            self._atomic.__exit__(*sys.exc_info())
            raise
        return self

    def _oserror(self, exc: OSError) -> OutputError:
        return OutputError(f"{self.path}: cannot write ({exc.strerror or exc}); check the free space, or choose "
                           f"another -o")

    def _emit(self, values: np.ndarray) -> None:
        for a in range(0, values.shape[0], BLOCK_ROWS):
            self._fh.write(format_block(values[a:a + BLOCK_ROWS], self.digits))
        self.next_row += values.shape[0]

    def _fill_to(self, stop: int) -> None:
        """NaN rows up to (not including) file row ``stop``."""
        while self.next_row < stop:
            n = min(BLOCK_ROWS, stop - self.next_row)
            self._emit(np.full((n, len(self.quantities)), np.nan))

    def write(self, result: EOSResult, index: ArrayLike) -> None:
        """One chunk's values at their 1-based dump positions ``index`` (ascending, after every row
        written so far)."""
        rows = np.asarray(index, dtype=np.int64) - 1
        if rows.size == 0:
            return
        if rows[0] < self.next_row or rows[-1] >= self.n_rows or np.any(np.diff(rows) <= 0):
            raise OutputError(f"{self.src}: result rows out of file order for the splash sidecar (internal error)")
        try:
            self._fill_to(int(rows[0]))
            span = np.full((int(rows[-1]) + 1 - self.next_row, len(self.quantities)), np.nan)
            for j, q in enumerate(self.quantities):
                span[rows - self.next_row, j] = np.asarray(result[q], dtype=np.float64) * self.factors[j]
            self._emit(span)
            raise_if_stopped()
        except OSError as exc:
            raise self._oserror(exc) from None

    def __exit__(self, etype, exc, tb) -> bool:
        import sys

        if etype is None:
            try:
                self._fill_to(self.n_rows)
                if self._fh.tell() != self.size:
                    raise OutputError(f"{self.path}: wrote {self._fh.tell()} bytes, expected {self.size} "
                                      f"(internal error, please report)")
                self._fh.close()
            except BaseException as e:
                try:
                    self._fh.close()
                except OSError:
                    pass
                try:
                    if isinstance(e, OSError):
                        raise self._oserror(e) from None
                    raise
                except BaseException:
                    self._atomic.__exit__(*sys.exc_info())
                    raise
            self._atomic.__exit__(None, None, None)
            return False
        try:
            self._fh.close()
        except OSError:
            pass
        self._atomic.__exit__(etype, exc, tb)
        return False


def write_splash(dr: phantomeos_cli.pipeline.DumpResult, out_path: str | os.PathLike | None = None, *,
                 system: str = "code", digits: int = DIGITS) -> Path:
    """Write a DumpResult's columns as ``DUMP.cols`` beside its native dump (or ``out_path``)."""
    from .write_h5 import output_path_for

    target = output_path_for(dr.dump.path, out_path, False, SPLASH_SUFFIX)
    with SplashWriter(target, dr.dump, list(dr.result), system=system, digits=digits,
                      inputs=[getattr(dr, "infile_path", None)]) as w:
        w.write(dr.result, dr.index)
    return target
