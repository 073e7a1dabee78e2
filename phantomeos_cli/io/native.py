"""Phantom's native (Fortran unformatted, tagged) dump format: a map of the file, a chunked reader.

The file is a sequence of Fortran records (length marker, data, the same marker):

1. capture pattern ``i1, r1, i2, iversion, i3`` (default int, default real, 3 default ints;
   i1 = 60769, i2 = 60878 = r1, i3 = 690706): its length gives the default int and real sizes;
2. the file identifier (100 characters);
3. the header: for each of 8 types (default int, int*1, int*2, int*4, int*8, default real,
   real*4, real*8) a record with the count, then (if > 0) a record of 16-character tags and one of
   values;
4. ``number`` = narraylengths x nblocks, where nblocks is the header's MPI block count (one per MPI
   rank that wrote the file; 1 for serial runs) and narraylengths the kinds of arrays (2, or 4 with
   MHD: particles, sinks, radiation, MHD);
5. for each MPI block in turn: narraylengths block-header records (the array length, int*8, and 8
   int*4 counts per type), then that block's arrays kind by kind, type by type, each a tag record and
   a data record.  Kinds 1, 3 and 4 are per-particle arrays of that rank's particles, kind 2 the
   sinks (every rank writes them; Phantom's read_dump keeps the last block's, as we do).

Records longer than gfortran's subrecord limit (2**31 - 9 bytes with 4-byte markers: float64 arrays
of more than 2.7e8 particles) are split into subrecords; a negative leading marker means another
subrecord follows, a negative trailing marker that one came before.  :func:`scan` maps every array's
data as a list of byte segments without reading it; :class:`NativeSource` reads any range of rows
of any column across MPI blocks and subrecords, so the chunked pipeline reads only what it needs.

Names follow sarracen (duplicated tags get ``_2``, ``_3``, ...).  Rows are the file's rows in file
order, MPI blocks one after another: ``index`` is the position in the file.  Files with bytes after
the last record are read, with a warning (the bytes are never copied).  The header's ``nparttot``
must equal the particles the blocks hold.
"""
from __future__ import annotations

import os
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import DumpReadError
from ..units import Units
from .dump import Dump, RowSource, canonical_header, check_header

CAPTURE_I1, CAPTURE_I2, CAPTURE_I3 = 60769, 60878, 690706
#: default int / default real sizes from the capture-pattern record length (4 ints + 1 real)
_SIZES_FROM_LENGTH = {24: (4, 8), 20: (4, 4), 40: (8, 8), 36: (8, 4)}
LENTAG = 16
LENID = 100
#: gfortran's largest subrecord with 4-byte markers (2 GiB - 9)
MAX_SUBRECORD = 2147483639
#: array kinds (narraylengths slots) holding one value per particle; kind 2 is the sinks
PARTICLE_KINDS = (1, 3, 4)
SINK_KIND = 2


class NotHandled(Exception):
    """A valid layout this reader does not handle: use sarracen."""


@dataclass
class ArrayRecord:
    tag: str  # name, made unique as sarracen makes it
    raw_tag: str  # the 16-character tag as written
    dtype: np.dtype
    n: int
    segments: tuple  # ((offset of data, nbytes), ...): one per subrecord
    type_slot: int  # 0..7, position in the 8 dump types
    tag_offset: int = 0  # offset of the tag record's leading marker

    @property
    def offset(self) -> int:
        return self.segments[0][0]

    @property
    def nbytes(self) -> int:
        return sum(n for _, n in self.segments)


@dataclass
class Block:
    """One kind of arrays (particles, sinks, ...) of one MPI block."""

    kind: int  # 1 particles, 2 sinks, 3 radiation, 4 MHD
    n: int
    nums: np.ndarray  # (8,) int counts per type
    header_offset: int  # offset of the block-header record's leading marker
    arrays: list = field(default_factory=list)
    start: int = 0  # offset of this kind's first array record
    end: int = 0  # offset just after its last record


@dataclass
class MPIBlock:
    """What one MPI rank wrote: its block headers and its arrays."""

    number: int  # 1-based
    header_offset: int  # offset of its first block-header record
    kinds: list  # of Block, in file order (kind 1, 2, ...)

    @property
    def n_particles(self) -> int:
        return self.kinds[0].n if self.kinds else 0

    @property
    def end(self) -> int:
        return self.kinds[-1].end if self.kinds else self.header_offset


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
    narraylengths: int
    mpi_blocks: list
    size: int
    end: int  # offset after the last record (size - end bytes trail it)

    @property
    def types(self) -> list:
        return _types(self.endian, self.def_int, self.def_real)

    @property
    def blocks(self) -> list:
        """Every kind of every MPI block, in file order."""
        return [k for b in self.mpi_blocks for k in b.kinds]

    @property
    def n_particles(self) -> int:
        return sum(b.n_particles for b in self.mpi_blocks)

    @property
    def trailing_bytes(self) -> int:
        return self.size - self.end


def _types(endian, def_int, def_real) -> list:
    base = [def_int, np.dtype("i1"), np.dtype("i2"), np.dtype("i4"), np.dtype("i8"), def_real,
            np.dtype("f4"), np.dtype("f8")]
    return [d.newbyteorder(endian) for d in base]


class _Cursor:
    def __init__(self, fh, size: int, endian: str):
        self.fh, self.size, self.endian = fh, size, endian

    def _marker(self, at: int) -> int:
        b = self.fh.read(4)
        if len(b) < 4:
            raise EOFError(f"file ends at byte {at} where a record marker was expected")
        return int(np.frombuffer(b, dtype=self.endian + "i4")[0])

    def record(self, read: bool = True):
        """(segments ((offset of data, nbytes), ...), total length, bytes or None) of the next
        record, following gfortran subrecords; checks every marker."""
        segments = []
        first = True
        while True:
            start = self.fh.tell()
            lead = self._marker(start)
            length = abs(lead)
            if lead == -(2 ** 31) or start + 8 + length > self.size:
                raise EOFError(f"record at byte {start} claims {length} bytes; the file has {self.size}")
            if read:
                self.fh.seek(length, os.SEEK_CUR)
            else:
                self.fh.seek(length, os.SEEK_CUR)
            tail = self._marker(start + 4 + length)
            # trailing marker: +length for the first subrecord, -length for later ones
            if abs(tail) != length or (tail < 0) == first and length:
                raise EOFError(f"record at byte {start}: the closing length marker does not match")
            segments.append((start + 4, length))
            first = False
            if lead >= 0:
                break
        total = sum(n for _, n in segments)
        data = None
        if read:
            end = self.fh.tell()
            parts = []
            for off, n in segments:
                self.fh.seek(off)
                parts.append(self.fh.read(n))
            self.fh.seek(end)
            data = b"".join(parts)
        return tuple(segments), total, data


def _unique(tag: str, seen: dict | set) -> str:
    if tag not in seen:
        return tag
    count, new = 1, tag
    while new in seen:
        count += 1
        new = f"{tag}_{count}"
    return new


def scan(path: str | os.PathLike) -> NativeLayout:
    """Map a native dump: header values, and the type, length and byte segments of every array of
    every MPI block."""
    path = Path(path)
    from .files import open_regular

    with open_regular(path) as fh:
        size = os.fstat(fh.fileno()).st_size
        head = fh.read(4)
        endian = None
        for e in ("<", ">"):
            if len(head) == 4 and int(np.frombuffer(head, dtype=e + "i4")[0]) in _SIZES_FROM_LENGTH:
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
            segs, _, data = cur.record()
            off = segs[0][0]
            if len(data) < 4:
                raise ValueError(f"header record at byte {off - 4} has {len(data)} bytes, expected a count")
            nvars = int(np.frombuffer(data, endian + "i4", 1)[0])
            if nvars > 0:
                # check the lengths before using nvars: a corrupt count (or records out of step)
                # must not become a list of billions of tags
                _, tlen, tags = cur.record()
                if tlen != LENTAG * nvars:
                    raise ValueError(f"header record at byte {off - 4} counts {nvars} values but the tag "
                                     f"record after it has {tlen} bytes, not {LENTAG} x {nvars}")
                vsegs, vlen, vals = cur.record()
                if vlen != nvars * dt.itemsize:
                    raise ValueError(f"header record at byte {vsegs[0][0] - 4} has {vlen} bytes, expected "
                                     f"{nvars} values x {dt.itemsize}")
                keys += [tags[i:i + LENTAG].decode("ascii", errors="replace").strip()
                         for i in range(0, LENTAG * nvars, LENTAG)]
                values += list(np.frombuffer(vals, dt, nvars))
        header, seen = {}, {}
        for k, v in zip(keys, values):  # repeated tags -> tag, tag_2, tag_3 ... (as sarracen names them)
            seen[k] = seen.get(k, 0) + 1
            header[k if seen[k] == 1 else f"{k}_{seen[k]}"] = v
        nblocks_offset = fh.tell()
        _, nlen, data = cur.record()
        if nlen < 4:
            raise ValueError(f"record at byte {nblocks_offset} should hold the number of array blocks")
        number = int(np.frombuffer(data, endian + "i4", 1)[0])
        try:
            nmpi = int(header.get("nblocks", 1))
        except (TypeError, ValueError, OverflowError):
            nmpi = 0
        if nmpi < 1 or number < 1 or number % nmpi or not 1 <= number // nmpi <= 4:
            raise ValueError(f"{number} array blocks for {nmpi} MPI block(s) (header nblocks): Phantom writes "
                             f"1 to 4 per MPI block")
        narraylengths = number // nmpi
        mpi_blocks = []
        for ib in range(nmpi):
            kinds = []
            first = fh.tell()
            for kind in range(1, narraylengths + 1):
                off = fh.tell()
                _, length, data = cur.record()
                if length != 8 + 4 * 8:
                    raise EOFError(f"block header at byte {off} has {length} bytes, expected 40")
                n = int(np.frombuffer(data, endian + "i8", 1)[0])
                nums = np.frombuffer(data, endian + "i4", 8, 8).astype(np.int64)
                if n < 0 or np.any(nums < 0) or nums.sum() > 10000:
                    raise ValueError(f"block header at byte {off} is corrupt (length {n}, counts {nums.tolist()})")
                kinds.append(Block(kind=kind, n=n, nums=nums, header_offset=off))
            names: set = set()
            for blk in kinds:
                blk.start = fh.tell()
                own = set() if blk.kind == SINK_KIND else names
                for slot, dt in enumerate(types):
                    for _ in range(int(blk.nums[slot])):
                        toff = fh.tell()
                        _, _, tagb = cur.record()
                        raw = tagb.decode("ascii", errors="replace").strip()
                        segs, length, _ = cur.record(read=False)
                        if length != blk.n * dt.itemsize:
                            raise EOFError(f"array '{raw}' of MPI block {ib + 1} has {length} bytes, expected "
                                           f"{blk.n} x {dt.itemsize}")
                        tag = _unique(raw, own)
                        own.add(tag)
                        blk.arrays.append(ArrayRecord(tag=tag, raw_tag=raw, dtype=dt, n=blk.n, segments=segs,
                                                      type_slot=slot, tag_offset=toff))
                blk.end = fh.tell()
            mpi_blocks.append(MPIBlock(number=ib + 1, header_offset=first, kinds=kinds))
        end = fh.tell()
    layout = NativeLayout(path=path, endian=endian, def_int=def_int, def_real=def_real, iversion=iversion,
                          file_identifier=file_identifier, header=header, nblocks_offset=nblocks_offset,
                          narraylengths=narraylengths, mpi_blocks=mpi_blocks, size=size, end=end)
    _check_consistent(layout)
    return layout


def _check_consistent(layout: NativeLayout) -> None:
    """Every MPI block holds the same particle arrays; per-particle kinds have the particle count;
    the header's particle count matches the blocks (Phantom's read_dump: 'npart wrong')."""
    ref = None
    for b in layout.mpi_blocks:
        npart = b.n_particles
        for k in b.kinds:
            if k.kind in PARTICLE_KINDS and k.arrays and k.n != npart:
                raise ValueError(f"MPI block {b.number}: {len(k.arrays)} arrays of kind {k.kind} have {k.n} rows, "
                                 f"its particles {npart}")
        if npart == 0:
            continue
        sig = [(r.tag, r.dtype.str) for k in b.kinds if k.kind in PARTICLE_KINDS for r in k.arrays]
        if ref is None:
            ref = (b.number, sig)
        elif sig != ref[1]:
            raise ValueError(f"MPI block {b.number} holds other particle arrays than block {ref[0]}")
    total = layout.n_particles
    for key in ("nparttot", "npart"):
        if key in layout.header:
            want = int(layout.header[key])
            if want != total:
                raise ValueError(f"the header says {key} = {want} but the {len(layout.mpi_blocks)} block(s) hold "
                                 f"{total} particles")
            break


def particle_columns(layout: NativeLayout) -> dict:
    """{name: [(first row, ArrayRecord), ...]}: each particle column as its pieces, one per MPI block
    holding particles, in file order."""
    out: dict = {}
    row = 0
    for b in layout.mpi_blocks:
        if b.n_particles == 0:
            continue
        for k in b.kinds:
            if k.kind in PARTICLE_KINDS:
                for r in k.arrays:
                    out.setdefault(r.tag, []).append((row, r))
        row += b.n_particles
    return out


def sink_records(layout: NativeLayout) -> dict:
    """{name: ArrayRecord} of the sinks: the last MPI block that holds sinks (read_dump reads the
    sink arrays of every block in turn, so the last one stays)."""
    found: dict = {}
    for b in layout.mpi_blocks:
        for k in b.kinds:
            if k.kind == SINK_KIND and k.arrays and k.n > 0:
                found = {r.tag: r for r in k.arrays}
    return found


def read_bytes(path: Path, segments: Iterable[tuple[int, int]], start: int, stop: int, out: memoryview) -> None:
    """Bytes [start, stop) of a record's data (its subrecord ``segments`` joined) into ``out``."""
    from .files import open_regular

    pos = 0
    with open_regular(path) as fh:
        for off, n in segments:
            a, b = max(start, pos), min(stop, pos + n)
            if a < b:
                fh.seek(off + (a - pos))
                got = fh.readinto(out[a - start:b - start])
                if got != b - a:
                    raise DumpReadError(f"{path}: file ended while reading (truncated since it was opened?)")
            pos += n
            if pos >= stop:
                break


def read_array(layout: NativeLayout, rec: ArrayRecord, start: int = 0, stop: int | None = None) -> np.ndarray:
    """Rows [start, stop) of one array record, native byte order."""
    stop = rec.n if stop is None else stop
    isz = rec.dtype.itemsize
    arr = np.empty(max(stop - start, 0), dtype=rec.dtype)
    if arr.size:
        read_bytes(layout.path, rec.segments, start * isz, stop * isz, memoryview(arr).cast("B"))
    return arr.astype(rec.dtype.newbyteorder("="), copy=False)


class NativeSource(RowSource):
    """Rows of a native dump read straight from the file: any range of any column, across MPI
    blocks and subrecords."""

    def __init__(self, layout: NativeLayout):
        self.layout = layout
        self.columns = particle_columns(layout)
        self.n_rows = layout.n_particles
        self.dtypes = {name: pieces[0][1].dtype.newbyteorder("=") for name, pieces in self.columns.items()}

    def read(self, name: str, start: int, stop: int) -> np.ndarray:
        try:
            return self._read(name, start, stop)
        except DumpReadError:
            raise
        except OSError as exc:  # EIO, a file removed or shrunk meanwhile...: which file, which rows
            raise DumpReadError(f"{self.layout.path}: cannot read {name} (rows {start + 1}..{stop}): "
                                f"{exc.strerror or exc}") from None

    def _read(self, name: str, start: int, stop: int) -> np.ndarray:
        pieces = self.columns[name]
        stop = min(stop, self.n_rows)
        if len(pieces) == 1:
            return read_array(self.layout, pieces[0][1], start, stop)
        parts = []
        for row0, rec in pieces:
            a, b = max(start, row0), min(stop, row0 + rec.n)
            if a < b:
                parts.append(read_array(self.layout, rec, a - row0, b - row0))
        if not parts:
            return np.empty(0, dtype=self.dtypes[name])
        return parts[0] if len(parts) == 1 else np.concatenate(parts)


def _several_types(source: NativeSource, params: dict, chunk: int = 1 << 20) -> bool:
    """Do the active particles have several types?  (sarracen then adds a per-particle mass column
    instead of a global 'mass'.)  Phantom's header npartoftype tells when it adds up to nparttot;
    otherwise (sarracen's writer leaves it inconsistent) itype is scanned chunk by chunk."""
    if "itype" not in source.dtypes:
        return False
    counts = [int(v) for k, v in params.items() if k == "npartoftype" or k.startswith("npartoftype_")][:8]
    if counts and sum(counts) == source.n_rows:
        return sum(1 for c in counts if c > 0) > 1
    seen: set = set()
    for a in range(0, source.n_rows, chunk):
        it = source.read("itype", a, a + chunk)
        if "h" in source.dtypes:
            it = it[source.read("h", a, a + chunk) > 0]
        seen.update(np.unique(it).tolist())
        if len(seen) > 1:
            return True
    return False


def read_native(path: str | os.PathLike, columns: Iterable[str] | None = None) -> Dump:
    """A native dump as a :class:`~phantomeos_cli.io.dump.Dump` whose columns are read on demand
    (the header and the sinks are read now)."""
    path = Path(path)
    try:
        layout = scan(path)
    except DumpReadError:
        raise
    except (EOFError, ValueError, IndexError, UnicodeError, OverflowError) as exc:
        raise DumpReadError(f"{path}: cannot read as a Phantom dump, the file may be truncated or corrupt "
                            f"({exc})") from None
    except OSError as exc:
        raise DumpReadError(f"{path}: cannot read ({exc.strerror or exc})") from None
    source = NativeSource(layout)
    params = dict(layout.header)
    params["file_identifier"] = layout.file_identifier
    params["iversion"] = np.int64(layout.iversion) if layout.def_int.itemsize == 8 else np.int32(layout.iversion)
    multi = _several_types(source, params)
    if not multi and "apr_level" not in source.dtypes and "massoftype" in params:
        params["mass"] = params["massoftype"]  # sarracen's global mass for single-type dumps
    header = canonical_header(params)
    check_header(path, header)
    sinks = {tag: read_array(layout, rec) for tag, rec in sink_records(layout).items()}
    warns = []
    if layout.trailing_bytes:
        warns.append(f"{layout.trailing_bytes} bytes after the last record (ignored, and never copied to outputs); "
                     f"the file may have been appended to or not fully overwritten")
    dump = Dump(path=path, format="phantom", header=header, units=Units.from_header(header), sinks=sinks,
                source=source, warnings=warns, layout=layout)
    for name in columns or ():
        if name in dump.columns:
            dump.columns[name]
    return dump
