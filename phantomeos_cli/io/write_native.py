"""Writing recomputed EOS columns into a copy of the native dump (``--format phantom``).

The output (``DUMP.eos`` beside the dump by default) is the input file byte for byte (header,
every array, the sinks) with new real*8 particle arrays added to the particle arrays of every MPI
block, so splash, sarracen and Phantom's own readers show them next to the original ones:

* names: Phantom's own array tags (``pressure``, ``temperature``, ``mu``, ``gamma``, and ``csound``
  for the sound speed, the tag Phantom gives the gas sound speed in dust-growth dumps), which splash
  knows and labels with units ("sound speed [cm/s]"; earlier copies used ``cs``, which
  splash shows without units).  If the dump already holds an array of that name (Phantom stores
  ``pressure``/``temperature`` for some EOS, ``csound`` with dust growth) the new one is called
  ``<name>_eos`` and the stored one is left as it is.
* values: code units (T in K), as Phantom writes them; one per particle of the dump, in file
  order, NaN where no EOS value exists (dust and sink-block particles, accreted particles with
  h <= 0, Phantom fatal cases already NaN in the result).
* only each MPI block's real*8 count in its particle block header changes; nothing else is
  rewritten.  Records longer than gfortran's subrecord limit are written as subrecords, as
  gfortran writes them.  Bytes after the input's last record are not copied.

The output's layout is known before any value is computed (every size is in the input's map), so
:class:`NativeWriter` lays the file out first (copies of the input's bytes, the new records'
markers and tags) and then writes each chunk's values straight to their place: memory is bounded
by the chunk.  Only native inputs can be copied this way (an HDF5 twin has no native layout).
"""
from __future__ import annotations

import os
from collections.abc import Container, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from ..errors import OutputError, ParameterError
from ..quantities import phantom_tags
from .atomic import atomic_output, check_free_space, raise_if_stopped, reserve_space
from .native import MAX_SUBRECORD, PARTICLE_KINDS, NativeLayout

if TYPE_CHECKING:
    # DumpResult lives in phantomeos_cli.pipeline, which imports this module: named in full from the
    # package root, so that not even this type-checking-only import closes a cycle (tests/test_layout.py)
    import phantomeos_cli

    from ..api import EOSResult

REAL8_SLOT = 7
COPY_CHUNK = 1 << 24


def tags_for(quantities: Iterable[str], existing: Container[str]) -> dict:
    """{quantity: tag} for ``quantities``, avoiding tags already in the dump."""
    out = {}
    for q in quantities:
        tag = phantom_tags().get(q, q)
        if tag in existing:
            tag = tag + "_eos"
        if len(tag) > 16:
            raise OutputError(f"array name {tag!r} is longer than Phantom's 16-character tags")
        out[q] = tag
    return out


def _marker(n: int, endian: str) -> bytes:
    return np.array([n], dtype=endian + "i4").tobytes()


def record_bytes(payload_len: int) -> int:
    """Bytes a record of ``payload_len`` data bytes takes on disk, subrecord markers included."""
    nsub = max(1, -(-payload_len // MAX_SUBRECORD))
    return payload_len + 8 * nsub


def _record_markers(fh, at: int, payload_len: int, endian: str) -> list:
    """Write the markers of a record of ``payload_len`` bytes starting at offset ``at`` (gfortran's
    subrecords: leading marker negative when another follows, trailing negative when one came
    before); returns the data segments [(offset, nbytes), ...]."""
    segs = []
    left, pos, first = payload_len, at, True
    while True:
        n = min(left, MAX_SUBRECORD)
        more = left > n
        fh.seek(pos)
        fh.write(_marker(-n if more else n, endian))
        fh.seek(pos + 4 + n)
        fh.write(_marker(n if first else -n, endian))
        segs.append((pos + 4, n))
        pos += n + 8
        left -= n
        first = False
        if not more:
            return segs


def _write_record(fh, at: int, payload: bytes, endian: str) -> int:
    """A whole small record (tags, block headers) at ``at``; returns the offset after it."""
    segs = _record_markers(fh, at, len(payload), endian)
    done = 0
    for off, n in segs:
        fh.seek(off)
        fh.write(payload[done:done + n])
        done += n
    return segs[-1][0] + segs[-1][1] + 4


def _write_segments(fh, segs, start: int, data: bytes) -> None:
    """``data`` at byte ``start`` of a record's payload (its subrecord ``segs``)."""
    pos, stop = 0, start + len(data)
    for off, n in segs:
        a, b = max(start, pos), min(stop, pos + n)
        if a < b:
            fh.seek(off + (a - pos))
            fh.write(data[a - start:b - start])
        pos += n
        if pos >= stop:
            break


@dataclass
class _Piece:
    """Where the rows [row0, row0 + n) of one new array live: the data segments of its record."""

    row0: int
    n: int
    segments: list


class NativeWriter:
    """A native-dump copy with new arrays, written chunk by chunk (see the module docstring)."""

    def __init__(self, path, dump, quantities, *, system: str = "code", inputs=()):
        if system != "code":
            raise ParameterError("--format phantom writes code units (T in K), as Phantom's dumps hold them; "
                                 "drop --units cgs, or use --format h5 for cgs columns")
        src = Path(dump.path)
        layout = getattr(dump, "layout", None)
        if dump.format != "phantom" or not isinstance(layout, NativeLayout):
            raise OutputError(f"{src}: --format phantom copies a native dump and adds columns; this is "
                              f"{'an HDF5 file' if dump.format == 'hdf5' else 'not a native dump read from a file'}: "
                              f"give the native dump, or use --format h5")
        if not layout.mpi_blocks:
            raise OutputError(f"{src}: the dump has no particle block")
        self.target = path  # as given: a trailing "/" (a folder) is refused, not dropped
        self.path, self.src, self.layout = Path(path), src, layout
        self.inputs = [p for p in inputs if p is not None]
        existing = set()
        for b in layout.mpi_blocks:
            for k in b.kinds:
                if k.kind in PARTICLE_KINDS:
                    existing |= {r.raw_tag for r in k.arrays} | {r.tag for r in k.arrays}
        self.tags = tags_for(quantities, existing)
        self._pieces: dict = {q: [] for q in self.tags}
        self._copies: list = []  # (src offset, length, dst offset)
        self._headers: list = []  # (dst offset, payload) of rewritten block headers
        self._new: list = []  # (dst offset, quantity, n rows, row0)
        self._plan()

    def _plan(self) -> None:
        """Lay the output out: which input bytes go where, where each new record sits."""
        lay = self.layout
        e = lay.endian
        dst = 0
        src = 0
        row0 = 0
        for b in lay.mpi_blocks:
            hydro = b.kinds[0]
            # everything up to this block's particle block header, unchanged
            self._copies.append((src, hydro.header_offset - src, dst))
            dst += hydro.header_offset - src
            nums = hydro.nums.astype(np.int64).copy()
            nums[REAL8_SLOT] += len(self.tags)
            payload = np.array([hydro.n], dtype=e + "i8").tobytes() + nums.astype(e + "i4").tobytes()
            self._headers.append((dst, payload))
            dst += record_bytes(len(payload))
            src = hydro.header_offset + 8 + 40
            # the rest of this block's headers and its particle arrays, unchanged
            self._copies.append((src, hydro.end - src, dst))
            dst += hydro.end - src
            src = hydro.end
            for q in self.tags:
                self._new.append((dst, q, hydro.n, row0))
                dst += record_bytes(16) + record_bytes(8 * hydro.n)
            row0 += b.n_particles
        self._copies.append((src, lay.end - src, dst))  # the last sinks/MHD blocks; no trailing bytes
        dst += lay.end - src
        self.size = dst

    def __enter__(self) -> NativeWriter:
        check_free_space(self.path, self.size)
        self._atomic = atomic_output(self.target, [self.src] + self.inputs)
        tmp = self._atomic.__enter__()
        try:
            self._fh = open(tmp, "r+b")
            self._lay_out()
        except BaseException:
            import sys

            try:
                self._fh.close()
            except Exception:  # noqa: BLE001
                pass
            self._atomic.__exit__(*sys.exc_info())
            raise
        return self

    def _lay_out(self) -> None:
        e = self.layout.endian
        fh = self._fh
        # the whole size at once: a disk too small fails here, in one line (sparse where it cannot be reserved)
        if not reserve_space(fh.fileno(), self.size, self.path):
            try:
                fh.truncate(self.size)
            except OSError as exc:
                raise OutputError(f"{self.path}: cannot write ({exc.strerror or exc}); check the free space, or "
                                  f"choose another -o") from None
        try:
            with open(self.src, "rb") as src:
                for s_off, length, d_off in self._copies:
                    src.seek(s_off)
                    fh.seek(d_off)
                    left = length
                    while left > 0:
                        buf = src.read(min(COPY_CHUNK, left))
                        if not buf:
                            raise OutputError(f"{self.src}: file ended early while copying (changed since it "
                                              f"was read?)")
                        fh.write(buf)
                        left -= len(buf)
            for d_off, payload in self._headers:
                _write_record(fh, d_off, payload, e)
            nan = np.full(min(1 << 16, max(n for _, _, n, _ in self._new) if self._new else 1), np.nan,
                          dtype=e + "f8").tobytes()
            for d_off, q, n, row0 in self._new:
                at = _write_record(fh, d_off, self.tags[q].ljust(16).encode("ascii"), e)
                segs = _record_markers(fh, at, 8 * n, e)
                self._pieces[q].append(_Piece(row0, n, segs))
                # NaN everywhere first: rows the EOS gives no value (dust, h <= 0) stay NaN
                for a in range(0, n, len(nan) // 8):
                    b = min(n, a + len(nan) // 8)
                    _write_segments(fh, segs, 8 * a, nan[: 8 * (b - a)])
        except OSError as exc:
            raise OutputError(f"{self.path}: cannot write ({exc.strerror or exc}); check the free space, or choose "
                              f"another -o") from None

    def write(self, result: EOSResult, index: ArrayLike) -> None:
        """Place one chunk's values (rows given by their 1-based dump positions ``index``)."""
        rows = np.asarray(index, dtype=np.int64) - 1
        if rows.size == 0:
            return
        if rows.min() < 0 or rows.max() >= self.layout.n_particles:
            raise OutputError(f"{self.src}: result rows do not match the dump's {self.layout.n_particles} particles")
        f8 = np.dtype(self.layout.endian + "f8")
        lo, hi = int(rows.min()), int(rows.max()) + 1
        try:
            for q, pieces in self._pieces.items():
                span = np.full(hi - lo, np.nan, dtype=f8)
                span[rows - lo] = result[q]
                for p in pieces:
                    a, b = max(lo, p.row0), min(hi, p.row0 + p.n)
                    if a < b:
                        _write_segments(self._fh, p.segments, 8 * (a - p.row0), span[a - lo:b - lo].tobytes())
            raise_if_stopped()
        except OSError as exc:
            raise OutputError(f"{self.path}: cannot write ({exc.strerror or exc}); check the free space, or choose "
                              f"another -o") from None

    def __exit__(self, etype, exc, tb) -> bool:
        err = None
        try:
            self._fh.close()
        except OSError as e:
            err = e
        if etype is None and err is not None:
            import sys

            try:
                raise OutputError(f"{self.path}: cannot write ({err.strerror or err}); check the free space") from None
            except OutputError:
                self._atomic.__exit__(*sys.exc_info())
                raise
        self._atomic.__exit__(etype, exc, tb)
        if etype is None:
            try:
                os.chmod(self.path, (os.stat(self.src).st_mode & 0o777) | 0o200)  # a read-only input: writable copy
            except OSError:
                pass
        return False


def write_phantom_dump(dr: phantomeos_cli.pipeline.DumpResult, out_path: str | os.PathLike, *,
                       system: str = "code") -> tuple[Path, dict]:
    """Write the dump of ``dr`` plus its recomputed columns to ``out_path`` (atomically).  Returns
    (path, {quantity: tag written})."""
    with NativeWriter(out_path, dr.dump, list(dr.result), system=system,
                      inputs=[getattr(dr, "infile_path", None)]) as w:
        w.write(dr.result, dr.index)
    return Path(out_path), w.tags
