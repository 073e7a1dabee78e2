"""Phantom's native (Fortran unformatted, tagged) dump format: a map of the file, a lazy reader.

The file is a sequence of Fortran records (4-byte length marker, data, the same marker):

1. capture pattern ``i1, r1, i2, iversion, i3`` (default int, default real, 3 default ints;
   i1 = 60769, i2 = 60878 = r1, i3 = 690706): its length gives the default int and real sizes;
2. the file identifier (100 characters);
3. the header: for each of 8 types (default int, int*1, int*2, int*4, int*8, default real,
   real*4, real*8) a record with the count, then (if > 0) a record of 16-character tags and one of
   values;
4. the number of array blocks (narraylengths x MPI blocks); for each block a record with its
   length (int*8) and 8 int*4 counts per type; then, block by block and type by type, a tag record
   and a data record per array.  Block 1 holds the particles, block 2 the sinks, blocks 3-4 (MHD,
   ...) more per-particle arrays.

:func:`scan` records where every array's data starts without reading it, so :func:`read_native`
reads only the arrays that are asked for (with ``numpy.fromfile``), and
:mod:`phantomeos_cli.output_phantom` can copy a dump and add arrays to it.  Names follow sarracen
(duplicated tags get ``_2``, ``_3``, ...) and, as sarracen does, particles with h <= 0 are
dropped; tests check the result equals sarracen's on every reference dump.  Files split in several
MPI blocks are left to sarracen (:class:`NotHandled`).
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import DumpReadError
from ..units import Units
from .dump import Dump, LazyColumns, canonical_header, check_header

CAPTURE_I1, CAPTURE_I2, CAPTURE_I3 = 60769, 60878, 690706
#: default int / default real sizes from the capture-pattern record length (4 ints + 1 real)
_SIZES_FROM_LENGTH = {24: (4, 8), 20: (4, 4), 40: (8, 8), 36: (8, 4)}
LENTAG = 16
LENID = 100


class NotHandled(Exception):
    """A valid layout this reader does not handle (e.g. several MPI blocks): use sarracen."""


@dataclass
class ArrayRecord:
    tag: str  # name, made unique as sarracen makes it
    raw_tag: str  # the 16-character tag as written
    dtype: np.dtype
    n: int
    offset: int  # byte offset of the data (after the leading marker)
    type_slot: int  # 0..7, position in the 8 dump types


@dataclass
class Block:
    n: int
    nums: np.ndarray  # (8,) int32 counts per type
    header_offset: int  # offset of the block-header record's leading marker
    arrays: list = field(default_factory=list)
    end: int = 0  # offset just after the last record of this block


@dataclass
class NativeLayout:
    path: Path
    endian: str
    def_int: np.dtype
    def_real: np.dtype
    iversion: int
    file_identifier: str
    header: dict
    nblocks_offset: int
    blocks: list
    size: int

    @property
    def types(self) -> list:
        return _types(self.endian, self.def_int, self.def_real)


def _types(endian, def_int, def_real) -> list:
    base = [def_int, np.dtype("i1"), np.dtype("i2"), np.dtype("i4"), np.dtype("i8"), def_real,
            np.dtype("f4"), np.dtype("f8")]
    return [d.newbyteorder(endian) for d in base]


class _Cursor:
    def __init__(self, fh, size: int, endian: str):
        self.fh, self.size, self.endian = fh, size, endian

    def record(self, read: bool = True):
        """(offset of data, length, bytes or None); checks both markers."""
        start = self.fh.tell()
        head = self.fh.read(4)
        if len(head) < 4:
            raise EOFError(f"file ends at byte {start} where a record was expected")
        length = int(np.frombuffer(head, dtype=self.endian + "i4")[0])
        if length < 0 or start + 8 + length > self.size:
            raise EOFError(f"record at byte {start} claims {length} bytes; the file has {self.size}")
        data = self.fh.read(length) if read else None
        if not read:
            self.fh.seek(length, os.SEEK_CUR)
        tail = self.fh.read(4)
        if tail != head:
            raise EOFError(f"record at byte {start}: the closing length marker does not match")
        return start + 4, length, data


def _unique(tag: str, seen: dict | set) -> str:
    if tag not in seen:
        return tag
    count, new = 1, tag
    while new in seen:
        count += 1
        new = f"{tag}_{count}"
    return new


def scan(path) -> NativeLayout:
    """Map a native dump: header values, and the type, length and offset of every array."""
    path = Path(path)
    size = path.stat().st_size
    with open(path, "rb") as fh:
        head = fh.read(4)
        endian = None
        for e in ("<", ">"):
            if int(np.frombuffer(head, dtype=e + "i4")[0]) in _SIZES_FROM_LENGTH:
                endian = e
                break
        if endian is None:
            raise DumpReadError(f"{path}: not a Phantom dump (no capture pattern at the start); "
                                f"give a native Phantom dump or its phantom2hdf5 .h5 twin")
        fh.seek(0)
        cur = _Cursor(fh, size, endian)
        _, length, data = cur.record()
        isz, rsz = _SIZES_FROM_LENGTH[length]
        def_int = np.dtype(f"i{isz}").newbyteorder(endian)
        def_real = np.dtype(f"f{rsz}").newbyteorder(endian)
        i1 = int(np.frombuffer(data, def_int, 1, 0)[0])
        r1 = float(np.frombuffer(data, def_real, 1, isz)[0])
        i2, iversion, i3 = (int(v) for v in np.frombuffer(data, def_int, 3, isz + rsz))
        if (i1, i2, i3) != (CAPTURE_I1, CAPTURE_I2, CAPTURE_I3) or r1 != float(i2):
            raise DumpReadError(f"{path}: not a Phantom dump (capture pattern mismatch); "
                                f"give a native Phantom dump or its phantom2hdf5 .h5 twin")
        _, _, data = cur.record()
        file_identifier = data.decode("ascii", errors="replace").strip()
        types = _types(endian, def_int, def_real)
        keys, values = [], []
        for dt in types:
            off, _, data = cur.record()
            nvars = int(np.frombuffer(data, endian + "i4", 1)[0])
            if nvars > 0:
                # check the lengths before using nvars: a corrupt count (or records out of step)
                # must not become a list of billions of tags
                toff, tlen, tags = cur.record()
                if tlen != LENTAG * nvars:
                    raise ValueError(f"header record at byte {off - 4} counts {nvars} values but the tag "
                                     f"record after it has {tlen} bytes, not {LENTAG} x {nvars}")
                voff, vlen, vals = cur.record()
                if vlen != nvars * dt.itemsize:
                    raise ValueError(f"header record at byte {voff - 4} has {vlen} bytes, expected "
                                     f"{nvars} values x {dt.itemsize}")
                keys += [tags[i:i + LENTAG].decode("ascii", errors="replace").strip()
                         for i in range(0, LENTAG * nvars, LENTAG)]
                values += list(np.frombuffer(vals, dt, nvars))
        header, seen = {}, {}
        for k, v in zip(keys, values):  # repeated tags -> tag, tag_2, tag_3 ... (as sarracen names them)
            seen[k] = seen.get(k, 0) + 1
            header[k if seen[k] == 1 else f"{k}_{seen[k]}"] = v
        nblocks_offset = fh.tell()
        _, _, data = cur.record()
        nblocks = int(np.frombuffer(data, endian + "i4", 1)[0])
        mpi = int(header.get("nblocks", 1))
        if mpi != 1:
            raise NotHandled(f"{mpi} MPI blocks")
        blocks = []
        for _ in range(nblocks):
            off = fh.tell()
            _, length, data = cur.record()
            if length != 8 + 4 * 8:
                raise EOFError(f"block header at byte {off} has {length} bytes, expected 40")
            n = int(np.frombuffer(data, endian + "i8", 1)[0])
            nums = np.frombuffer(data, endian + "i4", 8, 8).astype(np.int64)
            blocks.append(Block(n=n, nums=nums, header_offset=off))
        particle_names: set = set()
        for ib, blk in enumerate(blocks):
            names = set() if ib == 1 else particle_names
            for slot, dt in enumerate(types):
                for _ in range(int(blk.nums[slot])):
                    _, _, tagb = cur.record()
                    raw = tagb.decode("ascii", errors="replace").strip()
                    doff, length, _ = cur.record(read=False)
                    if length != blk.n * dt.itemsize:
                        raise EOFError(f"array '{raw}' has {length} bytes, expected {blk.n} x {dt.itemsize}")
                    tag = _unique(raw, names)
                    names.add(tag)
                    blk.arrays.append(ArrayRecord(tag=tag, raw_tag=raw, dtype=dt, n=blk.n, offset=doff,
                                                  type_slot=slot))
            blk.end = fh.tell()
        if blocks:
            npart = blocks[0].n
            for ib, blk in enumerate(blocks):
                if ib != 1 and blk.arrays and blk.n != npart:
                    raise NotHandled(f"block {ib + 1} has {blk.n} rows, particles {npart}")
    return NativeLayout(path=path, endian=endian, def_int=def_int, def_real=def_real, iversion=iversion,
                        file_identifier=file_identifier, header=header, nblocks_offset=nblocks_offset,
                        blocks=blocks, size=size)


def read_array(layout: NativeLayout, rec: ArrayRecord) -> np.ndarray:
    """One array, native byte order."""
    arr = np.fromfile(layout.path, dtype=rec.dtype, count=rec.n, offset=rec.offset)
    if arr.shape[0] != rec.n:
        raise DumpReadError(f"{layout.path}: array '{rec.tag}' is truncated")
    return arr.astype(rec.dtype.newbyteorder("="), copy=False)


def particle_records(layout: NativeLayout) -> dict:
    return {r.tag: r for ib, b in enumerate(layout.blocks) if ib != 1 for r in b.arrays}


def sink_records(layout: NativeLayout) -> dict:
    return {r.tag: r for r in layout.blocks[1].arrays} if len(layout.blocks) > 1 else {}


def read_native(path, columns=None):
    """A native dump as a :class:`~phantomeos_cli.reader.Dump` whose columns are read on demand.

    Reads the header, ``h`` (to drop h <= 0 particles) and the sinks now; every other array when
    first used.  Raises :class:`NotHandled` for layouts left to sarracen."""

    path = Path(path)
    try:
        layout = scan(path)
    except DumpReadError:
        raise
    except (EOFError, ValueError, IndexError, UnicodeError) as exc:
        raise DumpReadError(f"{path}: cannot read as a Phantom dump, the file may be truncated or corrupt "
                            f"({exc})") from None
    except OSError as exc:
        raise DumpReadError(f"{path}: cannot read ({exc.strerror or exc})") from None
    recs = particle_records(layout)
    params = dict(layout.header)
    params["file_identifier"] = layout.file_identifier
    params["iversion"] = np.int64(layout.iversion) if layout.def_int.itemsize == 8 else np.int32(layout.iversion)
    npart = layout.blocks[0].n if layout.blocks else 0
    keep = None
    index = np.arange(1, npart + 1, dtype=np.int64)
    h_active = None
    if "h" in recs:
        h = read_array(layout, recs["h"])
        active = h > 0
        if not active.all():
            keep = np.flatnonzero(active)
            index = keep.astype(np.int64) + 1
            h_active = h[keep]
        else:
            h_active = h

    def loader(rec):
        def load():
            arr = read_array(layout, rec)
            return arr if keep is None else arr[keep]
        return load

    loaders = {tag: loader(rec) for tag, rec in recs.items()}
    if h_active is not None:
        loaders["h"] = lambda: h_active
    # the per-particle mass column sarracen adds, computed only when used
    if "itype" in recs:
        itype = read_array(layout, recs["itype"])
        itype = itype if keep is None else itype[keep]
        loaders["itype"] = lambda: itype
        multi = np.unique(itype).size > 1
    else:
        multi = False
    if not multi and "apr_level" not in recs and "massoftype" in params:
        params["mass"] = params["massoftype"]  # sarracen's global mass for single-type dumps
    header = canonical_header(params)
    check_header(path, header)
    mot = np.asarray(header["massoftype"], dtype=np.float64)
    if multi:
        loaders["mass"] = lambda: mot[np.asarray(itype, np.int64) - 1]
    elif "apr_level" in recs:
        apr = loaders["apr_level"]
        loaders["mass"] = lambda: mot[0] / (np.float64(2) ** (np.asarray(apr(), np.float64) - 1))
    sinks = {tag: read_array(layout, rec) for tag, rec in sink_records(layout).items()}
    if sinks and len(layout.blocks) > 1 and layout.blocks[1].n == 0:
        sinks = {}
    cols = LazyColumns(loaders)
    for name in columns or ():
        if name in cols:
            cols[name]
    return Dump(path=path, format="phantom", header=header, units=Units.from_header(header), columns=cols,
                index=index, sinks=sinks)
