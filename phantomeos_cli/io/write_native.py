"""Writing recomputed EOS columns into a copy of the native dump (``--format phantom``).

The output (``DUMP.eos`` beside the dump by default) is the input file byte for byte (header,
every array, the sinks) with new real*8 particle arrays appended to the particle block, so splash,
sarracen and Phantom's own readers show them next to the original ones:

* names: Phantom's own labels where Phantom writes them (``pressure``, ``temperature``, ``mu``,
  ``gamma``) and ``cs`` for the sound speed (Phantom's label, 'sound speed', has a space and is
  never written to dumps).  If the dump already holds an array of that name (Phantom stores
  ``pressure``/``temperature`` for some EOS) the new one is called ``<name>_eos`` and the stored one
  is left as it is.
* values: code units (T in K), as Phantom writes them; one per particle of the dump, in file
  order, NaN where no EOS value exists (dust and sink-block particles, accreted particles with
  h <= 0, Phantom fatal cases already NaN in the result).
* only the block-1 count of real*8 arrays changes in the file; nothing else is rewritten.

Only native inputs can be copied this way (an HDF5 twin has no native layout to extend).
"""
from __future__ import annotations

import os
import shutil
from pathlib import Path

import numpy as np

from ..errors import OutputError, ParameterError
from .atomic import atomic_output
from .native import NotHandled, scan

#: result quantity -> array tag in the output dump
PHANTOM_TAGS = {"pressure": "pressure", "sound_speed": "cs", "temperature": "temperature", "mu": "mu",
                "gamma": "gamma"}
REAL8_SLOT = 7


def tags_for(dr, existing) -> dict:
    """{quantity: tag} for the quantities in ``dr.result``, avoiding tags already in the dump."""
    out = {}
    for q in dr.result:
        tag = PHANTOM_TAGS.get(q, q)
        if tag in existing:
            tag = tag + "_eos"
        if len(tag) > 16:
            raise OutputError(f"array name {tag!r} is longer than Phantom's 16-character tags")
        out[q] = tag
    return out


def _copy_range(src, dst, start: int, stop: int, chunk: int = 1 << 24) -> None:
    src.seek(start)
    left = stop - start
    while left > 0:
        buf = src.read(min(chunk, left))
        if not buf:
            raise OutputError(f"{src.name}: file ended early while copying")
        dst.write(buf)
        left -= len(buf)


def _record(fh, payload: bytes, endian: str) -> None:
    marker = np.array([len(payload)], dtype=endian + "i4").tobytes()
    fh.write(marker)
    fh.write(payload)
    fh.write(marker)


def write_phantom_dump(dr, out_path, *, system: str = "code") -> tuple[Path, dict]:
    """Write the dump of ``dr`` plus its recomputed columns to ``out_path`` (atomically: a temporary
    file in the same folder, then a rename).  Returns (path, {quantity: tag written})."""
    if system != "code":
        raise ParameterError("--format phantom writes code units (T in K), as Phantom's dumps hold them; "
                              "drop --units cgs, or use --format h5 for cgs columns")
    src_path = Path(dr.dump.path)
    if dr.dump.format != "phantom":
        raise OutputError(f"{src_path}: --format phantom copies a native dump and adds columns; this is an "
                              f"HDF5 file: give the native dump, or use --format h5")
    try:
        layout = scan(src_path)
    except NotHandled as exc:
        raise OutputError(f"{src_path}: --format phantom cannot extend this layout ({exc}); use --format h5") from None
    except EOFError as exc:
        raise OutputError(f"{src_path}: cannot map the dump ({exc})") from None
    if not layout.blocks:
        raise OutputError(f"{src_path}: the dump has no particle block")
    block = layout.blocks[0]
    npart = block.n
    existing = {r.raw_tag for r in block.arrays} | {r.tag for r in block.arrays}
    for b in layout.blocks[2:]:
        existing |= {r.raw_tag for r in b.arrays}
    tags = tags_for(dr, existing)
    rows = np.asarray(dr.index, dtype=np.int64) - 1
    if rows.size and (rows.min() < 0 or rows.max() >= npart):
        raise OutputError(f"{src_path}: result rows do not match the dump's {npart} particles")
    f8 = np.dtype(layout.endian + "f8")

    out_path = Path(out_path)
    with atomic_output(out_path, [src_path, getattr(dr, "infile_path", None)]) as tmp:
        with open(src_path, "rb") as src, open(tmp, "wb") as dst:
            _copy_range(src, dst, 0, block.header_offset)
            nums = block.nums.astype(np.int64).copy()
            nums[REAL8_SLOT] += len(tags)
            payload = (np.array([npart], dtype=layout.endian + "i8").tobytes()
                       + nums.astype(layout.endian + "i4").tobytes())
            _record(dst, payload, layout.endian)
            _copy_range(src, dst, block.header_offset + 8 + 40, block.end)
            for q, tag in tags.items():
                col = np.full(npart, np.nan)
                col[rows] = np.asarray(dr.result[q], dtype=np.float64)
                _record(dst, tag.ljust(16).encode("ascii"), layout.endian)
                _record(dst, col.astype(f8).tobytes(), layout.endian)
            _copy_range(src, dst, block.end, layout.size)
    try:
        shutil.copymode(src_path, out_path)
        os.chmod(out_path, os.stat(out_path).st_mode | 0o200)  # a read-only input gives a writable copy
    except OSError:
        pass
    return out_path, tags
